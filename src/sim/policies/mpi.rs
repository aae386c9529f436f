//! The MPI schedulers of `sched::mpi`, message for message.
//!
//! A rank renders a job with all its threads in 16-pixel chunks (`master_worker::render_job`:
//! `par_chunks_mut(16)`), modelled as greedy list scheduling of the chunks on the rank's
//! threads, plus `job_ns` and the packing of the result. Result messages are
//! `(7 + 8·pixels)` f64 words (`wire.rs`); a job message is one i64.
//!
//! The job list is the real one (`JobShape::split`); `--job guided` is resolved for the
//! rendering ranks and the rank's threads as `master_worker::resolve_shape` does.
//!
//! * `blocking-rounds` (ptlab's variant; not CyclesPhi's, which is [`super::cyclesphi`]): per round, Scatter of the job indices, Bcast of the finish flag,
//!   every renderer renders its job, Gather of the sizes, Gatherv of the results, and the
//!   master unpacks them — so a round lasts as long as its slowest job.
//! * `async`: the master hands out one job (two with `prefetch`) per worker, then serves
//!   results in arrival order, each answered with the next job (or −1); with
//!   `master_renders` it renders a job whenever no result is waiting.
//! * `mpi-static-rows` (interactive): per frame, Bcast of the frame number, each rank
//!   (the root included) renders its rows (`--rows interleaved`, the real default: row y on
//!   rank y mod n; or `contiguous` bands, `static_bands`) at 1 spp with its threads over
//!   their pixels one at a time, packs display pixels, Gatherv to the root (contributions
//!   through the root's adapter in the order they are ready, as [`super::cyclesphi`]'s).

use super::super::event::EventQueue;
use super::super::{Cluster, Costs, Job, Network, Outcome};
use super::{JobShape, Protocol, RowLayout};
use crate::film::Rect;
use crate::sched::UnitRecord;
use std::collections::VecDeque;

/// Result header words (`master_worker::HEADER`) and f64 words per pixel (`wire.rs`).
const HEADER_WORDS: u64 = 7;
const WORDS_PER_PIXEL: u64 = 8;

#[derive(Clone, Copy, Debug)]
pub struct MwOptions {
    pub shape: JobShape,
    pub protocol: Protocol,
    pub prefetch: bool,
    pub master_renders: bool,
    /// Pixels per rayon task inside a rank (`render_job`, `--task-px`).
    pub task_px: u32,
}

/// Makespan (ns) of `tasks` (ns each, in order) greedily on `threads` threads.
fn makespan(tasks: impl Iterator<Item = f64>, threads: usize, free: &mut Vec<f64>) -> f64 {
    free.clear();
    free.resize(threads, 0.0);
    for d in tasks {
        // The thread that frees first takes the next task (ties: lowest index).
        let (i, _) = free
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("threads ≥ 1");
        free[i] += d;
    }
    free.iter().cloned().fold(0.0, f64::max)
}

/// Time (ns) for one rank to render `rect` at `spp` and pack its result: greedy list
/// scheduling of its `task_px`-pixel tasks on the rank's threads (rayon's idle thread
/// takes the next task), plus the per-job and per-pixel encode costs. There is no per-task
/// cost: the rayon task overhead measured with `--task-px 1` is below 1 % of a pixel's
/// time at 8 spp (docs/mpi.md), as `cyclesphi`'s per-pixel model has none.
fn job_time(
    costs: &Costs,
    c: &Cluster,
    share: f64,
    rect: Rect,
    spp: u32,
    task_px: u64,
    free: &mut Vec<f64>,
) -> f64 {
    let w = costs.width as u64;
    let (x0, y0, rw) = (rect.x0 as u64, rect.y0 as u64, rect.width() as u64);
    let n = rect.area();
    let scale = spp as f64 / share;
    let chunks = (0..n.div_ceil(task_px)).map(|k| {
        // Chunk k of the job's row-major pixels, split at the job's row ends.
        let (a, b) = (k * task_px, ((k + 1) * task_px).min(n));
        let mut cost = 0.0;
        let mut i = a;
        while i < b {
            let (row, col) = (i / rw, i % rw);
            let len = (rw - col).min(b - i);
            let first = (y0 + row) * w + x0 + col;
            cost += costs.span_ns(first, first + len);
            i += len;
        }
        cost * scale
    });
    makespan(chunks, c.threads, free) + c.local.job_ns + n as f64 * c.local.encode_ns_per_px
}

