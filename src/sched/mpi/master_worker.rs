//! Offline master–worker rendering over MPI.
//!
//! * `cyclesphi` — CyclesPhi's protocol, as the slides give it ("Offline rendering using
//!   OpenMP and MPI"). On every rank the main thread is the communication loop and the
//!   only thread that calls MPI (MPI is initialised `Funneled`); a render thread polls a
//!   job flag every 100 µs (the slides' `usleep(100)`) and renders the job with the
//!   rank's pool over its pixels one at a time (`omp parallel for schedule(dynamic, 1)`).
//!   The communication loop runs without pause: Gatherv of each rank's samples finished,
//!   Gatherv of the job each rank holds, Gatherv of the results of finished jobs,
//!   Scatterv of the next job (`tile_y_node++`) to every client whose job reached
//!   `end_sample` and −1 to the others, then the finish check. No round waits for a job:
//!   a client that is still rendering reports its progress and keeps rendering. A job is
//!   one image row for all samples by default (`--job rows:1`).
//! * `blocking-rounds` — ptlab's simpler collective variant (named `rounds` before #14,
//!   and wrongly called CyclesPhi's): in every round each renderer renders its current
//!   job on the main thread; the master gathers every rank's finished job (Gatherv, after
//!   a Gather of the sizes), hands every renderer its next job (Scatter) and broadcasts
//!   the finish flag. A round lasts as long as its slowest job.
//! * `async` — point-to-point request/reply: a worker sends its result and immediately gets
//!   its next job; with `prefetch` every worker holds one job in reserve, hiding the
//!   round-trip latency behind rendering.
//!
//! Every protocol renders the same job list (`--job`, [`JobShape::split`]): fixed rows or
//! tiles, or ptlab's tail-aware `guided[:MIN]` ([`crate::sched::guided`]: one-row jobs, then
//! partial rows shrinking to MIN pixels), whose open parameters rank 0 fills and broadcasts
//! (`resolve_shape`) so that every rank, and a resumed checkpoint, has the same list.
//!
//! Rank 0 keeps the image. With `master_renders` it renders jobs too (in `async` between
//! serving requests; in `cyclesphi` on its own render thread), which matters at small
//! rank counts. CyclesPhi's master (Blender on node 0) does not render.
//!
//! **Faults.** Rank 0 saves the completed jobs ([`JobsCheckpoint`]) every
//! [`Checkpointing::every`] seconds, between messages, and skips the completed jobs of a
//! checkpoint it resumes. A worker on rank 0's host that dies is named by
//! [`liveness::Watcher`]; the master's waits poll (instead of blocking in MPI) so that it
//! can then write a last checkpoint and end the job with MPI_Abort. All three protocols
//! do this (in `cyclesphi` the first Gatherv of every round is the polled wait).

use super::heartbeat;
use super::job_checkpoint::JobsCheckpoint;
use super::jobs::JobShape;
use super::liveness::{self, CheckpointState, Watcher};
use super::wire::{WORDS_PER_PIXEL, decode_pixels, encode_pixels};
use super::{CommStats, Mpi, gather_comm_stats};
use crate::checkpoint::JobIdentity;
use crate::film::{Film, PixelAccum, Rect};
use crate::kernel::{KernelStats, render_rect};
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::sched::UnitRecord;
use mpi::datatype::PartitionMut;
use mpi::traits::*;
use rayon::prelude::*;
use std::collections::VecDeque;
use std::ops::Range;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Protocol {
    /// CyclesPhi's continuous Gatherv/Scatterv loop beside a render thread.
    CyclesPhi,
    /// Rounds that wait for every renderer's job (ptlab's variant).
    BlockingRounds,
    /// Point-to-point request/reply.
    Async,
}

impl Protocol {
    /// The job shape a protocol uses when `--job` is not given: one row for CyclesPhi
    /// (the slides' job is one image row for all samples), four rows otherwise.
    pub fn default_shape(self) -> JobShape {
        match self {
            Protocol::CyclesPhi => JobShape::Rows(1),
            _ => JobShape::Rows(4),
        }
    }

    /// Pixels per rayon task inside a rank's job when `--task-px` is not given: 1 for
    /// CyclesPhi (the slides' client renders a job with `omp parallel for
    /// schedule(dynamic, 1)` over its pixels), 16 otherwise
    /// ([`crate::sched::guided::RANK_CHUNK_PX`]).
    pub fn default_task_px(self) -> usize {
        match self {
            Protocol::CyclesPhi => 1,
            _ => crate::sched::guided::RANK_CHUNK_PX as usize,
        }
    }

    /// The name `--protocol` takes.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::CyclesPhi => "cyclesphi",
            Protocol::BlockingRounds => "blocking-rounds",
            Protocol::Async => "async",
        }
    }
}

