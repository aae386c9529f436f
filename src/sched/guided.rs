//! Guided job sizes for the distributed master–worker (`mpi-master-worker --job
//! guided[:MIN]`): ptlab's own tail-aware job list, not CyclesPhi's (whose job is always one
//! image row).
//!
//! **Why.** With one-row jobs the last jobs of a render finish at different times on
//! different ranks, and the ranks that finish first sit idle: the tail costs on the order
//! of half a row's time per rank. At 64 Salomon nodes a rank renders only 16–17 rows of
//! the slides' 1920×1080 benchmark, so that tail is a few per cent of the wall time
//! (`simulate --profile beyond`). Smaller jobs at the end shorten it; smaller jobs
//! throughout would cost messages and in-rank parallelism for nothing.
//!
//! **The rule** is OpenMP's `schedule(guided, MIN)` (OpenMP 5.2, §11.5.3, worksharing-loop
//! `schedule` clause: "the size of each chunk is proportional to the number of unassigned
//! iterations divided by the number of threads in the team, decreasing to 1 … with the
//! restriction that the chunks do not contain fewer than k iterations (except for the
//! chunk that contains the sequentially last iteration)"), with libgomp's constant of
//! proportionality (`gomp_iter_guided_next_locked`: `q = ceil(n / nthreads)`, raised to
//! `chunk_size`), over the image's pixels in scanline order and with the rendering ranks
//! as the team. Two changes make it a list of film rectangles that suits an image:
//!
//! * a job never crosses a row end and is at most one row (CyclesPhi's job): a chunk of
//!   guided's early, large sizes would put many contiguous rows of one image region on
//!   one rank, whose cost the rule cannot know (guided assumes equal iterations);
//! * a job that would leave fewer than MIN pixels at its row's end takes them too, so no
//!   fragment shorter than MIN is made (only a row narrower than MIN is shorter).
//!
//! So a render is one-row jobs while at least one row per rank remains unassigned, then
//! partial-row jobs shrinking to MIN pixels. The default MIN is the rank's render threads
//! × the task size: a rank renders a job in `--task-px` pixel rayon tasks
//! (`master_worker::render_job`; 16 by default for `blocking-rounds`/`async`, 1 for
//! `cyclesphi`), and MIN is the smallest job that still gives every thread one task. The
//! rule follows the task size (threads × task px), so `--task-px 1` makes MIN = threads:
//! a stated rule, not a tuned number.
//!
//! The sizes depend only on how many pixels were handed out before, not on which rank took
//! them, so the list is fixed up front from (width, height, ranks, MIN): the same on every
//! rank and in the simulator (`sim::policies`), and a checkpoint's job ids keep their
//! meaning when a resume runs on another rank count (the checkpoint records the ranks the
//! list was made for).

use crate::film::Rect;

/// The default pixels per in-rank render task of a `blocking-rounds` or `async` job
/// (`master_worker::render_job`, `--task-px`; the simulator's default alike).
pub const RANK_CHUNK_PX: u32 = 16;

/// The default MIN for `threads` render threads per rank rendering `task_px`-pixel tasks:
/// one task per thread.
pub fn default_min(threads: usize, task_px: u32) -> u32 {
    (threads.max(1) as u32).saturating_mul(task_px.max(1))
}

/// A guided shape's `(min, workers)` with its open (0) fields filled for a run of
/// `workers` rendering ranks of `threads` threads rendering `task_px`-pixel tasks: MIN =
/// [`default_min`], the workers from the run. The real scheduler's and the simulator's
/// `JobShape::resolve` both use it, so a modelled list is the list that is rendered.
pub fn resolve((min, w): (u32, u32), workers: u32, threads: usize, task_px: u32) -> (u32, u32) {
    (
        if min == 0 {
            default_min(threads, task_px)
        } else {
            min
        },
        if w == 0 { workers.max(1) } else { w },
    )
}

/// The guided job list of a `width × height` image for `workers` rendering ranks, jobs of
/// at least `min` pixels (see the module doc), in scanline order. Covers every pixel once.
pub fn jobs(width: u32, height: u32, workers: u32, min: u32) -> Vec<Rect> {
    let (w, p, min) = (width as u64, workers.max(1) as u64, min.max(1) as u64);
    let total = w * height as u64;
    let mut out = Vec::new();
    let mut i = 0u64;
    while i < total {
        // libgomp's guided size for the unassigned pixels, at least MIN.
        let size = (total - i).div_ceil(p).max(min);
        let (y, x) = (i / w, i % w);
        let rest = w - x;
        let mut len = size.min(rest);
        if rest - len < min {
            len = rest;
        }
        out.push(Rect::new(
            x as u32,
            y as u32,
            (x + len) as u32,
            y as u32 + 1,
        ));
        i += len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Property: the list covers every pixel exactly once, in scanline order.
    #[test]
    fn covers_the_image_once_in_order() {
        for (w, h, p, min) in [
            (30, 17, 4, 5),
            (1, 9, 3, 16),
            (64, 64, 2, 16),
            (7, 3, 100, 1),
        ] {
            let jobs = jobs(w, h, p, min);
            let mut seen = vec![0u8; (w * h) as usize];
            let mut last = None;
            for r in &jobs {
                assert_eq!(r.height(), 1, "{r:?}");
                let first = r.y0 * w + r.x0;
                if let Some(l) = last {
                    assert_eq!(first, l, "scanline order");
                }
                last = Some(first + r.width());
                for x in r.x0..r.x1 {
                    seen[(r.y0 * w + x) as usize] += 1;
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{w}x{h} p={p}");
        }
    }

    /// Property: whole rows while a row per worker remains; after that every job is the
    /// guided size ceil(unassigned / workers) (at least MIN), cut at its row's end, or
    /// less than MIN longer (the fragment rule) — and the tail reaches MIN-pixel jobs.
    #[test]
    fn rows_then_shrinking_partial_rows() {
        let (w, h, p, min) = (1920u32, 1080u32, 64u32, 384u32);
        let jobs = jobs(w, h, p, min);
        let mut assigned = 0u64;
        for r in &jobs {
            let remaining = (w * h) as u64 - assigned;
            if remaining >= p as u64 * w as u64 {
                assert_eq!(r.width(), w, "a whole row at {remaining} unassigned pixels");
            }
            let size = remaining.div_ceil(p as u64).max(min as u64);
            let cut = size.min((w - r.x0) as u64);
            let got = r.width() as u64;
            assert!(got >= min as u64, "{r:?} below MIN");
            assert!(
                got >= cut && got < cut + min as u64,
                "{r:?}: guided size {size}"
            );
            assigned += r.area();
        }
        let tail = jobs.iter().rev().take(p as usize);
        assert!(
            tail.map(|r| r.width()).all(|x| x < 2 * min),
            "the last jobs are ≈ MIN"
        );
        // One worker: exactly the one-row jobs of `rows:1`.
        let one = super::jobs(w, 8, 1, min);
        assert_eq!(one.len(), 8);
        assert!(one.iter().all(|r| r.width() == w));
        assert_eq!(default_min(24, 16), 384);
        assert_eq!(default_min(24, 1), 24);
    }
}