fn result_bytes(rect: Rect) -> u64 {
    (HEADER_WORDS + WORDS_PER_PIXEL * rect.area()) * 8
}

struct Recorder {
    units: Vec<UnitRecord>,
    busy: Vec<f64>,
    record: bool,
}

impl Recorder {
    fn unit(&mut self, rank: usize, rect: Rect, spp: u32, start: f64, end: f64) {
        self.busy[rank] += end - start;
        if self.record {
            self.units.push(UnitRecord {
                rect,
                worker: rank as u32,
                start_ns: start as u64,
                end_ns: end as u64,
                samples: rect.area() * spp as u64,
                pixels: None,
            });
        }
    }
}

pub(super) fn master_worker(
    costs: &Costs,
    job: &Job,
    c: &Cluster,
    opts: MwOptions,
    record: bool,
) -> Outcome {
    let p = c.nodes;
    let spp = job.spp();
    let master_renders = opts.master_renders || p == 1;
    // A guided list is made for the rendering ranks (`master_worker::resolve_shape`).
    let workers = if master_renders { p } else { p - 1 };
    let jobs = opts
        .shape
        .resolve(workers as u32, c.threads, opts.task_px)
        .split(costs.width, costs.height);
    let mut free = Vec::with_capacity(c.threads);
    // Ranks of one host that render (an idle master only waits).
    let renderers = if master_renders {
        c.ranks_per_host
    } else {
        c.ranks_per_host.saturating_sub(1).max(1)
    };
    let share = c.thread_share(renderers);
    let times: Vec<f64> = jobs
        .iter()
        .map(|&r| {
            job_time(
                costs,
                c,
                share,
                r,
                spp,
                opts.task_px.max(1) as u64,
                &mut free,
            )
        })
        .collect();
    let mut rec = Recorder {
        units: Vec::new(),
        busy: vec![0.0; p],
        record,
    };
    let net = c.network;
    let decode = |r: Rect| r.area() as f64 * c.local.decode_ns_per_px;
    let (wall, master_busy, messages, bytes) = match opts.protocol {
        Protocol::BlockingRounds => {
            let renderers: Vec<usize> = (0..p).filter(|&r| r != 0 || master_renders).collect();
            let (mut t, mut next, mut master_busy) = (0.0f64, 0usize, 0.0f64);
            let (mut messages, mut bytes) = (0u64, 0u64);
            // Messages and bytes as `CommStats` counts them: per worker and round the
            // Scatter's job word (the one-byte finish Bcast is not counted), and per round
            // that renders, the gathered size and result (one message, `4 + result`).
            loop {
                // Scatter of the assignment, Bcast of the finish flag.
                t += (net.scatter_s(8, p) + net.bcast_s(1, p)) * 1e9;
                messages += p as u64 - 1;
                bytes += 8 * (p as u64 - 1);
                if next >= jobs.len() {
                    break;
                }
                let mut round = 0.0f64;
                let mut total = 0u64;
                let mut unpack = 0.0;
                for &r in &renderers {
                    if next >= jobs.len() {
                        break;
                    }
                    let (rect, d) = (jobs[next], times[next]);
                    next += 1;
                    rec.unit(r, rect, spp, t, t + d);
                    round = round.max(d);
                    if r != 0 {
                        total += result_bytes(rect);
                    }
                    unpack += decode(rect);
                }
                let comm = (net.gather_s(4 * (p as u64 - 1), p) + net.gather_s(total, p)) * 1e9;
                messages += p as u64 - 1;
                bytes += total + 4 * (p as u64 - 1);
                master_busy += comm + unpack;
                t += round + comm + unpack;
            }
            (t, master_busy, messages, bytes)
        }
        Protocol::Async => async_mw(
            costs,
            c,
            &jobs,
            &times,
            opts.prefetch,
            master_renders,
            spp,
            &mut rec,
        ),
    };
    Outcome {
        work_units: jobs.len(),
        wall_ns: wall,
        busy_ns: rec.busy,
        threads_per_worker: c.threads,
        master_busy_ns: master_busy,
        messages,
        bytes,
        units: rec.units,
        ..Default::default()
    }
}

