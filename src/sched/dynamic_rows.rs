//! Rows handed out dynamically in chunks: the analogue of CyclesPhi's
//! `#pragma omp parallel for schedule(dynamic, chunk)` over image rows, on rayon.
//!
//! OpenMP's `dynamic` schedule gives each idle thread the next `chunk` iterations from a
//! shared counter. Rayon has no shared counter, but `with_max_len(1)` over chunks of rows
//! makes every chunk its own stealable task, which has the same effect: no thread idles
//! while a chunk is left. Chunk 1 balances best; larger chunks trade balance for fewer
//! scheduling events and better locality.

use super::{RenderJob, RunStats, Scheduler, render_row};
use crate::film::{Film, Rect};
use crate::sampler::Sampler;
use crate::sched::stats::Recorder;
use rayon::prelude::*;

/// `dynamic-rows`: each task is `chunk` consecutive rows.
#[derive(Clone, Copy, Debug)]
pub struct DynamicRows {
    pub chunk: u32,
}

impl Default for DynamicRows {
    fn default() -> Self {
        DynamicRows { chunk: 1 }
    }
}

impl Scheduler for DynamicRows {
    fn name(&self) -> String {
        format!("dynamic-rows(chunk={})", self.chunk)
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        let width = film.width;
        let chunk = self.chunk.max(1);
        let pixels_per_chunk = chunk as usize * width as usize;
        let rec = Recorder::for_job(job, film.height.div_ceil(chunk) as usize);
        let camera = job.camera();
        job.install(|| {
            film.pixels
                .par_chunks_mut(pixels_per_chunk)
                .with_max_len(1)
                .enumerate()
                .for_each(|(i, pixels)| {
                    let y0 = i as u32 * chunk;
                    let rows = (pixels.len() / width as usize) as u32;
                    let rect = Rect::new(0, y0, width, y0 + rows);
                    let worker = rayon::current_thread_index().unwrap_or(0);
                    rec.unit(worker, rect, None, |ks| {
                        for (r, row) in pixels.chunks_mut(width as usize).enumerate() {
                            render_row(job, camera, y0 + r as u32, 0, row, ks);
                        }
                    });
                });
        })?;
        rec.finish(self.name(), job.threads)
    }
}
