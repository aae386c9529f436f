//! Run statistics: one record per work unit, so experiments can explain why a policy wins
//! (and so the discrete-event simulator can replay measured unit costs at scale).
//!
//! The JSON format written by [`RunStats::write_json`] is documented in
//! `docs/stats-format.md`; derived figures (busy, idle, imbalance, overhead, rates) are
//! computed by [`RunStats::summary`] and written next to the raw records.

use crate::film::Rect;
use crate::kernel::KernelStats;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

/// Version tag of the JSON written by [`RunStats::write_json`].
pub const STATS_FORMAT: &str = "ptlab-run-stats/1";

/// One work unit as it ran.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct UnitRecord {
    /// The unit's pixels; for a unit that is not a rectangle (a `dynamic-pixels` chunk that
    /// wraps a row end) its bounding box, with the exact pixels in `pixels`.
    pub rect: Rect,
    pub worker: u32,
    /// Nanoseconds since the job started.
    pub start_ns: u64,
    pub end_ns: u64,
    /// Camera samples traced (pixels × samples per pixel).
    pub samples: u64,
    /// Row-major linear pixel range `[first, end)` when the unit is not a rectangle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixels: Option<[u64; 2]>,
}

impl UnitRecord {
    pub fn duration_ns(&self) -> u64 {
        self.end_ns.saturating_sub(self.start_ns)
    }
}

/// A pilot pass (the `balanced-rows` scheduler's): rendered into scratch memory and thrown
/// away, so it never changes the image, but it costs time, reported here.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PilotStats {
    /// Samples per pixel of the pilot.
    pub spp: u32,
    /// Wall time of the pilot (included in the run's `wall_ns`).
    pub wall_ns: u64,
    /// Measured cost of every image row (ns, summed over the pilot's samples), top first.
    pub row_cost_ns: Vec<u64>,
    /// Camera samples the pilot traced (not in the image, not in `kernel`).
    pub samples: u64,
    /// First row of each worker's band after the cut, plus the image height at the end.
    pub cuts: Vec<u32>,
}

/// Statistics of one scheduler run.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunStats {
    pub scheduler: String,
    pub threads: usize,
    /// From the call's start to its return, pilot included.
    pub wall_ns: u64,
    /// Kernel counters of the image's samples (pilot excluded).
    pub kernel: KernelStats,
    pub units: Vec<UnitRecord>,
    /// The pilot pass, for schedulers that have one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pilot: Option<PilotStats>,
}

/// Figures derived from a [`RunStats`] (what the experiments plot).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StatsSummary {
    /// Per worker: sum of its units' durations.
    pub busy_ns: Vec<u64>,
    /// Per worker: `wall_ns − busy_ns` (waiting for work, thread start-up, the pilot, the
    /// tail after its last unit).
    pub idle_ns: Vec<u64>,
    /// `max(busy) / mean(busy)`; 1 is perfect balance.
    pub imbalance: f64,
    /// `wall · threads − Σ busy`: every worker-nanosecond not spent inside a unit.
    pub overhead_ns: u64,
    /// `overhead_ns / (wall · threads)`.
    pub overhead_fraction: f64,
    /// The pilot pass's wall time (already part of `overhead_ns`).
    pub pilot_ns: u64,
    pub total_samples: u64,
    pub samples_per_s: f64,
    /// Closest-hit plus shadow rays per second of wall time.
    pub rays_per_s: f64,
    pub units: usize,
}

impl RunStats {
    pub fn wall_seconds(&self) -> f64 {
        self.wall_ns as f64 * 1e-9
    }
    /// Busy time per worker (sum of its units' durations), in ns.
    pub fn busy_ns(&self) -> Vec<u64> {
        let mut busy = vec![0u64; self.threads.max(1)];
        for u in &self.units {
            if let Some(b) = busy.get_mut(u.worker as usize) {
                *b += u.duration_ns();
            }
        }
        busy
    }
    /// Load imbalance: max busy / mean busy (1 = perfect).
    pub fn imbalance(&self) -> f64 {
        let busy = self.busy_ns();
        let max = *busy.iter().max().unwrap_or(&0) as f64;
        let mean = busy.iter().sum::<u64>() as f64 / busy.len() as f64;
        if mean > 0.0 { max / mean } else { 1.0 }
    }
    /// Scheduling overhead `wall · threads − Σ busy`, in worker-ns.
    pub fn overhead_ns(&self) -> u64 {
        let capacity = self.wall_ns as u128 * self.threads.max(1) as u128;
        let busy: u128 = self.busy_ns().iter().map(|&b| b as u128).sum();
        capacity.saturating_sub(busy).min(u64::MAX as u128) as u64
    }
    /// Estimated cost of every image row (ns): each unit's duration spread over its pixels
    /// evenly, summed per row. For row-unit schedulers it is exactly the measured row
    /// time; `balanced-rows` uses it to cut the next interactive frame.
    pub fn row_costs(&self, height: u32) -> Vec<u64> {
        let mut cost = vec![0f64; height as usize];
        for u in &self.units {
            let d = u.duration_ns() as f64;
            match u.pixels {
                Some([first, end]) => {
                    let w = u.rect.width().max(1) as u64;
                    let n = (end - first).max(1) as f64;
                    for y in u.rect.y0..u.rect.y1.min(height) {
                        let (row0, row1) = (y as u64 * w, (y as u64 + 1) * w);
                        let inside = end.min(row1).saturating_sub(first.max(row0));
                        cost[y as usize] += d * inside as f64 / n;
                    }
                }
                None => {
                    let per_row = d / u.rect.height().max(1) as f64;
                    for y in u.rect.y0..u.rect.y1.min(height) {
                        cost[y as usize] += per_row;
                    }
                }
            }
        }
        cost.into_iter().map(|c| c.round() as u64).collect()
    }