enum Ev {
    /// A job message (index, or None for "no more") reaches a worker.
    JobArrives(usize, Option<usize>),
    /// A worker finished rendering.
    Rendered(usize, usize),
    /// A worker may go on (its result send completed).
    Resume(usize),
    /// A result reaches the master.
    ResultArrives(usize, usize),
    /// The master finished what it was doing.
    MasterFree,
}

#[allow(clippy::too_many_arguments)]
fn async_mw(
    _costs: &Costs,
    c: &Cluster,
    jobs: &[Rect],
    times: &[f64],
    prefetch: bool,
    master_renders: bool,
    spp: u32,
    rec: &mut Recorder,
) -> (f64, f64, u64, u64) {
    let p = c.nodes;
    let net = c.network;
    let (lat, o) = (net.latency_s * 1e9, net.overhead_s * 1e9);
    let mut q = EventQueue::with_capacity(4 * p);
    let mut queue: Vec<VecDeque<usize>> = vec![VecDeque::new(); p];
    let mut rendering = vec![false; p];
    let mut blocked = vec![false; p];
    let mut next = 0usize;
    let n_jobs = jobs.len();
    let take = |next: &mut usize| {
        let j = (*next < n_jobs).then_some(*next);
        *next += 1;
        j
    };
    let (mut messages, mut bytes) = (0u64, 0u64);
    // The initial hand-out, one send after another.
    let mut t = 0.0;
    let mut master_busy = 0.0;
    for _ in 0..if prefetch { 2 } else { 1 } {
        for r in 1..p {
            t += o;
            master_busy += o;
            q.push(t + lat, Ev::JobArrives(r, take(&mut next)));
            messages += 1;
            bytes += 8;
        }
    }
    let mut pending: VecDeque<(usize, usize)> = VecDeque::new();
    // When the root's adapter has taken in the last eager result.
    let mut root_in = 0.0f64;
    // The master starts serving once its hand-out is sent.
    let mut master_idle = false;
    q.push(t, Ev::MasterFree);
    let (mut received, mut end) = (0usize, 0.0f64);
    let start_next = |r: usize,
                      t: f64,
                      queue: &mut Vec<VecDeque<usize>>,
                      rendering: &mut Vec<bool>,
                      q: &mut EventQueue<Ev>,
                      rec: &mut Recorder| {
        if let Some(j) = queue[r].pop_front() {
            rendering[r] = true;
            rec.unit(r, jobs[j], spp, t, t + times[j]);
            q.push(t + times[j], Ev::Rendered(r, j));
        }
    };
    while let Some((t, ev)) = q.pop() {
        match ev {
            Ev::JobArrives(r, j) => {
                if let Some(j) = j {
                    queue[r].push_back(j);
                    if !rendering[r] && !blocked[r] {
                        start_next(r, t, &mut queue, &mut rendering, &mut q, rec);
                    }
                }
            }
            Ev::Rendered(r, j) => {
                rendering[r] = false;
                let b = result_bytes(jobs[j]);
                messages += 1;
                bytes += b;
                if b <= net.eager_limit {
                    // Eager: the data crosses the sender's link, then the root's adapter,
                    // which takes one message after another (in send order); the master
                    // finds it complete.
                    let arrive =
                        (t + net.p2p_s(b) * 1e9).max(root_in + b as f64 / net.root_bw * 1e9);
                    root_in = arrive;
                    // The root's adapter is busy taking it in (its utilisation).
                    master_busy += b as f64 / net.root_bw * 1e9;
                    q.push(arrive, Ev::ResultArrives(r, j));
                    q.push(t + o + b as f64 / net.link_bw * 1e9, Ev::Resume(r));
                } else {
                    // Rendezvous: the request arrives; the data moves when the master
                    // takes it (its service), and the sender waits until then.
                    q.push(t + lat, Ev::ResultArrives(r, j));
                    blocked[r] = true;
                }
            }
            Ev::Resume(r) => {
                blocked[r] = false;
                if !rendering[r] {
                    start_next(r, t, &mut queue, &mut rendering, &mut q, rec);
                }
            }
            Ev::ResultArrives(r, j) => {
                pending.push_back((r, j));
                if master_idle {
                    master_idle = false;
                    q.push(t, Ev::MasterFree);
                }
            }
            Ev::MasterFree => {
                if let Some((r, j)) = pending.pop_front() {
                    let b = result_bytes(jobs[j]);
                    // An eager message's bytes came in before it was seen (above).
                    let transfer = if b <= net.eager_limit {
                        0.0
                    } else {
                        b as f64 / net.root_bw * 1e9
                    };
                    let service =
                        o + transfer + jobs[j].area() as f64 * c.local.decode_ns_per_px + o;
                    master_busy += service;
                    received += 1;
                    end = end.max(t + service);
                    if blocked[r] {
                        q.push(t + o + b as f64 / net.root_bw * 1e9, Ev::Resume(r));
                    }
                    q.push(t + service + lat, Ev::JobArrives(r, take(&mut next)));
                    messages += 1;
                    bytes += 8;
                    q.push(t + service, Ev::MasterFree);
                } else if master_renders && next < jobs.len() {
                    let j = take(&mut next).expect("checked");
                    rec.unit(0, jobs[j], spp, t, t + times[j]);
                    master_busy += times[j];
                    received += 1;
                    end = end.max(t + times[j]);
                    q.push(t + times[j], Ev::MasterFree);
                } else {
                    master_idle = true;
                }
            }
        }
    }
    debug_assert_eq!(received, jobs.len());
    (end, master_busy, messages, bytes)
}

