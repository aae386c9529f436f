//! Rows handed out dynamically in chunks: the analogue of CyclesPhi's
//! `#pragma omp parallel for schedule(dynamic, chunk)` over image rows, on rayon.

use super::{RenderJob, RunStats, Scheduler, UnitRecord, thread_pool};
use crate::film::{Film, Rect};
use crate::kernel::{KernelStats, render_rect};
use crate::sampler::Sampler;
use rayon::prelude::*;
use std::sync::Mutex;
use std::time::Instant;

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
        let pool = thread_pool(job.threads)?;
        let width = film.width;
        let chunk = self.chunk.max(1);
        let rows_per_chunk = chunk as usize * width as usize;
        let start = Instant::now();
        let records = Mutex::new(Vec::new());
        let total = Mutex::new(KernelStats::default());
        pool.install(|| {
            film.pixels
                .par_chunks_mut(rows_per_chunk)
                .with_max_len(1)
                .enumerate()
                .for_each(|(i, pixels)| {
                    let y0 = i as u32 * chunk;
                    let rect = Rect::new(0, y0, width, y0 + (pixels.len() / width as usize) as u32);
                    let t0 = start.elapsed().as_nanos() as u64;
                    let mut ks = KernelStats::default();
                    render_rect(
                        job.scene,
                        job.sampler,
                        rect,
                        job.samples.clone(),
                        pixels,
                        &mut ks,
                    );
                    let t1 = start.elapsed().as_nanos() as u64;
                    job.progress.advance(ks.samples);
                    records.lock().unwrap().push(UnitRecord {
                        rect,
                        worker: rayon::current_thread_index().unwrap_or(0) as u32,
                        start_ns: t0,
                        end_ns: t1,
                        samples: ks.samples,
                    });
                    total.lock().unwrap().add(&ks);
                });
        });
        let mut units = records.into_inner().unwrap();
        units.sort_by_key(|u| (u.start_ns, u.rect.y0));
        Ok(RunStats {
            scheduler: self.name(),
            threads: job.threads,
            wall_ns: start.elapsed().as_nanos() as u64,
            kernel: total.into_inner().unwrap(),
            units,
        })
    }
}
