//! Interactive frames over MPI — CyclesPhi's interactive mode ("Interactive rendering using
//! OpenMP and MPI"): every frame is one sample per pixel; every rank renders its fixed rows
//! over their pixels one at a time (`omp parallel for schedule(dynamic, 1)`), converts them
//! to display pixels and Gatherv's them to rank 0.
//!
//! Which rows a rank renders ([`RowLayout`]): `interleaved` — row `y` on rank `y mod n`,
//! the reading of the slides' "one row to one node" that spreads expensive image regions
//! over every rank (the default: the simulator's reproduction of the slides' interactive
//! table needs it, `experiments/simulate.rs`, profile `cyclesphi`); `contiguous` — one band
//! of rows per rank.
//!
//! Frame `k` uses sample index `k`, and each rank keeps its rows' accumulators, so after N
//! frames the image (gathered once more in full at the end) equals an N-spp offline render
//! bit for bit.

use super::wire::{FrameFormat, WORDS_PER_PIXEL, decode_pixels, encode_pixels};
use super::{CommStats, Mpi, gather_comm_stats};
use crate::film::{Film, PixelAccum};
use crate::kernel::{KernelStats, render_pixel};
use crate::sampler::Sampler;
use crate::scene::Scene;
pub use crate::sched::jobs::RowLayout;
use mpi::datatype::PartitionMut;
use mpi::traits::*;
use rayon::prelude::*;
use std::time::Instant;

/// Rank 0's view of an interactive run.
#[derive(Debug, serde::Serialize)]
pub struct InteractiveOutcome {
    #[serde(skip)]
    pub film: Film,
    pub format: FrameFormat,
    pub rows: RowLayout,
    /// Seconds per frame, as seen by rank 0 (from the frame's start broadcast to the end of
    /// its gather).
    pub frame_seconds: Vec<f64>,
    /// Display bytes gathered per frame.
    pub bytes_per_frame: u64,
    pub comm: Vec<CommStats>,
    pub kernel: KernelStats,
}

fn gatherv<T: mpi::datatype::Equivalence + Default + Clone>(
    mpi: &Mpi,
    send: &[T],
    counts: &[i32],
    comm: &mut CommStats,
) -> Option<Vec<T>> {
    let root = mpi.world.process_at_rank(0);
    if mpi.rank == 0 {
        let displs: Vec<i32> = counts
            .iter()
            .scan(0, |a, &c| {
                let d = *a;
                *a += c;
                Some(d)
            })
            .collect();
        let mut buf = vec![T::default(); counts.iter().sum::<i32>() as usize];
        comm.timed(|| {
            let mut part = PartitionMut::new(&mut buf[..], counts, &displs[..]);
            root.gather_varcount_into_root(send, &mut part);
        });
        comm.received(buf.len() * std::mem::size_of::<T>());
        Some(buf)
    } else {
        comm.timed(|| root.gather_varcount_into(send));
        comm.sent(std::mem::size_of_val(send));
        None
    }
}

/// Runs `frames` interactive frames on every rank; rank 0 gets the outcome.
pub fn render<S: Sampler + ?Sized>(
    mpi: &Mpi,
    scene: &Scene,
    sampler: &S,
    frames: u32,
    format: FrameFormat,
    layout: RowLayout,
    threads: usize,
) -> crate::Result<Option<InteractiveOutcome>> {
    let cam = scene.camera();
    let (w, h) = (cam.width, cam.height);
    let ranks = mpi.size as u32;
    let all_rows: Vec<Vec<u32>> = (0..ranks).map(|r| layout.rows(h, r, ranks)).collect();
    let my_rows = &all_rows[mpi.rank as usize];
    let pool = crate::sched::thread_pool(threads)?;
    let wpx = w as usize;
    let mut acc = vec![PixelAccum::default(); my_rows.len() * wpx];
    let mut comm = CommStats {
        rank: mpi.rank,
        ..Default::default()
    };
    let mut kernel = KernelStats::default();
    let root = mpi.world.process_at_rank(0);
    let bpp = format.bytes_per_pixel();
    let counts: Vec<i32> = all_rows
        .iter()
        .map(|r| (r.len() * wpx * bpp) as i32)
        .collect();
    let mut frame_seconds = Vec::with_capacity(frames as usize);
    let mut display = Vec::new();
    let mut last_frame = None;
    for k in 0..frames {
        let mut go = k;
        let t = Instant::now();
        comm.timed(|| root.broadcast_into(&mut go));
        let t_render = Instant::now();
        // Pixels one at a time across the pool (`schedule(dynamic, 1)`).
        let ks: KernelStats = pool.install(|| {
            acc.par_iter_mut()
                .enumerate()
                .with_max_len(1)
                .map(|(i, a)| {
                    let mut ks = KernelStats::default();
                    let (x, y) = ((i % wpx) as u32, my_rows[i / wpx]);
                    render_pixel(scene, sampler, [x, y], k..k + 1, a, &mut ks);
                    ks
                })
                .reduce(KernelStats::default, |mut a, b| {
                    a.add(&b);
                    a
                })
        });
        comm.busy_seconds += t_render.elapsed().as_secs_f64();
        kernel.add(&ks);
        format.encode(&acc, &mut display);
        last_frame = gatherv(mpi, &display[..], &counts, &mut comm);
        if mpi.rank == 0 {
            frame_seconds.push(t.elapsed().as_secs_f64());
        }
    }
    let _ = last_frame;
    // The final accumulators, in full precision, so the result is exact.
    let mut words = Vec::with_capacity(acc.len() * WORDS_PER_PIXEL);
    encode_pixels(&acc, &mut words);
    let wcounts: Vec<i32> = all_rows
        .iter()
        .map(|r| (r.len() * wpx * WORDS_PER_PIXEL) as i32)
        .collect();
    let full = gatherv(mpi, &words[..], &wcounts, &mut comm);
    let mut kernel_all = [
        kernel.samples as f64,
        kernel.rays as f64,
        kernel.shadow_rays as f64,
        kernel.nonfinite as f64,
    ];
    let mut sums = [0f64; 4];
    comm.timed(|| {
        if mpi.rank == 0 {
            root.reduce_into_root(
                &kernel_all[..],
                &mut sums[..],
                mpi::collective::SystemOperation::sum(),
            );
        } else {
            root.reduce_into(&kernel_all[..], mpi::collective::SystemOperation::sum());
        }
    });
    kernel_all = sums;
    let all = gather_comm_stats(mpi, comm);
    Ok(full.map(|words| {
        let mut film = Film::new(w, h);
        let mut px = Vec::new();
        decode_pixels(&words, &mut px);
        // The gathered pixels are rank by rank, each rank's rows in order.
        let mut rows = px.chunks_exact(wpx);
        for y in all_rows.iter().flatten() {
            let row = rows.next().expect("every gathered row");
            let s = *y as usize * wpx;
            film.pixels[s..s + wpx].copy_from_slice(row);
        }
        InteractiveOutcome {
            film,
            format,
            rows: layout,
            frame_seconds,
            bytes_per_frame: w as u64 * h as u64 * bpp as u64,
            comm: all.unwrap_or_default(),
            kernel: KernelStats {
                samples: kernel_all[0] as u64,
                rays: kernel_all[1] as u64,
                shadow_rays: kernel_all[2] as u64,
                nonfinite: kernel_all[3] as u64,
            },
        }
    }))
}
