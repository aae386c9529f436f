//! The `Scheduler` seam: who renders which pixels, when, on which thread.
//!
//! A scheduler splits the image into work units, hands them to workers, and writes every
//! pixel's accumulator exactly once per sample range. It never touches light transport: it
//! only calls [`crate::kernel::render_rect`]. Because the kernel adds each pixel's samples
//! in index order into that pixel's own accumulator, the image cannot depend on the
//! scheduling policy, the thread count or the work-unit shape.

pub mod dynamic_rows;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod stats;

pub use dynamic_rows::DynamicRows;
pub use stats::{RunStats, UnitRecord};

use crate::film::Film;
use crate::sampler::Sampler;
use crate::scene::Scene;
use std::ops::Range;

/// Receives progress (in camera samples) from workers; must be cheap and thread-safe.
pub trait Progress: Sync {
    fn advance(&self, samples: u64);
}

/// A progress sink that ignores everything.
pub struct NoProgress;

impl Progress for NoProgress {
    fn advance(&self, _samples: u64) {}
}

/// What to render.
pub struct RenderJob<'a, S: Sampler + ?Sized> {
    pub scene: &'a Scene,
    pub sampler: &'a S,
    /// Sample indices to add to every pixel (e.g. `0..spp`, or `k..k+1` for a frame).
    pub samples: Range<u32>,
    /// Worker threads.
    pub threads: usize,
    pub progress: &'a dyn Progress,
}

/// A policy for distributing a [`RenderJob`] over workers.
pub trait Scheduler: Sync {
    /// Name with parameters, as in provenance (`dynamic-rows(chunk=1)`).
    fn name(&self) -> String;
    /// Renders the job into `film` (whose accumulators may hold earlier samples).
    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats>;
}

/// A rayon pool with exactly `threads` workers, so thread-count experiments mean what they
/// say regardless of the global pool.
pub fn thread_pool(threads: usize) -> crate::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .thread_name(|i| format!("ptlab-worker-{i}"))
        .build()
        .map_err(|e| crate::Error::Invalid(format!("cannot start {threads} worker threads: {e}")))
}
