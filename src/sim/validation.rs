//! Simulated against measured: the runs of `scripts/sim-validate` (every shared-memory
//! scheduler at 1–2 threads, MPI master–worker `blocking-rounds` (measured as `rounds`)/`async` and `mpi-static-rows` at
//! 1–4 ranks on this machine) predicted from one reference trace.
//!
//! * **Cost map**: the reference run's units (`dynamic-pixels --chunk 16` at 1 thread:
//!   16-pixel resolution), so every other run is predicted from a trace it did not produce.
//! * **Core share**: the machine is shared with other processes. Its load average (recorded
//!   before every run, `load.csv`) did not predict the share a run got — under the
//!   kernel's per-session fair scheduling (autogroup) a job's share hardly grows with its
//!   thread count — so the host's cores available to a job are one calibrated number,
//!   taken from the calibration run (`dynamic-rows` at 2 threads: its mean per-thread
//!   busy time against the reference's), used for every other run. A run with more
//!   runnable threads than that (2 threads, or several MPI ranks, which busy-poll) is
//!   oversubscribed and modelled as such.
//! * Passes as the real run rendered them (read back from its trace).
//!
//! The prediction errors then include the noise of the machine's varying load (runs a
//! minute apart see different loads); the experiment reports them and `tests/sim.rs`
//! holds them within stated bounds on the committed traces.

use super::measured::Measured;
use super::{Cluster, CostMap, Costs, Job, JobShape, LocalCosts, Network, Policy, Protocol};
use crate::sched::{Assign, TileOrder, TileSize};
use std::collections::BTreeMap;
use std::path::Path;

/// The reference trace the cost map comes from.
pub const REFERENCE: &str = "dynamic-pixels-t1";
/// The run that calibrates the cores available to a job.
pub const CALIBRATION: &str = "dynamic-rows-t2";

/// One validated run.
#[derive(Clone, Debug)]
pub struct Row {
    pub name: String,
    pub policy: String,
    /// Threads (shared memory) or ranks (MPI).
    pub workers: usize,
    pub loadavg: f64,
    /// Wall time (offline) or mean frame time (interactive), s.
    pub measured_s: f64,
    /// Blind prediction: core share from the calibration run's model.
    pub predicted_s: f64,
    /// Speed-matched prediction: the run's own measured rendering speed (Σ busy against
    /// the reference's), so only the scheduling model is tested, not the load model.
    pub matched_s: f64,
    pub measured_imbalance: f64,
    pub predicted_imbalance: f64,
}

impl Row {
    /// Relative error of the blind prediction.
    pub fn time_error(&self) -> f64 {
        self.predicted_s / self.measured_s - 1.0
    }
    /// Relative error of the speed-matched prediction.
    pub fn matched_error(&self) -> f64 {
        self.matched_s / self.measured_s - 1.0
    }
    /// Difference of the imbalances (both ≥ 1).
    pub fn imbalance_error(&self) -> f64 {
        self.predicted_imbalance - self.measured_imbalance
    }
    pub fn is_mpi(&self) -> bool {
        self.name.starts_with("mpi-")
    }
}

/// The policy and (threads, ranks) a run name of `scripts/sim-validate` stands for.
pub fn policy_of(name: &str) -> crate::Result<(Policy, usize, usize)> {
    let bad = || crate::Error::Invalid(format!("validation: unknown run name `{name}`"));
    let (base, count) = name.rsplit_once('-').ok_or_else(bad)?;
    let n: usize = count[1..].parse().map_err(|_| bad())?;
    let tile16 = TileSize { w: 16, h: 16 };
    let mw = |protocol| Policy::MasterWorker {
        shape: JobShape::Rows(4),
        protocol,
        prefetch: false,
        master_renders: false,
        task_px: crate::sched::guided::RANK_CHUNK_PX,
    };
    let p = match base {
        "static-tiles" => Policy::StaticTiles {
            tile: tile16,
            assign: Assign::Block,
        },
        "static-rows" => Policy::StaticRows,
        "dynamic-rows" => Policy::DynamicRows { chunk: 1 },
        "dynamic-pixels" => Policy::DynamicPixels { chunk: 16 },
        "tile-stack" => Policy::TileStack {
            tile: tile16,
            order: TileOrder::Hilbert,
        },
        "work-stealing" => Policy::WorkStealing {
            min_split: 16,
            seed: 1,
        },
        "balanced-rows" => Policy::BalancedRows { pilot_spp: 1 },
        // Measured as `--protocol rounds`, the name of `blocking-rounds` before issue #14.
        "mpi-rounds" => mw(Protocol::BlockingRounds),
        "mpi-async" => mw(Protocol::Async),
        // Measured with `--rows contiguous` (`scripts/sim-validate`).
        "mpi-static-rows" => Policy::StaticRowsGather {
            bytes_per_px: 12,
            rows: super::RowLayout::Contiguous,
        },
        _ => return Err(bad()),
    };
    Ok(if p.is_mpi() { (p, 1, n) } else { (p, n, 1) })
}

/// `load.csv`: (run name, 1-minute load average, the host's cores) per run.
fn read_load(dir: &Path) -> crate::Result<Vec<(String, f64, f64)>> {
    let path = dir.join("load.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| crate::Error::io(&path, e))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let num = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
        let (Some(load), Some(nproc)) = (num(1), num(2)) else {
            return Err(crate::Error::Invalid(format!(
                "{}:{}: expected `name,loadavg1,nproc,…`, got `{line}`",
                path.display(),
                i + 1
            )));
        };
        out.push((f[0].to_string(), load, nproc));
    }
    Ok(out)
}