impl std::str::FromStr for Protocol {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cyclesphi" => Ok(Protocol::CyclesPhi),
            "blocking-rounds" => Ok(Protocol::BlockingRounds),
            "async" => Ok(Protocol::Async),
            "rounds" => Err(
                "protocol `rounds` is now `blocking-rounds` (rounds that wait for every job; \
                 it is not CyclesPhi's protocol, which is `cyclesphi`)"
                    .into(),
            ),
            _ => Err(format!(
                "protocol must be `cyclesphi`, `blocking-rounds` or `async`, not `{s}`"
            )),
        }
    }
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Options {
    pub shape: JobShape,
    pub protocol: Protocol,
    pub master_renders: bool,
    pub prefetch: bool,
    /// Pixels per rayon task inside a rank's job (`--task-px`); `None`: the protocol's
    /// default ([`Protocol::default_task_px`]). The image does not depend on it (every
    /// pixel's samples are its own); the time does (a rank waits for its slowest task).
    #[serde(default)]
    pub task_px: Option<usize>,
    /// Render threads per rank.
    pub threads: usize,
    /// Rank 0 prints which process and host each rank is at start-up.
    pub announce: bool,
}

/// Rank 0's checkpoint policy: where the completed jobs are saved, how often, and the
/// checkpoint this render resumes.
#[derive(Debug)]
pub struct Checkpointing {
    pub identity: JobIdentity,
    pub path: PathBuf,
    /// Seconds between periodic checkpoints (0: after every job); `None`: a checkpoint
    /// is written only when a worker is seen to die. The write is a whole-film write, so
    /// the period (not the job count) bounds its share of the master's time.
    pub every: Option<f64>,
    /// Completed jobs to skip (checked against `identity` by the caller).
    pub resume: Option<JobsCheckpoint>,
}

/// What rank 0 gets back.
#[derive(Debug)]
pub struct Outcome {
    pub film: Film,
    /// One record per job; `worker` is the rank.
    pub units: Vec<UnitRecord>,
    pub comm: Vec<CommStats>,
    pub kernel: KernelStats,
    pub wall_ns: u64,
    /// Jobs taken from the resumed checkpoint (0 without `--resume`).
    pub resumed_jobs: usize,
    /// This run wrote the checkpoint file at least once.
    pub wrote_checkpoint: bool,
    /// Collective rounds of `cyclesphi` / `blocking-rounds` (0 for `async`).
    pub rounds: u64,
    /// The job shape rendered (a guided list's MIN and workers filled).
    pub shape: JobShape,
}

/// The master's poll interval while it waits for results. Sleeping (rather than spinning
/// in MPI) leaves the core to the renderers and lets the watcher thread run the moment a
/// worker dies; 100 µs is far below a job's time.
const POLL: std::time::Duration = std::time::Duration::from_micros(100);
const TAG_JOB: i32 = 11;
const TAG_RESULT: i32 = 12;
/// Result header words: job, start ns, end ns, samples, rays, shadow rays, non-finite.
const HEADER: usize = 7;

impl Options {
    /// Pixels per rayon task inside a rank's job: `--task-px`, or the protocol's default.
    pub fn task_px(&self) -> usize {
        self.task_px
            .unwrap_or_else(|| self.protocol.default_task_px())
            .max(1)
    }
}

/// Renders one job with all of this rank's threads, in `chunk`-pixel tasks (`--task-px`;
/// 1 by default for `cyclesphi`: the slides' `schedule(dynamic, 1)` over the job's pixels).
fn render_job<S: Sampler + ?Sized>(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    sampler: &S,
    rect: Rect,
    samples: &Range<u32>,
    chunk: usize,
    buf: &mut Vec<PixelAccum>,
) -> KernelStats {
    buf.clear();
    buf.resize(rect.area() as usize, PixelAccum::default());
    let w = rect.width() as usize;
    let stats: Vec<KernelStats> = pool.install(|| {
        buf.par_chunks_mut(chunk)
            .enumerate()
            .map(|(ci, chunk_px)| {
                let mut ks = KernelStats::default();
                // The task's pixels (row-major in the job) as runs along rows, one kernel
                // call each: the same samples into the same accumulators as pixel by
                // pixel, with the stream kernel's batches filled across a run.
                let mut k = 0;
                while k < chunk_px.len() {
                    let i = ci * chunk + k;
                    let (col, row) = (i % w, i / w);
                    let run = (w - col).min(chunk_px.len() - k);
                    let x = rect.x0 + col as u32;
                    let y = rect.y0 + row as u32;
                    render_rect(
                        scene,
                        sampler,
                        Rect::new(x, y, x + run as u32, y + 1),
                        samples.clone(),
                        &mut chunk_px[k..k + run],
                        &mut ks,
                    );
                    k += run;
                }
                ks
            })
            .collect()
    });
    let mut total = KernelStats::default();
    for s in &stats {
        total.add(s);
    }
    total
}

/// What every rank's protocol loop shares: the job, its jobs and this rank's threads.
struct Ctx<'a, S: Sampler + ?Sized> {
    mpi: &'a Mpi,
    scene: &'a Scene,
    sampler: &'a S,
    samples: Range<u32>,
    jobs: Vec<Rect>,
    master_renders: bool,
    prefetch: bool,
    /// Pixels per rayon task (`Options::task_px`).
    task_px: usize,
    pool: rayon::ThreadPool,
    t0: Instant,
}

