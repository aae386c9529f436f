//! Cycles' original CPU design (Blender ≤ 2.9x, `device_cpu.cpp` + `TileManager`): the
//! image is cut into tiles pushed on one shared stack, and `threads` POSIX threads each
//! pop a tile, render it whole, and pop the next until the stack is empty — "1 tile ×
//! 1 core × 1 thread" in the CyclesPhi slides. Built on `std::thread` and a `Mutex`-guarded
//! `Vec` on purpose (no rayon), so the experiment measures that design and its lock, not
//! rayon's deques.
//!
//! The tail effect is its weakness: once the stack is empty, a thread that just popped a
//! big, expensive tile keeps running while the others idle; smaller tiles or an order that
//! hands out costly tiles first ([`TileOrder`]) shorten that tail.

use super::views::{RectView, rect_views};
use super::{RenderJob, RunStats, Scheduler, TileGrid, TileOrder, TileSize, render_unit};
use crate::film::Film;
use crate::sampler::Sampler;
use crate::sched::stats::Recorder;
use std::sync::Mutex;

/// `tile-stack`.
#[derive(Clone, Copy, Debug, Default)]
pub struct TileStack {
    pub tile: TileSize,
    pub order: TileOrder,
}

impl Scheduler for TileStack {
    fn name(&self) -> String {
        format!("tile-stack(tile={},order={})", self.tile, self.order)
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        let rects = TileGrid::new(film.width, film.height, self.tile).rects(self.order);
        let rec = Recorder::for_job(job, rects.len());
        // The stack's top is the end of the Vec: push in reverse so tiles pop in `order`.
        let mut views: Vec<RectView<'_>> = rect_views(film, &rects)?;
        views.reverse();
        let stack = Mutex::new(views);
        std::thread::scope(|s| {
            for worker in 0..job.threads {
                let (rec, stack) = (&rec, &stack);
                s.spawn(move || {
                    loop {
                        // The guard is dropped at the end of this statement, so the lock
                        // is held only for the pop, never while rendering.
                        let next = stack.lock().unwrap_or_else(|e| e.into_inner()).pop();
                        let Some(mut v) = next else { break };
                        rec.unit(worker, v.rect, None, |ks| {
                            render_unit(job, v.rect, &mut v.rows, ks)
                        });
                    }
                });
            }
        });
        rec.finish(self.name(), job.threads)
    }
}
