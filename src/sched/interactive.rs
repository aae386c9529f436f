//! Progressive (interactive) rendering: the slides' interactive mode, in which every frame
//! adds one sample per pixel to the accumulated image and the figure of merit is the
//! frame latency rather than the total time.
//!
//! Frame `k` since the last restart renders sample index `k` of every pixel into the same
//! accumulators an offline render uses, and the film adds samples one at a time in index
//! order — so N frames without camera motion equal an N-spp offline render *bit for bit*
//! (`tests/determinism.rs`). A scripted camera [`Orbit`] rotates the camera about a centre
//! (by default the point the central camera ray hits, the scene's look-at point) by a fixed
//! angle every `frames_per_step` frames; each move **restarts accumulation**: the film is
//! cleared and the sample index goes back to 0, as an interactive viewer does when the
//! view changes (Cycles' viewport "reset"). The orbiting camera reaches the kernel through
//! [`RenderJob::camera`], since the [`Scene`](crate::scene::Scene) is immutable.

use super::{AnyScheduler, RenderJob, RunStats, Scheduler, thread_pool};
use crate::film::{Film, PixelAccum};
use crate::kernel::KernelStats;
use crate::math::{Mat4, Vec2, Vec3};
use crate::sampler::Sampler;
use crate::scene::Camera;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Version tag of the JSON written by [`InteractiveStats::write_json`].
pub const INTERACTIVE_FORMAT: &str = "ptlab-interactive-stats/1";

/// A scripted camera orbit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Orbit {
    /// Rotation per step, in degrees (right-handed about `axis`).
    pub degrees_per_step: f32,
    /// Frames rendered (and accumulated) at each camera position, ≥ 1.
    pub frames_per_step: u32,
    /// Centre of rotation; `None`: where the camera's central ray first hits the scene.
    pub center: Option<Vec3>,
    /// Rotation axis (through the centre); `None`: the camera's up vector.
    pub axis: Option<Vec3>,
}

impl Orbit {
    /// `degrees` per frame about the look-at point and the camera's up axis (what
    /// `--orbit DEG` means).
    pub fn per_frame(degrees: f32) -> Orbit {
        Orbit {
            degrees_per_step: degrees,
            frames_per_step: 1,
            center: None,
            axis: None,
        }
    }

    /// The camera after `step` steps of rotating `base` about `center` and `axis`.
    pub fn camera_at(&self, base: &Camera, center: Vec3, axis: Vec3, step: u32) -> Camera {
        let angle = (self.degrees_per_step as f64 * step as f64).to_radians() as f32;
        let rot = Mat4::from_translation(center)
            * Mat4::from_axis_angle(axis, angle)
            * Mat4::from_translation(-center);
        Camera {
            to_world: rot * base.to_world,
            ..*base
        }
    }
}

/// One interactive frame.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameRecord {
    pub frame: u32,
    /// Sample index this frame added to every pixel.
    pub sample_index: u32,
    /// Orbit step (camera position) of the frame.
    pub camera_step: u32,
    /// The camera moved before this frame, so the film was cleared.
    pub restarted: bool,
    /// Wall time of the frame (clearing the film included).
    pub latency_ns: u64,
    pub samples: u64,
    pub imbalance: f64,
    pub overhead_fraction: f64,
    /// Pilot time paid in this frame (`balanced-rows`' first frame only).
    pub pilot_ns: u64,
}

/// Statistics of an interactive run.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct InteractiveStats {
    pub scheduler: String,
    pub threads: usize,
    pub frames: Vec<FrameRecord>,
    /// Nearest-rank percentiles of the frame latencies.
    pub latency_p50_ns: u64,
    pub latency_p95_ns: u64,
    pub latency_max_ns: u64,
    pub latency_mean_ns: f64,
    /// All frames, from the first frame's start to the last one's end.
    pub wall_ns: u64,
    /// Times the accumulation restarted because the camera moved.
    pub restarts: u32,
    /// Samples per pixel in the film at the end (frames since the last restart).
    pub final_spp: u32,
    /// Kernel counters over all frames.
    pub kernel: KernelStats,
    /// The last frame's full per-unit statistics.
    pub last_frame: RunStats,
}

impl InteractiveStats {
    /// Writes the statistics as pretty JSON, atomically (format in `docs/stats-format.md`).
    pub fn write_json(&self, path: &Path) -> crate::Result<()> {
        #[derive(Serialize)]
        struct Out<'a> {
            format: &'static str,
            #[serde(flatten)]
            run: &'a InteractiveStats,
        }
        super::stats::write_json_atomic(
            path,
            &Out {
                format: INTERACTIVE_FORMAT,
                run: self,
            },
        )
    }
}