impl<S: Sampler + ?Sized> Ctx<'_, S> {
    /// Renders job `job` and packs header + pixels.
    fn render_packed(
        &self,
        job: usize,
        scratch: &mut Vec<PixelAccum>,
        comm: &mut CommStats,
    ) -> Vec<f64> {
        let (packed, busy) = render_packed(
            &self.pool,
            self.scene,
            self.sampler,
            &self.jobs,
            &self.samples,
            self.t0,
            job,
            self.task_px,
            scratch,
        );
        comm.busy_seconds += busy;
        comm.jobs += 1;
        packed
    }
}

/// Renders job `job` of `jobs` in `chunk`-pixel tasks and packs header + pixels; returns
/// the message and the seconds spent rendering.
#[allow(clippy::too_many_arguments)]
fn render_packed<S: Sampler + ?Sized>(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    sampler: &S,
    jobs: &[Rect],
    samples: &Range<u32>,
    t0: Instant,
    job: usize,
    chunk: usize,
    scratch: &mut Vec<PixelAccum>,
) -> (Vec<f64>, f64) {
    {
        let start = t0.elapsed().as_nanos() as f64;
        let ks = render_job(pool, scene, sampler, jobs[job], samples, chunk, scratch);
        let end = t0.elapsed().as_nanos() as f64;
        let mut out = Vec::with_capacity(HEADER + scratch.len() * WORDS_PER_PIXEL);
        out.extend_from_slice(&[
            job as f64,
            start,
            end,
            ks.samples as f64,
            ks.rays as f64,
            ks.shadow_rays as f64,
            ks.nonfinite as f64,
        ]);
        encode_pixels(scratch, &mut out);
        (out, (end - start) * 1e-9)
    }
}

/// Master side: unpacks a result into the film and the trace, and keeps the checkpoint.
struct Collector {
    film: Film,
    units: Vec<UnitRecord>,
    kernel: KernelStats,
    jobs: Vec<Rect>,
    shape: JobShape,
    /// `done[j]`: job `j` is in the film (from this run or the resumed checkpoint).
    done: Vec<bool>,
    /// Completed jobs, resumed ones included.
    received: usize,
    /// Jobs still to hand out, in scanline order.
    pending: Vec<usize>,
    scratch: Vec<PixelAccum>,
    saver: Option<Saver>,
    /// Shared with the watcher, which names the last checkpoint.
    state: Arc<CheckpointState>,
}

/// The master's checkpoint writer.
struct Saver {
    identity: JobIdentity,
    every: Option<f64>,
    last: Instant,
    /// `received` at the last write.
    saved: usize,
    wrote: bool,
}

impl Collector {
    fn new(
        jobs: Vec<Rect>,
        shape: JobShape,
        w: u32,
        h: u32,
        mut ck: Option<Checkpointing>,
    ) -> Self {
        let (film, done) = match ck.as_mut().and_then(|c| c.resume.take()) {
            Some(r) => {
                let done = r.done();
                (r.film, done)
            }
            None => (Film::new(w, h), vec![false; jobs.len()]),
        };
        let received = done.iter().filter(|&&d| d).count();
        let pending = (0..jobs.len()).filter(|&j| !done[j]).collect();
        let state = Arc::new(CheckpointState {
            path: ck.as_ref().map(|c| c.path.clone()),
            jobs_written: usize::MAX.into(),
            jobs_total: jobs.len(),
        });
        Collector {
            film,
            units: Vec::new(),
            kernel: KernelStats::default(),
            jobs,
            shape,
            done,
            received,
            pending,
            scratch: Vec::new(),
            saver: ck.map(|c| Saver {
                identity: c.identity,
                every: c.every,
                last: Instant::now(),
                saved: received,
                wrote: false,
            }),
            state,
        }
    }

    /// Writes the checkpoint now (nothing without a checkpoint policy).
    fn save(&mut self) -> crate::Result<()> {
        let (Some(s), Some(path)) = (&mut self.saver, &self.state.path) else {
            return Ok(());
        };
        JobsCheckpoint::write_parts(path, &s.identity, self.shape, &self.done, &self.film)?;
        s.last = Instant::now();
        s.saved = self.received;
        s.wrote = true;
        self.state
            .jobs_written
            .store(self.received, Ordering::SeqCst);
        Ok(())
    }

    /// Writes the periodic checkpoint if one is due and jobs completed since the last.
    fn maybe_save(&mut self) -> crate::Result<()> {
        let Some(s) = &self.saver else {
            return Ok(());
        };
        match s.every {
            Some(every)
                if self.received > s.saved
                    && self.received < self.jobs.len()
                    && s.last.elapsed().as_secs_f64() >= every =>
            {
                self.save()
            }
            _ => Ok(()),
        }
    }

    /// The next job to hand out (−1: none left).
    fn take(&mut self, next: &mut usize) -> i64 {
        if *next < self.pending.len() {
            *next += 1;
            self.pending[*next - 1] as i64
        } else {
            -1
        }
    }

