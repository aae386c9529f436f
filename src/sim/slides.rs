//! The CyclesPhi slides' measured strong scaling (`cyclesphi-slides.txt`, "Benchmark Tatra
//! T87: Strong Scalability MPI Test": Salomon, 2× Xeon E5-2680v3 per node, 1920×1080,
//! 1.2 M triangles, HDRI light; offline 1024 spp, interactive 1 spp) and its reproduction
//! by the simulator with one calibrated number per mode.
//!
//! The one number is the per-node compute speed (the [`Costs`] speed factor on top of the
//! measured cost map), fitted to the whole table: the speed that minimises the largest
//! relative time error over the slides' node counts (a minimax fit, by golden-section
//! search on log-speed; the error is quasi-convex in the speed because every simulated
//! time falls monotonically with it). Nothing else is fitted: the network is Salomon's
//! FDR (`Network::salomon_fdr`), the protocol and the frame's pixel format come from the
//! sources.

use super::policies::cyclesphi::{self, PixelCosts};
use super::{Cluster, CostMap, Costs, Job, Policy};

/// Node counts of the slides' tables (rendering clients; the master has a node of its own).
pub const NODES: [usize; 7] = [1, 2, 4, 8, 16, 32, 64];
/// Offline, 1024 spp: seconds per image (the slides round them to whole seconds).
pub const OFFLINE_S: [f64; 7] = [494.0, 250.0, 126.0, 59.0, 30.0, 15.0, 8.0];
/// Interactive, 1 spp: milliseconds per frame.
pub const INTERACTIVE_MS: [f64; 7] = [750.0, 370.0, 180.0, 89.0, 43.0, 22.0, 14.0];
/// Samples per pixel of the offline benchmark.
pub const OFFLINE_SPP: u32 = 1024;
/// Bytes per pixel of CyclesPhi's interactive frame: Cycles' display buffer
/// `DisplayBuffer::rgba_half` (`device_vector<half4>`), which the slides' kernel fills
/// with `omp_convert_to_half_float` (`is_rgba_float`); Cycles uses it when the display is
/// linear (`half_float = linear`, as Blender's GLSL display-space viewport is).
pub const FRAME_BYTES_PER_PX: u64 = 8;

/// The slides' times of a mode, in seconds.
pub fn slides_seconds(interactive: bool) -> [f64; 7] {
    if interactive {
        INTERACTIVE_MS.map(|t| t * 1e-3)
    } else {
        OFFLINE_S
    }
}

/// The job of a mode: 1024 spp offline, one half4 frame interactive.
pub fn job(interactive: bool) -> Job {
    if interactive {
        Job::frame(FRAME_BYTES_PER_PX)
    } else {
        Job::offline(OFFLINE_SPP)
    }
}

/// A reproduction of one mode's table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Fit {
    /// The calibrated per-node speed (target core / measuring core).
    pub speed: f64,
    /// Simulated seconds at [`NODES`].
    pub simulated_s: Vec<f64>,
    /// The slides' seconds at [`NODES`].
    pub slides_s: Vec<f64>,
}

impl Fit {
    /// Relative time errors, simulated / slides − 1, at [`NODES`].
    pub fn errors(&self) -> Vec<f64> {
        self.simulated_s
            .iter()
            .zip(&self.slides_s)
            .map(|(s, m)| s / m - 1.0)
            .collect()
    }

    pub fn max_abs_error(&self) -> f64 {
        self.errors().iter().fold(0.0, |a, e| a.max(e.abs()))
    }

    /// Strong-scaling efficiency T(1) / (n · T(n)) of the simulated times.
    pub fn simulated_efficiency(&self) -> Vec<f64> {
        efficiency(&self.simulated_s)
    }

    pub fn slides_efficiency(&self) -> Vec<f64> {
        efficiency(&self.slides_s)
    }
}

fn efficiency(t: &[f64]) -> Vec<f64> {
    NODES
        .iter()
        .zip(t)
        .map(|(&n, &tn)| t[0] / (n as f64 * tn))
        .collect()
}