    /// Everything derived, in one value.
    pub fn summary(&self) -> StatsSummary {
        let busy = self.busy_ns();
        let idle = busy
            .iter()
            .map(|&b| self.wall_ns.saturating_sub(b))
            .collect();
        let overhead = self.overhead_ns();
        let capacity = self.wall_ns as f64 * self.threads.max(1) as f64;
        let secs = self.wall_seconds();
        let rate = |n: u64| if secs > 0.0 { n as f64 / secs } else { 0.0 };
        StatsSummary {
            imbalance: self.imbalance(),
            busy_ns: busy,
            idle_ns: idle,
            overhead_ns: overhead,
            overhead_fraction: if capacity > 0.0 {
                overhead as f64 / capacity
            } else {
                0.0
            },
            pilot_ns: self.pilot.as_ref().map_or(0, |p| p.wall_ns),
            total_samples: self.kernel.samples,
            samples_per_s: rate(self.kernel.samples),
            rays_per_s: rate(self.kernel.total_rays()),
            units: self.units.len(),
        }
    }

    /// Writes `{"format", …raw fields…, "summary"}` as pretty JSON, atomically (temp file
    /// and rename), so a reader never sees half a file.
    pub fn write_json(&self, path: &Path) -> crate::Result<()> {
        #[derive(Serialize)]
        struct Out<'a> {
            format: &'static str,
            #[serde(flatten)]
            run: &'a RunStats,
            summary: StatsSummary,
        }
        let out = Out {
            format: STATS_FORMAT,
            run: self,
            summary: self.summary(),
        };
        write_json_atomic(path, &out)
    }
}

/// Serialises `value` as pretty JSON into `path` through [`crate::film::write_atomic`].
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> crate::Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| crate::Error::Invalid(format!("cannot serialise statistics: {e}")))?;
    crate::film::write_atomic(path, |tmp| {
        std::fs::write(tmp, text.as_bytes()).map_err(|e| crate::Error::io(tmp, e))
    })
}

/// One worker's log: its unit records and kernel counters.
#[derive(Default)]
struct WorkerLog {
    units: Vec<UnitRecord>,
    kernel: KernelStats,
}

/// Collects unit records during a run. Each worker appends to its own log behind its own
/// (uncontended) mutex, so recording costs two clock reads and one uncontended lock per
/// unit. Logs are pre-sized for an even share of the units; a worker that takes more
/// (dynamic policies) grows its log by doubling — a handful of amortised reallocations
/// per run, never one per unit, and never inside the pixel loop.
pub(crate) struct Recorder<'p> {
    start: Instant,
    logs: Vec<Mutex<WorkerLog>>,
    progress: &'p dyn super::Progress,
    /// The job's stop flag, checked before each unit.
    cancel: Option<&'p std::sync::atomic::AtomicBool>,
    /// Units skipped because the stop flag was set, and units offered in all.
    skipped: std::sync::atomic::AtomicUsize,
    offered: std::sync::atomic::AtomicUsize,
}

impl<'p> Recorder<'p> {
    /// A recorder for `job` (its threads, progress sink and stop flag), expecting about
    /// `units` units in all.
    pub(crate) fn for_job<S: crate::sampler::Sampler + ?Sized>(
        job: &super::RenderJob<'p, S>,
        units: usize,
    ) -> Self {
        let mut r = Recorder::new(job.threads, units, job.progress);
        r.cancel = job.cancel;
        r
    }

    /// A recorder for `threads` workers, expecting about `units` units in all.
    pub(crate) fn new(threads: usize, units: usize, progress: &'p dyn super::Progress) -> Self {
        let per = units / threads.max(1) + 16;
        Recorder {
            start: Instant::now(),
            logs: (0..threads.max(1))
                .map(|_| {
                    Mutex::new(WorkerLog {
                        units: Vec::with_capacity(per),
                        kernel: KernelStats::default(),
                    })
                })
                .collect(),
            progress,
            cancel: None,
            skipped: Default::default(),
            offered: Default::default(),
        }
    }