    /// A worker died: saves what is done and ends the job naming the rank (MPI_Abort).
    fn give_up(&mut self, mpi: &Mpi, dead: &liveness::Peer) -> ! {
        let saved = match (self.save(), &self.state.path) {
            (Ok(()), Some(p)) => format!(
                "final checkpoint of {}/{} jobs at {}; continue with the same command plus \
                 `--resume {}`",
                self.received,
                self.jobs.len(),
                p.display(),
                p.display(),
            ),
            (Ok(()), None) => "no checkpoint kept".into(),
            (Err(e), _) => format!("the final checkpoint could not be written: {e}"),
        };
        mpi.fail(&format!(
            "rank {} (pid {} on {}) stopped responding; {saved}",
            dead.rank, dead.pid, dead.host
        ))
    }

    fn accept(&mut self, rank: i32, msg: &[f64]) -> crate::Result<()> {
        if msg.len() < HEADER {
            return Err(crate::Error::Invalid(format!(
                "rank {rank} sent a malformed result ({} words)",
                msg.len()
            )));
        }
        let job = msg[0] as usize;
        let rect = *self.jobs.get(job).ok_or_else(|| {
            crate::Error::Invalid(format!("rank {rank} returned unknown job {job}"))
        })?;
        if msg.len() != HEADER + rect.area() as usize * WORDS_PER_PIXEL {
            return Err(crate::Error::Invalid(format!(
                "rank {rank}: job {job} has the wrong size"
            )));
        }
        if self.done[job] {
            return Err(crate::Error::Invalid(format!(
                "rank {rank} returned job {job}, which is already complete"
            )));
        }
        decode_pixels(&msg[HEADER..], &mut self.scratch);
        self.film.write_rect(rect, &self.scratch);
        self.done[job] = true;
        self.kernel.add(&KernelStats {
            samples: msg[3] as u64,
            rays: msg[4] as u64,
            shadow_rays: msg[5] as u64,
            nonfinite: msg[6] as u64,
        });
        self.units.push(UnitRecord {
            rect,
            worker: rank as u32,
            start_ns: msg[1] as u64,
            end_ns: msg[2] as u64,
            samples: msg[3] as u64,
            pixels: None,
        });
        self.received += 1;
        Ok(())
    }
}

/// Runs the master–worker render on every rank; rank 0 returns the image and trace.
/// `checkpointing` is rank 0's policy (ignored on other ranks); `None` on rank 0 renders
/// every job and writes no checkpoint.
pub fn render<S: Sampler + ?Sized>(
    mpi: &Mpi,
    scene: &Scene,
    sampler: &S,
    samples: Range<u32>,
    opts: &Options,
    checkpointing: Option<Checkpointing>,
) -> crate::Result<Option<Outcome>> {
    let cam = scene.camera();
    let (w, h) = (cam.width, cam.height);
    let master_renders = opts.master_renders || mpi.size == 1;
    let shape = resolve_shape(mpi, opts, master_renders, checkpointing.as_ref());
    let job_list = shape.split(w, h);
    let pool = crate::sched::thread_pool(opts.threads)?;
    let mut comm = CommStats {
        rank: mpi.rank,
        ..Default::default()
    };
    let peers = liveness::exchange(mpi);
    if opts.announce && mpi.rank == 0 {
        eprintln!("mpi-master-worker: {}", liveness::describe(&peers));
    }
    let beats = heartbeat::start(mpi);
    mpi.world.barrier();
    let t0 = Instant::now();
    let mut collector =
        (mpi.rank == 0).then(|| Collector::new(job_list.clone(), shape, w, h, checkpointing));
    let resumed_jobs = collector.as_ref().map_or(0, |c| c.received);
    let watcher = collector.as_ref().map(|c| {
        let every_rank_needed = opts.protocol != Protocol::Async;
        Watcher::start(peers, c.state.clone(), beats, every_rank_needed)
    });
    let ctx = Ctx {
        mpi,
        scene,
        sampler,
        samples,
        jobs: job_list,
        master_renders,
        prefetch: opts.prefetch,
        task_px: opts.task_px(),
        pool,
        t0,
    };
    let mut scratch = Vec::new();
    let watch = watcher.as_ref();
    let mut n_rounds = 0u64;
    match opts.protocol {
        Protocol::CyclesPhi => {
            n_rounds = cyclesphi(&ctx, &mut collector, watch, opts.announce, &mut comm)?
        }
        Protocol::BlockingRounds => {
            n_rounds = rounds(&ctx, &mut collector, watch, &mut scratch, &mut comm)?
        }
        Protocol::Async if mpi.rank == 0 => async_master(
            &ctx,
            collector.as_mut().expect("rank 0 collects"),
            watch.expect("rank 0 watches"),
            &mut comm,
        )?,
        Protocol::Async => async_worker(&ctx, &mut scratch, &mut comm),
    }
    if let Some(w) = &watcher {
        w.finish();
    }
    let wall_ns = t0.elapsed().as_nanos() as u64;
    let all = gather_comm_stats(mpi, comm);
    Ok(collector.map(|c| {
        let mut units = c.units;
        units.sort_by_key(|u| (u.start_ns, u.worker));
        Outcome {
            film: c.film,
            units,
            comm: all.unwrap_or_default(),
            kernel: c.kernel,
            wall_ns,
            resumed_jobs,
            wrote_checkpoint: c.saver.is_some_and(|s| s.wrote),
            rounds: n_rounds,
            shape,
        }
    }))
}

