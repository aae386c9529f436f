//! Tiles assigned to threads before rendering starts, never rebalanced: the analogue of
//! OpenMP's `schedule(static)` (contiguous blocks of iterations per thread, `block`) and
//! `schedule(static, 1)` (round-robin, `cyclic`) over a scanline-ordered tile list.
//!
//! It is the baseline the dynamic policies are measured against: zero coordination cost,
//! but a thread whose tiles happen to be expensive (glossy objects, the light) finishes
//! last while the others idle. Cyclic assignment interleaves neighbouring tiles, which
//! spreads spatially clustered cost over threads.

use super::views::{RectView, rect_views};
use super::{RenderJob, RunStats, Scheduler, TileGrid, TileOrder, TileSize, render_unit};
use crate::film::Film;
use crate::sampler::Sampler;
use crate::sched::stats::Recorder;
use serde::{Deserialize, Serialize};
use std::fmt;

/// How tiles are dealt to threads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Assign {
    /// Thread `t` of `T` gets tiles `[t·n/T, (t+1)·n/T)` of the scanline order.
    #[default]
    Block,
    /// Tile `i` goes to thread `i mod T`.
    Cyclic,
}

impl fmt::Display for Assign {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Assign::Block => "block",
            Assign::Cyclic => "cyclic",
        })
    }
}

/// `static-tiles`.
#[derive(Clone, Copy, Debug, Default)]
pub struct StaticTiles {
    pub tile: TileSize,
    pub assign: Assign,
}

impl StaticTiles {
    /// The worker tile `i` of `n` goes to.
    pub fn owner(&self, i: usize, n: usize, threads: usize) -> usize {
        match self.assign {
            // Largest t with t·n/T <= i, i.e. the block [t·n/T, (t+1)·n/T) holding i.
            Assign::Block => ((i * threads + threads - 1) / n.max(1)).min(threads - 1),
            Assign::Cyclic => i % threads,
        }
    }
}

impl Scheduler for StaticTiles {
    fn name(&self) -> String {
        format!("static-tiles(tile={},assign={})", self.tile, self.assign)
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        job.validate(film)?;
        let threads = job.threads;
        let rects = TileGrid::new(film.width, film.height, self.tile).rects(TileOrder::Scanline);
        let n = rects.len();
        let rec = Recorder::for_job(job, n);
        let mut per_thread: Vec<Vec<RectView<'_>>> = (0..threads).map(|_| Vec::new()).collect();
        for (i, v) in rect_views(film, &rects)?.into_iter().enumerate() {
            per_thread[self.owner(i, n, threads)].push(v);
        }
        std::thread::scope(|s| {
            for (worker, views) in per_thread.into_iter().enumerate() {
                let rec = &rec;
                s.spawn(move || {
                    for mut v in views {
                        rec.unit(worker, v.rect, None, |ks| {
                            render_unit(job, v.rect, &mut v.rows, ks)
                        });
                    }
                });
            }
        });
        rec.finish(self.name(), threads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Block assignment matches OpenMP `schedule(static)`: contiguous, sizes differ by ≤ 1.
    #[test]
    fn block_owner_is_contiguous_and_even() {
        let s = StaticTiles {
            assign: Assign::Block,
            ..Default::default()
        };
        for (n, t) in [(10usize, 3usize), (3, 8), (64, 2), (7, 7)] {
            let owners: Vec<usize> = (0..n).map(|i| s.owner(i, n, t)).collect();
            assert!(owners.windows(2).all(|w| w[0] <= w[1]), "{owners:?}");
            let mut counts = vec![0usize; t];
            for &o in &owners {
                counts[o] += 1;
            }
            let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
            assert!(hi - lo <= 1, "n={n} t={t}: {counts:?}");
            for (k, &c) in counts.iter().enumerate() {
                assert_eq!(c, (k + 1) * n / t - k * n / t);
            }
        }
    }
}
