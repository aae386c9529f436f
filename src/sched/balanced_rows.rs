//! Time-balanced contiguous row bands: CyclesPhi's `CLIENT_MPI_LOAD_BALANCING_LINES`.
//! A cheap pilot pass at a few samples per pixel times every row; the rows are then cut
//! into `threads` contiguous bands of equal *predicted* cost (prefix sums of the pilot's
//! row times), and each band is rendered by one thread, statically, as in `static-rows`.
//!
//! The pilot renders into a scratch row buffer that is thrown away, so it never changes
//! the image (the determinism tests hold this); its time is the price of the balance and
//! is reported as [`PilotStats`] and inside the run's overhead. The prediction assumes a
//! row's cost scales with its samples, which holds for a fixed scene and camera; timing
//! noise and cache effects at small pilots are what the experiments measure.
//!
//! In interactive mode the previous frame's measured row costs replace the pilot
//! ([`BalancedRows::render_with_costs`]), so only the first frame pays for one.

use super::static_rows::{even_cuts, render_bands};
use super::{RenderJob, RunStats, Scheduler, render_row};
use crate::film::{Film, PixelAccum};
use crate::kernel::KernelStats;
use crate::sampler::Sampler;
use crate::sched::stats::{PilotStats, Recorder};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;

/// `balanced-rows`.
#[derive(Clone, Copy, Debug)]
pub struct BalancedRows {
    /// Samples per pixel of the pilot pass (≥ 1).
    pub pilot_spp: u32,
}

impl Default for BalancedRows {
    fn default() -> Self {
        BalancedRows { pilot_spp: 1 }
    }
}

/// Cuts rows with costs `costs` into `bands` contiguous bands of near-equal total cost:
/// band `k` = rows `cuts[k]..cuts[k+1]`, where `cuts[k]` is the row boundary whose prefix
/// cost is nearest to `k/bands` of the total. All-zero costs fall back to even bands.
pub fn cut_rows(costs: &[u64], bands: usize) -> Vec<u32> {
    let h = costs.len() as u32;
    let bands = bands.max(1);
    let mut prefix = Vec::with_capacity(costs.len() + 1);
    prefix.push(0u128);
    for &c in costs {
        prefix.push(prefix.last().unwrap() + c as u128);
    }
    let total = *prefix.last().unwrap();
    if total == 0 {
        return even_cuts(h, bands);
    }
    let mut cuts = Vec::with_capacity(bands + 1);
    cuts.push(0u32);
    let mut r = 0usize;
    for k in 1..bands {
        let target = total * k as u128 / bands as u128;
        // Smallest boundary at or past the target, then step back if the one before is
        // nearer; never before the previous cut.
        while r < costs.len() && prefix[r] < target {
            r += 1;
        }
        let prev = *cuts.last().unwrap() as usize;
        if r > prev && target - prefix[r - 1] < prefix[r].saturating_sub(target) {
            r -= 1;
        }
        cuts.push(r.max(prev) as u32);
    }
    cuts.push(h);
    cuts
}

impl BalancedRows {
    /// The pilot pass: renders `pilot_spp` samples of every row into a per-worker scratch
    /// row (reset before each row, discarded) on `threads` std threads taking rows from a
    /// shared counter, and times each row.
    pub fn pilot<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &Film,
    ) -> crate::Result<PilotStats> {
        let spp = self.pilot_spp;
        if spp == 0 {
            return Err(crate::Error::Invalid(
                "balanced-rows: --pilot-spp must be at least 1 (static-rows is the unpiloted split)"
                    .into(),
            ));
        }
        crate::kernel::validate_job(job.scene, job.sampler, spp)?;
        let pilot_job = job.with_samples(0..spp);
        let (width, height) = (film.width as usize, film.height);
        let camera = job.camera();
        let next = AtomicU32::new(0);
        let t0 = Instant::now();
        let per_worker: Vec<(Vec<(u32, u64)>, u64)> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..job.threads)
                .map(|_| {
                    let (next, pilot_job) = (&next, &pilot_job);
                    s.spawn(move || {
                        let mut scratch = vec![PixelAccum::default(); width];
                        let mut times = Vec::with_capacity(height as usize);
                        let mut ks = KernelStats::default();
                        loop {
                            let y = next.fetch_add(1, Ordering::Relaxed);
                            if y >= height {
                                break;
                            }
                            scratch.fill(PixelAccum::default());
                            let start = Instant::now();
                            render_row(pilot_job, camera, y, 0, &mut scratch, &mut ks);
                            times.push((y, start.elapsed().as_nanos() as u64));
                        }
                        (times, ks.samples)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("pilot worker panicked"))
                .collect()
        });
        let mut row_cost_ns = vec![0u64; height as usize];
        let mut samples = 0;
        for (times, n) in per_worker {
            samples += n;
            for (y, t) in times {
                row_cost_ns[y as usize] = t;
            }
        }
        Ok(PilotStats {
            spp,
            wall_ns: t0.elapsed().as_nanos() as u64,
            cuts: cut_rows(&row_cost_ns, job.threads),
            row_cost_ns,
            samples,
        })
    }

    /// Renders with bands cut from given per-row costs instead of a pilot (interactive
    /// frames reuse the previous frame's measured rows). The stats' `pilot` records the
    /// costs and cuts with `spp = 0` and no time.
    pub fn render_with_costs<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
        row_cost_ns: &[u64],
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        if row_cost_ns.len() != film.height as usize {
            return Err(crate::Error::Invalid(format!(
                "balanced-rows: {} row costs for a film of {} rows",
                row_cost_ns.len(),
                film.height
            )));
        }
        let rec = Recorder::for_job(job, film.height as usize);
        let cuts = cut_rows(row_cost_ns, job.threads);
        render_bands(job, film, &cuts, &rec);
        let mut stats = rec.finish(self.name(), job.threads)?;
        stats.pilot = Some(PilotStats {
            spp: 0,
            wall_ns: 0,
            row_cost_ns: row_cost_ns.to_vec(),
            samples: 0,
            cuts,
        });
        Ok(stats)
    }
}

impl Scheduler for BalancedRows {
    fn name(&self) -> String {
        format!("balanced-rows(pilot-spp={})", self.pilot_spp)
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        // The recorder starts the clock first, so wall time includes the pilot.
        let rec = Recorder::for_job(job, film.height as usize);
        let pilot = self.pilot(job, film)?;
        render_bands(job, film, &pilot.cuts, &rec);
        let mut stats = rec.finish(self.name(), job.threads)?;
        stats.pilot = Some(pilot);
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_costs_give_even_bands() {
        assert_eq!(cut_rows(&[5; 12], 3), vec![0, 4, 8, 12]);
        assert_eq!(cut_rows(&[0; 7], 2), even_cuts(7, 2));
    }

    #[test]
    fn expensive_rows_get_narrow_bands() {
        // Rows 0..4 cost 10 each, rows 4..12 cost 1: total 48, half is 24 → cut at 2
        // (prefix 20) or 3 (prefix 30): 20 is nearer.
        let mut c = vec![10u64; 4];
        c.extend([1u64; 8]);
        let cuts = cut_rows(&c, 2);
        assert_eq!(cuts, vec![0, 2, 12]);
        // Monotone and complete with more bands than rows.
        let cuts = cut_rows(&[1, 100, 1], 8);
        assert_eq!(cuts.len(), 9);
        assert!(cuts.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!((cuts[0], cuts[8]), (0, 3));
    }
}