/// The job shape of this render on every rank: `opts.shape` with a guided list's open
/// parameters filled by rank 0 and broadcast (collective when the shape is guided, which
/// every rank knows from the same command line). Rank 0 takes them from the checkpoint it
/// resumes, so that the resumed job ids mean the same pixels whatever the rank count now;
/// otherwise MIN comes from its threads and the workers are the rendering ranks.
fn resolve_shape(
    mpi: &Mpi,
    opts: &Options,
    master_renders: bool,
    checkpointing: Option<&Checkpointing>,
) -> JobShape {
    if !matches!(opts.shape, JobShape::Guided { .. }) {
        return opts.shape;
    }
    let mut words = [0u32; 2];
    if mpi.rank == 0 {
        let saved = checkpointing
            .and_then(|c| c.resume.as_ref())
            .map(|r| r.shape)
            .filter(|s| matches!(s, JobShape::Guided { .. }));
        let workers = (mpi.size as u32 - 1 + u32::from(master_renders)).max(1);
        if let Some(JobShape::Guided { min, workers }) = saved.or(Some(opts.shape.resolve(
            workers,
            opts.threads,
            opts.task_px() as u32,
        ))) {
            words = [min, workers];
        }
    }
    mpi.world.process_at_rank(0).broadcast_into(&mut words[..]);
    JobShape::Guided {
        min: words[0],
        workers: words[1],
    }
}

/// `blocking-rounds`: every round renders every renderer's job, then gathers them all.
/// Returns the number of rounds.
fn rounds<S: Sampler + ?Sized>(
    ctx: &Ctx<'_, S>,
    collector: &mut Option<Collector>,
    watcher: Option<&Watcher>,
    scratch: &mut Vec<PixelAccum>,
    comm: &mut CommStats,
) -> crate::Result<u64> {
    let mut n_rounds = 0u64;
    let (mpi, master_renders) = (ctx.mpi, ctx.master_renders);
    let root = mpi.world.process_at_rank(0);
    let size = mpi.size as usize;
    let renders = |r: usize| r != 0 || master_renders;
    let mut next = 0usize;
    // Initial assignment (every renderer is idle).
    let mut assign = vec![-1i64; size];
    if let Some(col) = collector.as_mut() {
        for (r, a) in assign.iter_mut().enumerate() {
            if renders(r) {
                *a = col.take(&mut next);
            }
        }
    }
    // Every worker takes part in every round until the finish flag: its exit before
    // then is a failure, whether or not it holds a job.
    if let Some(w) = watcher {
        (1..mpi.size).for_each(|r| w.assigned(r));
    }
    loop {
        n_rounds += 1;
        let mut my_job = -1i64;
        comm.timed(|| {
            if mpi.rank == 0 {
                root.scatter_into_root(&assign[..], &mut my_job);
            } else {
                root.scatter_into(&mut my_job);
            }
        });
        comm.received(8);
        let mut done = 0u8;
        comm.timed(|| {
            if mpi.rank == 0 {
                done = u8::from(assign.iter().all(|&a| a < 0));
                if done == 1 {
                    watcher.expect("rank 0 watches").finish();
                }
            }
            root.broadcast_into(&mut done);
        });
        if done == 1 {
            break;
        }
        if let Some(col) = collector.as_mut() {
            col.maybe_save()?;
        }
        let packed = if my_job >= 0 {
            let j = my_job as usize;
            ctx.render_packed(j, scratch, comm)
        } else {
            Vec::new()
        };
        // Gather sizes, then the finished jobs (Gatherv).
        let count = packed.len() as i32;
        if mpi.rank == 0 {
            let mut counts = vec![0i32; size];
            // The sizes are gathered without blocking, so a dead worker (which never
            // joins) is noticed; the data gather below only starts once every rank has
            // sent its size.
            let col = collector.as_mut().expect("rank 0 collects");
            let watcher = watcher.expect("rank 0 watches");
            comm.timed(|| {
                mpi::request::scope(|scope| {
                    let mut req = root.immediate_gather_into_root(scope, &count, &mut counts[..]);
                    loop {
                        match req.test() {
                            Ok(_) => break,
                            Err(r) => req = r,
                        }
                        if let Some(dead) = watcher.dead_rank() {
                            col.give_up(mpi, dead);
                        }
                        std::thread::sleep(POLL);
                    }
                })
            });
            let displs: Vec<i32> = counts
                .iter()
                .scan(0, |acc, &c| {
                    let d = *acc;
                    *acc += c;
                    Some(d)
                })
                .collect();
            let total: i32 = counts.iter().sum();
            let mut buf = vec![0f64; total as usize];
            comm.timed(|| {
                let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
                root.gather_varcount_into_root(&packed[..], &mut part);
            });
            for r in 0..size {
                if counts[r] > 0 {
                    if r != 0 {
                        comm.received(counts[r] as usize * 8);
                    }
                    let s = displs[r] as usize;
                    col.accept(r as i32, &buf[s..s + counts[r] as usize])?;
                }
            }
            // Every renderer finished its job this round: hand out the next ones.
            for (r, a) in assign.iter_mut().enumerate() {
                *a = if renders(r) { col.take(&mut next) } else { -1 };
            }
        } else {
            comm.timed(|| {
                // Matches the master's non-blocking gather (blocking and non-blocking
                // collectives never match each other).
                mpi::request::scope(|scope| root.immediate_gather_into(scope, &count).wait());
                root.gather_varcount_into(&packed[..]);
            });
            comm.sent(packed.len() * 8 + 4);
        }
    }
    Ok(n_rounds)
}

