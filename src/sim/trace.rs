//! A simulated run as a real `--stats` trace (`ptlab-run-stats/1`, `docs/stats-format.md`),
//! so every tool that reads measured traces reads predictions too.

use super::Outcome;
use crate::kernel::KernelStats;
use crate::sched::RunStats;
use std::path::Path;

/// The outcome as `RunStats`: scheduler `sim:<policy>`, one worker per thread (shared
/// policies) or rank (MPI), times rounded to ns. Kernel counters other than samples are
/// not simulated (zero).
pub fn run_stats(out: &Outcome) -> RunStats {
    let mut units = out.units.clone();
    units.sort_by_key(|u| (u.start_ns, u.worker));
    RunStats {
        scheduler: format!("sim:{}", out.policy),
        threads: out.busy_ns.len(),
        wall_ns: out.wall_ns.round() as u64,
        kernel: KernelStats {
            samples: units.iter().map(|u| u.samples).sum(),
            ..Default::default()
        },
        units,
        pilot: None,
    }
}

/// Writes the trace atomically (temporary file + rename, as real traces are).
pub fn write(out: &Outcome, path: &Path) -> crate::Result<()> {
    run_stats(out).write_json(path)
}
