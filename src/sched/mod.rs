//! The `Scheduler` seam: who renders which pixels, when, on which thread.
//!
//! A scheduler splits the image into work units, hands them to workers, and writes every
//! pixel's accumulator exactly once per sample range. It never touches light transport: it
//! only calls the kernel's rectangle loop ([`render_unit`], a thin wrapper over
//! [`crate::kernel::render_rect_with_camera`]). Because the kernel adds each pixel's
//! samples in index order into that pixel's own accumulator, the image cannot depend on
//! the scheduling policy, the thread count or the work-unit shape — `tests/determinism.rs`
//! holds this for every scheduler here.
//!
//! The policies are the ones the CyclesPhi slides and code compare:
//!
//! | module | policy | origin |
//! |---|---|---|
//! | [`static_tiles`] | tiles assigned up front, block or round-robin | OpenMP `schedule(static)` / `schedule(static,1)` |
//! | [`static_rows`] | one contiguous band of rows per thread | CyclesPhi's static ROW split |
//! | [`dynamic_rows`] | rows handed out in chunks | `#pragma omp parallel for schedule(dynamic, N)` |
//! | [`dynamic_pixels`] | pixels handed out in chunks of 1…256 | CyclesPhi's per-pixel `schedule(dynamic, 1)` loop |
//! | [`tile_stack`] | std threads popping tiles from one shared stack | Cycles' pthread `TileManager` |
//! | [`work_stealing`] | recursive split, `rayon::join` | Blumofe & Leiserson 1999 |
//! | [`balanced_rows`] | pilot-timed rows cut into equal-cost bands | CyclesPhi's `CLIENT_MPI_LOAD_BALANCING_LINES` |
//!
//! Workers write disjoint film regions through safe split borrows ([`views`]); no
//! `unsafe` anywhere in this module.

pub mod balanced_rows;
pub mod dynamic_pixels;
pub mod dynamic_rows;
pub mod guided;
pub mod interactive;
pub mod jobs;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod registry;
pub mod static_rows;
pub mod static_tiles;
pub mod stats;
pub mod tile_order;
pub mod tile_stack;
pub mod views;
pub mod work_stealing;

pub use balanced_rows::BalancedRows;
pub use dynamic_pixels::DynamicPixels;
pub use dynamic_rows::DynamicRows;
pub use interactive::{FrameRecord, InteractiveStats, Orbit, render_interactive};
pub use registry::{AnyScheduler, SchedulerArgs, build, list, run_render};
pub use static_rows::StaticRows;
pub use static_tiles::{Assign, StaticTiles};
pub use stats::{PilotStats, RunStats, StatsSummary, UnitRecord};
pub use tile_order::{TileGrid, TileOrder, TileSize};
pub use tile_stack::TileStack;
pub use work_stealing::WorkStealing;

use crate::film::{Film, PixelAccum, Rect};
use crate::kernel::KernelStats;
use crate::sampler::Sampler;
use crate::scene::{Camera, Scene};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// Renders through this camera instead of `scene.camera()` (the interactive mode's
    /// orbit moves the camera while the scene stays immutable and shared). Must have the
    /// film's resolution.
    pub camera: Option<Camera>,
    /// A rayon pool to reuse (it must have exactly `threads` workers). Rayon-based
    /// schedulers otherwise build a pool per call, which costs ~0.1 ms — noise offline,
    /// but visible in interactive frame latency, so [`render_interactive`] passes one.
    pub pool: Option<&'a rayon::ThreadPool>,
    /// Cooperative stop flag. Schedulers check it before each work unit (never inside
    /// one, so a pixel never holds part of a unit's samples) and skip the units left once
    /// it is set; the render then fails with [`crate::Error::Cancelled`] and the film holds
    /// a partial pass that the caller must discard (see [`crate::checkpoint`], which keeps
    /// the film of the last completed pass). A pass whose units had all started before the
    /// flag was set completes normally. Shared-memory schedulers only; the MPI ones ignore it.
    pub cancel: Option<&'a AtomicBool>,
    /// Gentle stop flag: [`crate::checkpoint::render_passes`] lets the pass in flight
    /// complete and starts no further pass once it is set (the first SIGINT/SIGTERM of
    /// `ptlab render`; a second one sets [`RenderJob::cancel`]). Schedulers ignore it.
    pub finish: Option<&'a AtomicBool>,
}