/// The figure of merit of a simulation: frame time (interactive) or wall time, s.
fn seconds(o: &super::Outcome) -> f64 {
    if o.frame_ns > 0.0 {
        o.frame_ns * 1e-9
    } else {
        o.wall_ns * 1e-9
    }
}

/// Simulated seconds of `policy` on Salomon nodes at `speed` for each of `nodes`.
pub fn simulate_at(
    policy: &Policy,
    map: &CostMap,
    job: &Job,
    speed: f64,
    nodes: &[usize],
) -> crate::Result<Vec<f64>> {
    let costs = Costs::new(map.clone(), 1920, 1080, speed)?;
    nodes
        .iter()
        .map(|&n| {
            Ok(seconds(&super::simulate(
                policy,
                &costs,
                job,
                &Cluster::salomon(n),
                false,
            )?))
        })
        .collect()
}

/// Fits the per-node speed of `policy` (a [`Policy::CyclesPhi`]) in one mode to the
/// slides' table (module docs). The search simulates from pixel costs computed once, each
/// scaled by 1 / speed; the fitted speed's times are then simulated afresh through
/// [`super::simulate`], so what is reported is exactly what `simulate` predicts.
pub fn fit(policy: &Policy, map: &CostMap, interactive: bool) -> crate::Result<Fit> {
    let Policy::CyclesPhi { shape, rows } = *policy else {
        return Err(crate::Error::Invalid(format!(
            "slides::fit reproduces CyclesPhi, not {}",
            policy.name()
        )));
    };
    let job = job(interactive);
    let slides = slides_seconds(interactive);
    let pc = PixelCosts::new(&Costs::new(map.clone(), 1920, 1080, 1.0)?);
    let threads = Cluster::salomon(1).threads;
    // Render times at speed 1, once: per job offline, per node count and client
    // interactive (greedy list scheduling scales with the pixel costs).
    let jobs = cyclesphi::job_makespans(&pc, shape, threads);
    let clients: Vec<Vec<(f64, u64)>> = if interactive {
        NODES
            .iter()
            .map(|&n| cyclesphi::client_makespans(&pc, rows, n, threads))
            .collect()
    } else {
        Vec::new()
    };
    let times = |speed: f64, nodes: &[usize]| -> Vec<f64> {
        nodes
            .iter()
            .map(|&n| {
                let c = Cluster::salomon(n);
                let (w, h) = (pc.width, pc.height);
                let o = if interactive {
                    let k = NODES
                        .iter()
                        .position(|&m| m == n)
                        .expect("a slides node count");
                    cyclesphi::interactive_with(
                        &clients[k],
                        1.0 / speed,
                        &job,
                        &c,
                        rows,
                        w,
                        h,
                        false,
                    )
                } else {
                    cyclesphi::offline_with(&jobs, 1.0 / speed, &job, &c, shape, w, h, false)
                };
                seconds(&o)
            })
            .collect()
    };
    let worst = |ln_s: f64| -> crate::Result<f64> {
        let t = times(ln_s.exp(), &NODES);
        Ok(t.iter()
            .zip(&slides)
            .fold(0.0f64, |a, (s, m)| a.max((s / m - 1.0).abs())))
    };
    // Start from the speed that matches one node, then search a factor 2 either side.
    let t1 = times(1.0, &[1])[0];
    let centre = (t1 / slides[0]).ln();
    let (mut a, mut b) = (
        centre - std::f64::consts::LN_2,
        centre + std::f64::consts::LN_2,
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (worst(c)?, worst(d)?);
    for _ in 0..20 {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = worst(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = worst(d)?;
        }
    }
    let speed = (if fc <= fd { c } else { d }).exp();
    Ok(Fit {
        speed,
        simulated_s: simulate_at(policy, map, &job, speed, &NODES)?,
        slides_s: slides.to_vec(),
    })
}