    /// Nanoseconds since the recorder was made (the job's start).
    pub(crate) fn now_ns(&self) -> u64 {
        self.start.elapsed().as_nanos() as u64
    }

    /// Runs one unit on `worker`, timing it and logging it with its kernel counters —
    /// unless the job's stop flag is set, in which case the unit is skipped and counted,
    /// so that [`Recorder::finish`] reports the pass as cancelled. Checking here, the one
    /// place every scheduler passes through between units, gives all of them cooperative
    /// cancellation without a check in each policy's loop.
    #[inline]
    pub(crate) fn unit(
        &self,
        worker: usize,
        rect: Rect,
        pixels: Option<[u64; 2]>,
        work: impl FnOnce(&mut KernelStats),
    ) {
        use std::sync::atomic::Ordering;
        self.offered.fetch_add(1, Ordering::Relaxed);
        if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            self.skipped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let mut ks = KernelStats::default();
        let t0 = self.now_ns();
        work(&mut ks);
        let t1 = self.now_ns();
        self.progress.advance(ks.samples);
        let worker = worker.min(self.logs.len() - 1);
        let mut log = self.logs[worker].lock().unwrap_or_else(|e| e.into_inner());
        log.kernel.add(&ks);
        log.units.push(UnitRecord {
            rect,
            worker: worker as u32,
            start_ns: t0,
            end_ns: t1,
            samples: ks.samples,
            pixels,
        });
    }

    /// The run's statistics; units sorted by start time (then position). Fails with
    /// [`crate::Error::Cancelled`] when any unit was skipped by the stop flag: the film
    /// then holds an incomplete pass.
    pub(crate) fn finish(self, scheduler: String, threads: usize) -> crate::Result<RunStats> {
        let skipped = self.skipped.load(std::sync::atomic::Ordering::Relaxed);
        if skipped > 0 {
            return Err(crate::Error::Cancelled {
                skipped,
                units: self.offered.load(std::sync::atomic::Ordering::Relaxed),
            });
        }
        let wall_ns = self.now_ns();
        let mut kernel = KernelStats::default();
        let mut units = Vec::new();
        for log in self.logs {
            let log = log.into_inner().unwrap_or_else(|e| e.into_inner());
            kernel.add(&log.kernel);
            units.extend(log.units);
        }
        units.sort_by_key(|u| (u.start_ns, u.rect.y0, u.rect.x0));
        Ok(RunStats {
            scheduler,
            threads,
            wall_ns,
            kernel,
            units,
            pilot: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(worker: u32, start_ns: u64, end_ns: u64) -> UnitRecord {
        UnitRecord {
            rect: Rect::new(0, 0, 1, 1),
            worker,
            start_ns,
            end_ns,
            samples: 4,
            pixels: None,
        }
    }

    #[test]
    fn summary_figures() {
        let s = RunStats {
            scheduler: "x".into(),
            threads: 2,
            wall_ns: 100,
            kernel: KernelStats {
                samples: 8,
                rays: 10,
                shadow_rays: 6,
                nonfinite: 0,
            },
            units: vec![unit(0, 0, 60), unit(0, 60, 90), unit(1, 0, 30)],
            pilot: None,
        };
        let m = s.summary();
        assert_eq!(m.busy_ns, vec![90, 30]);
        assert_eq!(m.idle_ns, vec![10, 70]);
        assert!((m.imbalance - 1.5).abs() < 1e-12);
        assert_eq!(m.overhead_ns, 200 - 120);
        assert!((m.overhead_fraction - 0.4).abs() < 1e-12);
        assert!((m.samples_per_s - 8e7).abs() < 1e-3);
        assert!((m.rays_per_s - 16e7).abs() < 1e-3);
    }

    #[test]
    fn row_costs_spread_units_over_their_rows() {
        let mut a = unit(0, 0, 40);
        a.rect = Rect::new(0, 0, 4, 2); // 40 ns over rows 0, 1
        let mut b = unit(1, 0, 30);
        b.rect = Rect::new(0, 1, 4, 3); // wraps: pixels 6..9 of a 4-wide image
        b.pixels = Some([6, 9]);
        let s = RunStats {
            threads: 2,
            units: vec![a, b],
            ..Default::default()
        };
        assert_eq!(s.row_costs(3), vec![20, 40, 10]);
    }

    #[test]
    fn json_round_trips_and_carries_summary() {
        let dir = std::env::temp_dir().join(format!("ptlab-stats-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("stats.json");
        let s = RunStats {
            scheduler: "static-rows".into(),
            threads: 1,
            wall_ns: 10,
            units: vec![unit(0, 1, 9)],
            ..Default::default()
        };
        s.write_json(&path).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(v["format"], STATS_FORMAT);
        assert_eq!(v["summary"]["busy_ns"][0], 8);
        let back: RunStats = serde_json::from_value(v).unwrap();
        assert_eq!(back.units.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