/// What the validation derived from the reference and calibration runs.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// Cores of this host available to one job.
    pub cores: f64,
    /// ns per sample of the whole reference image at full speed.
    pub image_ns_per_spp: f64,
}

/// Predicts every run in `dir` (`load.csv` + `<name>.json`) from the reference trace.
pub fn validate(dir: &Path) -> crate::Result<(Calibration, Vec<Row>)> {
    let load = read_load(dir)?;
    let get = |name: &str| Measured::load(&dir.join(format!("{name}.json")));
    let reference = get(REFERENCE)?;
    let map = CostMap::from_units(
        reference.width,
        reference.height,
        reference.spp,
        &reference.units,
    )?;
    // Cores available: the calibration run's threads each ran at `share` of the
    // reference's (single-thread, unshared) speed.
    let cal = get(CALIBRATION)?;
    let cal_busy = cal.busy_ns();
    let per_thread = cal_busy.iter().sum::<f64>() / cal_busy.len() as f64;
    let ref_busy = reference.busy_ns().iter().sum::<f64>();
    // Each calibration thread rendered 1/T of the image in `per_thread`.
    let share = (ref_busy / cal.threads as f64) / per_thread;
    let cores = (share * cal.threads as f64).clamp(0.05, cal.threads as f64);
    let host_cores = load.first().map_or(1.0, |l| l.2);
    let calibration = Calibration {
        cores,
        image_ns_per_spp: map.total_ns() / map.spp as f64,
    };
    let mut rows = Vec::new();
    for (name, loadavg, _) in load {
        if name == REFERENCE || name == CALIBRATION {
            continue;
        }
        let m = get(&name)?;
        let (policy, threads, ranks) = policy_of(&name)?;
        let job = Job {
            passes: if policy.is_mpi() {
                vec![if m.frame_ns.is_some() { 1 } else { m.spp }]
            } else {
                m.passes()
            },
            result_bytes_per_px: 64,
            frames: 1,
            interactive: false,
        };
        let blind_cluster = Cluster {
            nodes: ranks,
            threads,
            cores_per_host: host_cores,
            ranks_per_host: ranks,
            process_cores: cores,
            background: 0.0,
            network: Network::shared_memory(),
            local: LocalCosts::default(),
        };
        // The reference itself ran at the model's single-thread share.
        let ref_share = blind_cluster_share(host_cores, cores);
        let blind = super::simulate(
            &policy,
            &Costs::new(map.clone(), m.width, m.height, 1.0 / ref_share)?,
            &job,
            &blind_cluster,
            false,
        )?;
        // Speed-matched: every thread at the speed the run's Σ busy shows.
        let ref_total = ref_busy * (m.width as f64 * m.height as f64)
            / (reference.width as f64 * reference.height as f64)
            * job.spp() as f64
            / reference.spp as f64;
        let speed = if m.busy_total_ns > 0.0 {
            ref_total / m.busy_total_ns
        } else {
            1.0
        };
        let matched_cluster = Cluster {
            cores_per_host: f64::INFINITY,
            process_cores: f64::INFINITY,
            ..blind_cluster
        };
        let matched = super::simulate(
            &policy,
            &Costs::new(map.clone(), m.width, m.height, speed)?,
            &job,
            &matched_cluster,
            false,
        )?;
        let out = &blind;
        let skip_master = matches!(policy, Policy::MasterWorker { .. }) && ranks > 1;
        let predicted_imbalance = {
            let b = if skip_master {
                &out.busy_ns[1..]
            } else {
                &out.busy_ns[..]
            };
            let mean = b.iter().sum::<f64>() / b.len() as f64;
            let max = b.iter().cloned().fold(0.0, f64::max);
            if mean > 0.0 { max / mean } else { 1.0 }
        };
        let (measured_s, predicted_s, matched_s, measured_imbalance) = match m.frame_ns {
            Some(f) => (
                f * 1e-9,
                blind.frame_ns * 1e-9,
                matched.frame_ns * 1e-9,
                // Not in the interactive trace (no per-rank frame records).
                f64::NAN,
            ),
            None => (
                m.wall_ns * 1e-9,
                blind.wall_ns * 1e-9,
                matched.wall_ns * 1e-9,
                m.imbalance(skip_master),
            ),
        };
        rows.push(Row {
            name,
            policy: out.policy.clone(),
            workers: threads.max(ranks),
            loadavg,
            measured_s,
            predicted_s,
            matched_s,
            measured_imbalance,
            predicted_imbalance,
        });
    }
    Ok((calibration, rows))
}

/// A single thread's share under the blind model (`Cluster::thread_share`).
fn blind_cluster_share(host_cores: f64, process_cores: f64) -> f64 {
    host_cores.min(process_cores).min(1.0)
}

/// Largest |error| per group (`shared`, `mpi`): (time, imbalance).
pub fn max_errors(rows: &[Row]) -> BTreeMap<&'static str, MaxErrors> {
    let mut m: BTreeMap<&'static str, MaxErrors> = BTreeMap::new();
    for r in rows {
        let e = m
            .entry(if r.is_mpi() { "mpi" } else { "shared" })
            .or_default();
        e.blind = e.blind.max(r.time_error().abs());
        e.matched = e.matched.max(r.matched_error().abs());
        e.imbalance = e.imbalance.max(r.imbalance_error().abs());
    }
    m
}

/// Largest absolute errors of one group of runs.
#[derive(Clone, Copy, Debug, Default)]
pub struct MaxErrors {
    /// |predicted / measured − 1| of the blind prediction.
    pub blind: f64,
    /// The same for the speed-matched prediction.
    pub matched: f64,
    /// |predicted − measured| imbalance.
    pub imbalance: f64,
}
