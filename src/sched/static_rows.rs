//! One contiguous band of rows per thread, fixed up front: CyclesPhi's static ROW split
//! (and what its MPI interactive mode does across ranks before a Gatherv). The cheapest
//! possible coordination, and the worst balance whenever cost varies down the image
//! (a sky on top, a detailed floor below). Each row is recorded as its own unit, so the
//! per-row cost profile comes for free and shows *where* the imbalance came from.

use super::{RenderJob, RunStats, Scheduler, render_row};
use crate::film::{Film, PixelAccum, Rect};
use crate::sampler::Sampler;
use crate::sched::stats::Recorder;

/// `static-rows`.
#[derive(Clone, Copy, Debug, Default)]
pub struct StaticRows;

/// Row `k`'s first row when `height` rows are split evenly into `bands` contiguous bands:
/// `k · height / bands` (OpenMP `schedule(static)` over rows; sizes differ by ≤ 1).
pub fn even_cuts(height: u32, bands: usize) -> Vec<u32> {
    (0..=bands)
        .map(|k| (k as u64 * height as u64 / bands as u64) as u32)
        .collect()
}

/// Renders contiguous bands of whole rows, band `k` = rows `cuts[k]..cuts[k+1]` on worker
/// `k`, one std thread per band (shared with `balanced-rows`).
pub(crate) fn render_bands<S: Sampler + ?Sized>(
    job: &RenderJob<'_, S>,
    film: &mut Film,
    cuts: &[u32],
    rec: &Recorder<'_>,
) {
    let width = film.width as usize;
    let camera = job.camera();
    let mut rest: &mut [PixelAccum] = &mut film.pixels;
    let mut bands = Vec::with_capacity(cuts.len().saturating_sub(1));
    for k in 0..cuts.len() - 1 {
        let rows = (cuts[k + 1] - cuts[k]) as usize;
        let (band, tail) = std::mem::take(&mut rest).split_at_mut(rows * width);
        bands.push((cuts[k], band));
        rest = tail;
    }
    std::thread::scope(|s| {
        for (worker, (y0, band)) in bands.into_iter().enumerate() {
            s.spawn(move || {
                for (i, row) in band.chunks_mut(width).enumerate() {
                    let y = y0 + i as u32;
                    let rect = Rect::new(0, y, width as u32, y + 1);
                    rec.unit(worker, rect, None, |ks| {
                        render_row(job, camera, y, 0, row, ks)
                    });
                }
            });
        }
    });
}

impl Scheduler for StaticRows {
    fn name(&self) -> String {
        "static-rows".into()
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        let rec = Recorder::for_job(job, film.height as usize);
        let cuts = even_cuts(film.height, job.threads);
        render_bands(job, film, &cuts, &rec);
        rec.finish(self.name(), job.threads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_cuts_cover_all_rows() {
        assert_eq!(even_cuts(10, 3), vec![0, 3, 6, 10]);
        assert_eq!(even_cuts(2, 3), vec![0, 0, 1, 2]);
        assert_eq!(even_cuts(7, 1), vec![0, 7]);
    }
}