/// Nearest-rank percentile `p` (0 < p ≤ 100) of `sorted` (ascending); 0 when empty.
pub fn percentile(sorted: &[u64], p: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Renders `frames` frames of one sample per pixel into `film` with `sched`, starting from
/// a cleared film, optionally orbiting the camera (each move restarts accumulation: the
/// film is cleared and the sample index returns to 0). Of `job` this uses the scene,
/// sampler, threads, progress and camera; `job.samples` is ignored (frame `k` since the
/// last restart is sample `k`). Rayon-based schedulers get one pool for all frames, and
/// `balanced-rows` cuts each frame after the first from the previous frame's measured row
/// costs instead of piloting again.
pub fn render_interactive<S: Sampler + ?Sized>(
    sched: &AnyScheduler,
    job: &RenderJob<'_, S>,
    film: &mut Film,
    frames: u32,
    orbit: Option<Orbit>,
) -> crate::Result<InteractiveStats> {
    if frames == 0 {
        return Err(crate::Error::Invalid("--frames must be at least 1".into()));
    }
    let base = *job.camera();
    let (center, axis) = match &orbit {
        None => (Vec3::ZERO, Vec3::Y),
        Some(o) => {
            if o.frames_per_step == 0 || !o.degrees_per_step.is_finite() {
                return Err(crate::Error::Invalid(
                    "orbit: frames per step must be ≥ 1 and the angle finite".into(),
                ));
            }
            let center = match o.center {
                Some(c) => c,
                None => look_at_point(job, &base)?,
            };
            let axis = o
                .axis
                .unwrap_or_else(|| base.to_world.transform_vector3(Vec3::Y))
                .try_normalize()
                .ok_or_else(|| crate::Error::Invalid("orbit: zero rotation axis".into()))?;
            (center, axis)
        }
    };
    // The longest accumulation decides the largest sample index.
    let longest = orbit.map_or(frames, |o| o.frames_per_step.min(frames));
    crate::kernel::validate_job(job.scene, job.sampler, longest)?;
    let pool = if sched.uses_rayon() && job.pool.is_none() {
        Some(thread_pool(job.threads)?)
    } else {
        None
    };

    let mut out = InteractiveStats {
        scheduler: sched.name(),
        threads: job.threads,
        ..Default::default()
    };
    film.pixels.fill(PixelAccum::default());
    let start = Instant::now();
    let mut sample_index = 0u32;
    let mut step = 0u32;
    let mut prev: Option<RunStats> = None;
    for frame in 0..frames {
        let t0 = Instant::now();
        let this_step = orbit.map_or(0, |o| frame / o.frames_per_step);
        let restarted = this_step != step;
        if restarted {
            film.pixels.fill(PixelAccum::default());
            sample_index = 0;
            step = this_step;
            out.restarts += 1;
        }
        let mut fjob = job.with_samples(sample_index..sample_index + 1);
        if let Some(o) = &orbit {
            fjob.camera = Some(o.camera_at(&base, center, axis, step));
        }
        if let Some(p) = &pool {
            fjob.pool = Some(p);
        }
        let stats = match (sched, &prev) {
            (AnyScheduler::BalancedRows(b), Some(p)) => {
                b.render_with_costs(&fjob, film, &p.row_costs(film.height))?
            }
            _ => sched.render(&fjob, film)?,
        };
        let latency_ns = t0.elapsed().as_nanos() as u64;
        let summary = stats.summary();
        out.kernel.add(&stats.kernel);
        out.frames.push(FrameRecord {
            frame,
            sample_index,
            camera_step: step,
            restarted,
            latency_ns,
            samples: stats.kernel.samples,
            imbalance: summary.imbalance,
            overhead_fraction: summary.overhead_fraction,
            pilot_ns: summary.pilot_ns,
        });
        sample_index += 1;
        prev = Some(stats);
    }
    out.wall_ns = start.elapsed().as_nanos() as u64;
    let mut lat: Vec<u64> = out.frames.iter().map(|f| f.latency_ns).collect();
    lat.sort_unstable();
    out.latency_p50_ns = percentile(&lat, 50.0);
    out.latency_p95_ns = percentile(&lat, 95.0);
    out.latency_max_ns = *lat.last().unwrap_or(&0);
    out.latency_mean_ns = lat.iter().sum::<u64>() as f64 / lat.len() as f64;
    out.final_spp = sample_index;
    out.last_frame = prev.unwrap_or_default();
    Ok(out)
}

/// Where the camera's central ray first hits the scene: the orbit's default centre.
fn look_at_point<S: Sampler + ?Sized>(
    job: &RenderJob<'_, S>,
    camera: &Camera,
) -> crate::Result<Vec3> {
    let ray = camera.generate_ray(
        Vec2::new(camera.width as f32 * 0.5, camera.height as f32 * 0.5),
        [0.5; 2],
    );
    job.scene.intersect(&ray).map(|h| h.p).ok_or_else(|| {
        crate::Error::Invalid(
            "orbit: the camera's central ray hits nothing; give the orbit an explicit centre"
                .into(),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<u64> = (1..=20).collect();
        assert_eq!(percentile(&v, 50.0), 10);
        assert_eq!(percentile(&v, 95.0), 19);
        assert_eq!(percentile(&v, 100.0), 20);
        assert_eq!(percentile(&[7], 95.0), 7);
        assert_eq!(percentile(&[], 50.0), 0);
    }

    #[test]
    fn orbit_rotates_about_the_centre() {
        let base = Camera {
            to_world: Mat4::from_translation(Vec3::new(0.0, 0.0, -5.0)),
            fov_x_deg: 40.0,
            near_clip: 0.01,
            far_clip: 100.0,
            width: 8,
            height: 8,
            lens: None,
            orthographic: false,
            fov_spec: None,
        };
        let o = Orbit::per_frame(90.0);
        let c = o.camera_at(&base, Vec3::ZERO, Vec3::Y, 1);
        let p = c.to_world.transform_point3(Vec3::ZERO);
        assert!((p - Vec3::new(-5.0, 0.0, 0.0)).length() < 1e-5, "{p}");
        // The camera keeps looking at the centre.
        let fwd = c.to_world.transform_vector3(Vec3::Z);
        assert!((fwd - Vec3::X).length() < 1e-5, "{fwd}");
        let same = o.camera_at(&base, Vec3::ZERO, Vec3::Y, 0);
        assert_eq!(same.to_world, base.to_world);
    }
}