pub(super) fn static_rows_frames(
    costs: &Costs,
    job: &Job,
    c: &Cluster,
    bytes_per_px: u64,
    rows: RowLayout,
    record: bool,
) -> Outcome {
    let p = c.nodes;
    let (w, h) = (costs.width, costs.height);
    let net = c.network;
    let mut free = Vec::with_capacity(c.threads);
    let scale = 1.0 / c.thread_share(c.ranks_per_host);
    let mut rec = Recorder {
        units: Vec::new(),
        busy: vec![0.0; p],
        record,
    };
    let bcast = net.bcast_s(4, p) * 1e9;
    let (mut root_ready, mut remote) = (0.0f64, 0u64);
    let mut ready: Vec<(f64, u64, usize)> = Vec::with_capacity(p);
    let mut px = Vec::new();
    for r in 0..p {
        // The rank's rows (`--rows`), their pixels one at a time on its threads
        // (`static_rows::render`: `with_max_len(1)`), then the serial encode.
        let my_rows = rows.rows(h, r as u32, p as u32);
        px.clear();
        for &y in &my_rows {
            px.extend((0..w).map(|x| costs.rect_ns(Rect::new(x, y, x + 1, y + 1)) * scale));
        }
        let d = makespan(px.iter().copied(), c.threads, &mut free)
            + px.len() as f64 * c.local.encode_ns_per_px;
        let (y0, y1) = (
            my_rows.first().copied().unwrap_or(0),
            my_rows.last().map_or(0, |y| y + 1),
        );
        rec.unit(r, Rect::new(0, y0, w, y1), 1, bcast, bcast + d);
        if r == 0 {
            root_ready = bcast + d;
        } else {
            remote += px.len() as u64 * bytes_per_px;
            ready.push((bcast + d, px.len() as u64 * bytes_per_px, r));
        }
    }
    // Gatherv as in `cyclesphi::interactive_with` (the same MPI call): the root's one
    // adapter takes the contributions one after another in the order they are ready,
    // while the slower ranks still render; the root's own rows are not sent.
    ready.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
    let mut t = 0.0f64;
    for &(at, b, _) in &ready {
        t = t.max(at) + b as f64 / net.root_bw * 1e9;
    }
    let gather_fixed =
        (Network::tree_depth(p) * net.latency_s + (p as f64 - 1.0) * net.overhead_s) * 1e9;
    let gather = remote as f64 / net.root_bw * 1e9 + gather_fixed;
    let frame_ns = t.max(root_ready) + gather_fixed;
    let frames = job.frames.max(1) as f64;
    for b in &mut rec.busy {
        *b *= frames;
    }
    Outcome {
        work_units: p,
        wall_ns: frame_ns * frames,
        frame_ns,
        busy_ns: rec.busy,
        threads_per_worker: c.threads,
        master_busy_ns: gather * frames,
        // As `CommStats` counts them: each worker's Gatherv (the frame Bcast is not).
        messages: (p as u64 - 1) * frames as u64,
        bytes: remote * frames as u64,
        units: rec.units,
        ..Default::default()
    }
}