impl<'a, S: Sampler + ?Sized> RenderJob<'a, S> {
    /// A job with no progress sink, the scene's camera and a pool built per call.
    pub fn new(scene: &'a Scene, sampler: &'a S, samples: Range<u32>, threads: usize) -> Self {
        RenderJob {
            scene,
            sampler,
            samples,
            threads,
            progress: &NoProgress,
            camera: None,
            pool: None,
            cancel: None,
            finish: None,
        }
    }

    /// Whether the job's stop flag is set.
    #[inline]
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Whether the job's gentle stop flag ([`RenderJob::finish`]) is set.
    #[inline]
    pub fn finishing(&self) -> bool {
        self.finish.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// The camera the job renders through.
    pub fn camera(&self) -> &Camera {
        self.camera.as_ref().unwrap_or_else(|| self.scene.camera())
    }

    /// The same job over other sample indices (interactive frames, pilot passes).
    pub fn with_samples(&self, samples: Range<u32>) -> RenderJob<'a, S> {
        RenderJob {
            scene: self.scene,
            sampler: self.sampler,
            samples,
            threads: self.threads,
            progress: self.progress,
            camera: self.camera,
            pool: self.pool,
            cancel: self.cancel,
            finish: self.finish,
        }
    }

    /// Checks what every scheduler relies on, so that a bad job is an error and never a
    /// panic inside a worker: at least one thread, a non-empty film matching the camera's
    /// resolution, and a sample range the sampler can serve.
    pub fn validate(&self, film: &Film) -> crate::Result<()> {
        if self.threads == 0 {
            return Err(crate::Error::Invalid("threads must be at least 1".into()));
        }
        let cam = self.camera();
        if film.width == 0 || film.height == 0 {
            return Err(crate::Error::Invalid(format!(
                "empty film ({}x{})",
                film.width, film.height
            )));
        }
        if film.pixels.len() != film.width as usize * film.height as usize {
            return Err(crate::Error::Invalid(format!(
                "film holds {} pixels, {}x{} expected",
                film.pixels.len(),
                film.width,
                film.height
            )));
        }
        if (cam.width, cam.height) != (film.width, film.height) {
            return Err(crate::Error::Invalid(format!(
                "film is {}x{} but the camera renders {}x{}",
                film.width, film.height, cam.width, cam.height
            )));
        }
        if self.samples.start > self.samples.end {
            return Err(crate::Error::Invalid(format!(
                "empty sample range {}..{}",
                self.samples.start, self.samples.end
            )));
        }
        crate::kernel::validate_job(self.scene, self.sampler, self.samples.end)
    }

    /// Runs `f` inside the job's pool, or inside a fresh pool of `threads` workers.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> crate::Result<R> {
        match self.pool {
            Some(p) if p.current_num_threads() == self.threads => Ok(p.install(f)),
            Some(p) => Err(crate::Error::Invalid(format!(
                "the job's pool has {} threads but the job asks for {}",
                p.current_num_threads(),
                self.threads
            ))),
            None => Ok(thread_pool(self.threads)?.install(f)),
        }
    }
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

/// Renders one work unit given as the row slices of `rect` (`rows[i]` is film row
/// `rect.y0 + i`, columns `x0..x1`): the one place schedulers call the kernel. Each row
/// is a contiguous slice of the film, rendered in place by one kernel call for the whole
/// unit ([`crate::kernel::render_rows_with_camera`]), so no scratch copy is needed and
/// nothing is allocated.
#[inline]
pub fn render_unit<S: Sampler + ?Sized>(
    job: &RenderJob<'_, S>,
    rect: Rect,
    rows: &mut [&mut [PixelAccum]],
    stats: &mut KernelStats,
) {
    debug_assert_eq!(rows.len() as u32, rect.height());
    crate::kernel::render_rows_with_camera(
        job.scene,
        job.sampler,
        job.camera(),
        rect,
        rows,
        job.samples.clone(),
        stats,
    );
}

/// Renders pixels `x0..x0 + row.len()` of film row `y` in place.
#[inline]
pub fn render_row<S: Sampler + ?Sized>(
    job: &RenderJob<'_, S>,
    camera: &Camera,
    y: u32,
    x0: u32,
    row: &mut [PixelAccum],
    stats: &mut KernelStats,
) {
    let rect = Rect::new(x0, y, x0 + row.len() as u32, y + 1);
    crate::kernel::render_rect_with_camera(
        job.scene,
        job.sampler,
        camera,
        rect,
        job.samples.clone(),
        row,
        stats,
    );
}
