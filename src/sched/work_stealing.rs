//! Work stealing over a recursive split of the image: the region is halved along its
//! longer side with `rayon::join` until it is at most `min_split` pixels on each side.
//! Each worker runs its own half depth-first and idle workers steal the oldest (largest)
//! pending halves from the others' deques — Blumofe & Leiserson, "Scheduling
//! multithreaded computations by work stealing" (J. ACM 46(5), 1999), the scheduler
//! behind Cilk and rayon. Big pieces move between threads only when someone is idle, so
//! it balances like a dynamic schedule while keeping spatial locality like static tiles.

use super::views::{RectView, rect_views};
use super::{RenderJob, RunStats, Scheduler, render_unit};
use crate::film::{Film, Rect};
use crate::sampler::Sampler;
use crate::sched::stats::Recorder;

/// `work-stealing`.
#[derive(Clone, Copy, Debug)]
pub struct WorkStealing {
    /// Leaves are at most `min_split × min_split` pixels.
    pub min_split: u32,
}

impl Default for WorkStealing {
    fn default() -> Self {
        WorkStealing { min_split: 16 }
    }
}

/// The two halves of `r` (split across its longer side), or `None` for a leaf.
fn split(r: Rect, min: u32) -> Option<(Rect, Rect)> {
    let (w, h) = (r.width(), r.height());
    if w <= min && h <= min {
        None
    } else if w >= h {
        let xm = r.x0 + w / 2;
        Some((
            Rect::new(r.x0, r.y0, xm, r.y1),
            Rect::new(xm, r.y0, r.x1, r.y1),
        ))
    } else {
        let ym = r.y0 + h / 2;
        Some((
            Rect::new(r.x0, r.y0, r.x1, ym),
            Rect::new(r.x0, ym, r.x1, r.y1),
        ))
    }
}

/// The leaves of `r`'s split tree, depth first (left before right).
fn leaves(r: Rect, min: u32, out: &mut Vec<Rect>) {
    match split(r, min) {
        None => out.push(r),
        Some((a, b)) => {
            leaves(a, min, out);
            leaves(b, min, out);
        }
    }
}

fn leaf_count(r: Rect, min: u32) -> usize {
    match split(r, min) {
        None => 1,
        Some((a, b)) => leaf_count(a, min) + leaf_count(b, min),
    }
}

impl Scheduler for WorkStealing {
    fn name(&self) -> String {
        format!("work-stealing(min-split={})", self.min_split)
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        let min = self.min_split.max(1);
        let root = Rect::new(0, 0, film.width, film.height);
        let mut rects = Vec::new();
        leaves(root, min, &mut rects);
        let rec = Recorder::for_job(job, rects.len());
        // Views in depth-first leaf order: every subtree owns a contiguous run of them, so
        // the recursion hands each half its own `&mut` sub-slice.
        let mut views = rect_views(film, &rects)?;

        fn go<S: Sampler + ?Sized>(
            job: &RenderJob<'_, S>,
            rec: &Recorder<'_>,
            r: Rect,
            min: u32,
            views: &mut [RectView<'_>],
        ) {
            match split(r, min) {
                None => {
                    let v = &mut views[0];
                    let worker = rayon::current_thread_index().unwrap_or(0);
                    rec.unit(worker, v.rect, None, |ks| {
                        render_unit(job, v.rect, &mut v.rows, ks)
                    });
                }
                Some((a, b)) => {
                    let (va, vb) = views.split_at_mut(leaf_count(a, min));
                    rayon::join(|| go(job, rec, a, min, va), || go(job, rec, b, min, vb));
                }
            }
        }
        job.install(|| go(job, &rec, root, min, &mut views))?;
        rec.finish(self.name(), job.threads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaves_partition_and_respect_min() {
        let root = Rect::new(0, 0, 100, 37);
        let mut out = Vec::new();
        leaves(root, 16, &mut out);
        assert_eq!(out.len(), leaf_count(root, 16));
        assert!(out.iter().all(|r| r.width() <= 16 && r.height() <= 16));
        assert_eq!(out.iter().map(|r| r.area()).sum::<u64>(), 3700);
    }
}