/// The Scatterv word that tells every rank all jobs are in (the slides' `reqFinished`,
/// carried in the job message so that no extra collective is needed).
const FINISHED: i64 = -2;
/// The Scatterv word for "no new job" (the slides' −1): keep rendering, or stay idle.
const NO_JOB: i64 = -1;
/// The render task's poll of its job flag (the slides' `usleep(100)`).
const RENDER_POLL: std::time::Duration = std::time::Duration::from_micros(100);

/// What a rank's communication loop and its render thread share: the job to start (the
/// slides' `omp_path_trace_req` with `reqJob`), the finished job's packed result, and
/// the quit flag (`reqFinished`).
struct Handoff {
    req: AtomicI64,
    result: Mutex<Option<Vec<f64>>>,
    quit: AtomicBool,
}

/// The render task of a `cyclesphi` rank: polls for a job every 100 µs and renders it
/// over its pixels one at a time on the rank's pool. Never calls MPI. Returns the
/// seconds spent rendering and the jobs rendered.
#[allow(clippy::too_many_arguments)]
fn render_task<S: Sampler + ?Sized>(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    sampler: &S,
    jobs: &[Rect],
    samples: &Range<u32>,
    t0: Instant,
    task_px: usize,
    hand: &Handoff,
) -> (f64, u64) {
    let mut scratch = Vec::new();
    let (mut busy, mut n) = (0.0, 0u64);
    while !hand.quit.load(Ordering::Acquire) {
        let j = hand.req.swap(NO_JOB, Ordering::AcqRel);
        if j >= 0 {
            let (packed, b) = render_packed(
                pool,
                scene,
                sampler,
                jobs,
                samples,
                t0,
                j as usize,
                task_px,
                &mut scratch,
            );
            busy += b;
            n += 1;
            *hand.result.lock().expect("render hand-off") = Some(packed);
        } else {
            std::thread::sleep(RENDER_POLL);
        }
    }
    (busy, n)
}

/// `cyclesphi`: the render thread beside the communication loop of the slides, run on
/// this (the main, MPI-calling) thread. Returns the number of rounds.
fn cyclesphi<S: Sampler + ?Sized>(
    ctx: &Ctx<'_, S>,
    collector: &mut Option<Collector>,
    watcher: Option<&Watcher>,
    announce: bool,
    comm: &mut CommStats,
) -> crate::Result<u64> {
    let renders_here = ctx.mpi.rank != 0 || ctx.master_renders;
    let hand = Handoff {
        req: AtomicI64::new(NO_JOB),
        result: Mutex::new(None),
        quit: AtomicBool::new(false),
    };
    // Every worker takes part in every round until the finish word: its exit before then
    // is a failure, whether or not it holds a job.
    if let Some(w) = watcher {
        (1..ctx.mpi.size).for_each(|r| w.assigned(r));
    }
    let (pool, scene, sampler, jobs, samples, t0, task_px) = (
        &ctx.pool,
        ctx.scene,
        ctx.sampler,
        &ctx.jobs[..],
        &ctx.samples,
        ctx.t0,
        ctx.task_px,
    );
    std::thread::scope(|s| {
        let hand = &hand;
        let render = renders_here.then(|| {
            std::thread::Builder::new()
                .name("ptlab-mpi-render".into())
                .spawn_scoped(s, move || {
                    render_task(pool, scene, sampler, jobs, samples, t0, task_px, hand)
                })
        });
        let render = match render.transpose() {
            Ok(r) => r,
            Err(e) => {
                return Err(crate::Error::Invalid(format!(
                    "cannot start the render thread: {e}"
                )));
            }
        };
        let result = communication_loop(ctx, collector, watcher, announce, hand, comm);
        hand.quit.store(true, Ordering::Release);
        if let Some(h) = render {
            let (busy, n) = h.join().expect("the render thread panicked");
            comm.busy_seconds += busy;
            comm.jobs += n;
        }
        result
    })
}

