//! Pixels handed out dynamically in chunks of 1…256: CyclesPhi's OpenMP device loop
//! `#pragma omp parallel for schedule(dynamic, 1) for (int i = 0; i < size; i++)` over
//! the pixels of a tile (slides, "Parallelization for multicore CPUs using OpenMP"),
//! generalised to a chunk size. Chunks run over the row-major pixel index, so a chunk may
//! wrap from the end of one row to the start of the next, exactly as `i → (x, y)` does in
//! CyclesPhi; such a unit is recorded with its bounding box and its linear pixel range.
//!
//! The finest grain there is: near-perfect balance, at the price of one scheduling event
//! (and one timing record) per chunk.

use super::{RenderJob, RunStats, Scheduler, render_row};
use crate::film::{Film, Rect};
use crate::sampler::Sampler;
use crate::sched::stats::Recorder;
use rayon::prelude::*;

/// Largest chunk, as in CyclesPhi's experiments.
pub const MAX_CHUNK: u32 = 256;

/// `dynamic-pixels`: each task is `chunk` consecutive pixels in row-major order.
#[derive(Clone, Copy, Debug)]
pub struct DynamicPixels {
    pub chunk: u32,
}

impl Default for DynamicPixels {
    fn default() -> Self {
        DynamicPixels { chunk: 1 }
    }
}

impl DynamicPixels {
    /// A scheduler with `chunk` pixels per task, `1 ≤ chunk ≤ 256`.
    pub fn new(chunk: u32) -> crate::Result<Self> {
        if !(1..=MAX_CHUNK).contains(&chunk) {
            return Err(crate::Error::Invalid(format!(
                "dynamic-pixels: --chunk must be 1…{MAX_CHUNK} pixels, got {chunk}"
            )));
        }
        Ok(DynamicPixels { chunk })
    }
}

impl Scheduler for DynamicPixels {
    fn name(&self) -> String {
        format!("dynamic-pixels(chunk={})", self.chunk)
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        let width = film.width as usize;
        let chunk = self.chunk.clamp(1, MAX_CHUNK) as usize;
        let rec = Recorder::for_job(job, film.pixels.len().div_ceil(chunk));
        let camera = job.camera();
        job.install(|| {
            film.pixels
                .par_chunks_mut(chunk)
                .with_max_len(1)
                .enumerate()
                .for_each(|(i, pixels)| {
                    let first = i * chunk;
                    let end = first + pixels.len();
                    let (y0, y1) = (first / width, (end - 1) / width + 1);
                    let rect = if y1 - y0 == 1 {
                        Rect::new(
                            (first % width) as u32,
                            y0 as u32,
                            ((end - 1) % width + 1) as u32,
                            y1 as u32,
                        )
                    } else {
                        Rect::new(0, y0 as u32, width as u32, y1 as u32)
                    };
                    let span = (y1 - y0 > 1).then_some([first as u64, end as u64]);
                    let worker = rayon::current_thread_index().unwrap_or(0);
                    rec.unit(worker, rect, span, |ks| {
                        // Split the chunk at row ends; each piece is a one-row rectangle.
                        let mut rest = pixels;
                        let mut p = first;
                        while !rest.is_empty() {
                            let (x, y) = (p % width, p / width);
                            let n = (width - x).min(rest.len());
                            let (seg, tail) = std::mem::take(&mut rest).split_at_mut(n);
                            render_row(job, camera, y as u32, x as u32, seg, ks);
                            rest = tail;
                            p += n;
                        }
                    });
                });
        })?;
        rec.finish(self.name(), job.threads)
    }
}