/// The slides' client/master communication loop, one iteration per round:
/// Gatherv(samples finished) → Gatherv(job held) → Gatherv(finished rows) →
/// Scatterv(next job | −1 | finished) → finish check. Collective on every rank.
fn communication_loop<S: Sampler + ?Sized>(
    ctx: &Ctx<'_, S>,
    collector: &mut Option<Collector>,
    watcher: Option<&Watcher>,
    announce: bool,
    hand: &Handoff,
    comm: &mut CommStats,
) -> crate::Result<u64> {
    let mpi = ctx.mpi;
    let root = mpi.world.process_at_rank(0);
    let size = mpi.size as usize;
    let is_root = mpi.rank == 0;
    let master_renders = ctx.master_renders;
    let renders = |r: usize| r != 0 || master_renders;
    let end_sample = ctx.samples.end as i64;
    let start_sample = ctx.samples.start as i64;
    let total = ctx.jobs.len();
    // This rank's client state: the job it holds and, once rendered, its packed result.
    let mut my_job = NO_JOB;
    let mut result: Option<Vec<f64>> = None;
    // The master's buffers (empty on clients).
    let n = if is_root { size } else { 0 };
    let (mut finished, mut held) = (vec![0i64; n], vec![0i64; n]);
    let (mut counts, mut displs) = (vec![0i32; n], vec![0i32; n]);
    let mut assign = vec![NO_JOB; n];
    let mut rows = Vec::new();
    let mut next = 0usize;
    let mut n_rounds = 0u64;
    let mut shown = Instant::now();
    let empty: [f64; 0] = [];
    loop {
        n_rounds += 1;
        if my_job >= 0 && result.is_none() {
            result = hand.result.lock().expect("render hand-off").take();
        }
        // The slides' `sample_finished`: a job is rendered pixel by pixel over all its
        // samples, so it is at its start sample until it is complete; an idle rank is
        // at `end_sample` (ready for a job).
        let sample_finished = if my_job < 0 || result.is_some() {
            end_sample
        } else {
            start_sample
        };
        // 1. Gatherv: samples finished. Non-blocking on every rank (blocking and
        // non-blocking collectives never match), polled on the master so that a dead
        // worker is noticed.
        if is_root {
            let col = collector.as_mut().expect("rank 0 collects");
            let watcher = watcher.expect("rank 0 watches");
            comm.timed(|| {
                mpi::request::scope(|scope| {
                    let mut req =
                        root.immediate_gather_into_root(scope, &sample_finished, &mut finished[..]);
                    loop {
                        match req.test() {
                            Ok(_) => break,
                            Err(r) => req = r,
                        }
                        if let Some(dead) = watcher.dead_rank() {
                            col.give_up(mpi, dead);
                        }
                        std::thread::yield_now();
                    }
                })
            });
            comm.received(8 * (size - 1));
        } else {
            comm.timed(|| {
                mpi::request::scope(|scope| {
                    root.immediate_gather_into(scope, &sample_finished).wait();
                })
            });
            comm.sent(8);
        }
        // 2. Gatherv: the job (row) each rank holds.
        comm.timed(|| {
            if is_root {
                root.gather_into_root(&my_job, &mut held[..]);
            } else {
                root.gather_into(&my_job);
            }
        });
        if is_root {
            comm.received(8 * (size - 1));
        } else {
            comm.sent(8);
        }
        // 3. Gatherv: the rendered rows of the finished jobs.
        let send: &[f64] = result.as_deref().unwrap_or(&empty);
        if is_root {
            for r in 0..size {
                counts[r] = if finished[r] == end_sample && held[r] >= 0 {
                    let job = held[r] as usize;
                    let rect = ctx.jobs.get(job).ok_or_else(|| {
                        crate::Error::Invalid(format!("rank {r} holds unknown job {job}"))
                    })?;
                    (HEADER + rect.area() as usize * WORDS_PER_PIXEL) as i32
                } else {
                    0
                };
            }
            let mut acc = 0i32;
            for r in 0..size {
                displs[r] = acc;
                acc += counts[r];
            }
            rows.clear();
            rows.resize(acc as usize, 0f64);
            comm.timed(|| {
                let mut part = PartitionMut::new(&mut rows[..], &counts[..], &displs[..]);
                root.gather_varcount_into_root(send, &mut part);
            });
            let col = collector.as_mut().expect("rank 0 collects");
            for r in 0..size {
                if counts[r] > 0 {
                    if r != 0 {
                        comm.received(counts[r] as usize * 8);
                    }
                    let s = displs[r] as usize;
                    col.accept(r as i32, &rows[s..s + counts[r] as usize])?;
                }
            }
            // The slides' job generation: a new row for every client whose job reached
            // `end_sample`, −1 for the others; the finish word once every job is in.
            if col.received == total {
                assign.iter_mut().for_each(|a| *a = FINISHED);
                if let Some(w) = watcher {
                    w.finish();
                }
            } else {
                for r in 0..size {
                    assign[r] = if renders(r) && finished[r] == end_sample {
                        col.take(&mut next)
                    } else {
                        NO_JOB
                    };
                }
            }
            col.maybe_save()?;
            // The slides' `task.update_progress`.
            if announce && shown.elapsed().as_secs_f64() >= 1.0 {
                shown = Instant::now();
                eprintln!(
                    "mpi-master-worker(cyclesphi): {}/{total} jobs, {n_rounds} rounds",
                    col.received
                );
            }
        } else {
            comm.timed(|| root.gather_varcount_into(send));
            comm.sent(send.len() * 8);
        }
        if !send.is_empty() {
            // Sent: this rank is idle until the Scatterv gives it a job.
            result = None;
            my_job = NO_JOB;
        }
        // 4. Scatterv: the next job of every rank.
        let mut job = NO_JOB;
        comm.timed(|| {
            if is_root {
                root.scatter_into_root(&assign[..], &mut job);
            } else {
                root.scatter_into(&mut job);
            }
        });
        if !is_root {
            comm.received(8);
        }
        // 5. The finish check.
        if job == FINISHED {
            break;
        }
        if job >= 0 {
            my_job = job;
            hand.req.store(job, Ordering::Release);
        }
    }
    Ok(n_rounds)
}

fn async_master<S: Sampler + ?Sized>(
    ctx: &Ctx<'_, S>,
    col: &mut Collector,
    watcher: &Watcher,
    comm: &mut CommStats,
) -> crate::Result<()> {
    let (mpi, master_renders, prefetch) = (ctx.mpi, ctx.master_renders, ctx.prefetch);
    let world = &mpi.world;
    let total = ctx.jobs.len();
    let mut next = 0usize;
    let per_worker = if prefetch { 2 } else { 1 };
    for _ in 0..per_worker {
        for r in 1..mpi.size {
            let j = col.take(&mut next);
            if j >= 0 {
                watcher.assigned(r);
            }
            comm.timed(|| world.process_at_rank(r).send_with_tag(&j, TAG_JOB));
            comm.sent(8);
        }
    }
    let mut local = Vec::new();
    // Receives one result (polling, so that a dead worker is noticed), files it and
    // replies with the sender's next job.
    let handle = |col: &mut Collector, comm: &mut CommStats, next: &mut usize| {
        let status = comm.timed(|| {
            loop {
                if let Some(s) = world.any_process().immediate_probe_with_tag(TAG_RESULT) {
                    break s;
                }
                if let Some(dead) = watcher.dead_rank() {
                    col.give_up(mpi, dead);
                }
                std::thread::sleep(POLL);
            }
        });
        let src = world.process_at_rank(status.source_rank());
        let (msg, _) = comm.timed(|| src.receive_vec_with_tag::<f64>(TAG_RESULT));
        comm.received(msg.len() * 8);
        watcher.returned(status.source_rank());
        col.accept(status.source_rank(), &msg)?;
        let j = col.take(next);
        if j >= 0 {
            watcher.assigned(status.source_rank());
        }
        comm.timed(|| src.send_with_tag(&j, TAG_JOB));
        comm.sent(8);
        col.maybe_save()
    };
    while col.received < total {
        if master_renders {
            // Serve whatever is waiting, then render one job locally.
            while comm
                .timed(|| world.any_process().immediate_probe_with_tag(TAG_RESULT))
                .is_some()
            {
                handle(col, comm, &mut next)?;
            }
            let j = col.take(&mut next);
            if j >= 0 {
                let packed = ctx.render_packed(j as usize, &mut local, comm);
                col.accept(0, &packed)?;
                col.maybe_save()?;
                continue;
            }
        }
        if col.received < total {
            handle(col, comm, &mut next)?;
        }
    }
    Ok(())
}

fn async_worker<S: Sampler + ?Sized>(
    ctx: &Ctx<'_, S>,
    scratch: &mut Vec<PixelAccum>,
    comm: &mut CommStats,
) {
    let (mpi, prefetch) = (ctx.mpi, ctx.prefetch);
    let root = mpi.world.process_at_rank(0);
    let mut queue: VecDeque<usize> = VecDeque::new();
    // Job messages still owed to this worker: the initial hand-out (two with prefetch),
    // then exactly one reply per result sent. A reply of −1 means "no more jobs".
    let mut owed = if prefetch { 2usize } else { 1 };
    loop {
        while owed > 0
            && comm
                .timed(|| root.immediate_probe_with_tag(TAG_JOB))
                .is_some()
        {
            let (j, _) = comm.timed(|| root.receive_with_tag::<i64>(TAG_JOB));
            comm.received(8);
            owed -= 1;
            if j >= 0 {
                queue.push_back(j as usize);
            }
        }
        let Some(j) = queue.pop_front() else {
            if owed == 0 {
                break;
            }
            let (j, _) = comm.timed(|| root.receive_with_tag::<i64>(TAG_JOB));
            comm.received(8);
            owed -= 1;
            if j >= 0 {
                queue.push_back(j as usize);
            }
            continue;
        };
        let packed = ctx.render_packed(j, scratch, comm);
        comm.timed(|| root.send_with_tag(&packed[..], TAG_RESULT));
        comm.sent(packed.len() * 8);
        owed += 1;
    }
}
