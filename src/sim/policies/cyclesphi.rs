//! CyclesPhi's two MPI modes as `sched::mpi` builds them (`mpi-master-worker --protocol
//! cyclesphi`, `mpi-static-rows`), on `nodes` rendering clients plus a master on a node of
//! its own (the slides: Blender on node 0, clients on nodes 1…n; their node count is the
//! number of clients).
//!
//! **Offline** (the slides' "Offline rendering using OpenMP and MPI"). Every client renders
//! its job — one image row for all samples by default — over its pixels one at a time on
//! its threads (`schedule(dynamic, 1)`: greedy list scheduling of the pixels), while its
//! communication thread runs the collective loop without pause: Gatherv (samples finished,
//! one word per rank) → Gatherv (job held, one word) → Gatherv (the finished jobs' pixels:
//! the 7-word header and 8 f64 words per pixel of `wire.rs`) → Scatterv (next job, one
//! word) → finish check. A round's time is the sum of its four collectives in the α–β
//! model ([`Network`](super::super::Network)) plus the master's unpacking of the pixels it
//! received; rounds follow each other back to back, so a job finished at `f` is collected
//! by the first round that starts at or after `f`, its client gets the next row at that
//! round's end, and the render task starts it at its next 100 µs poll (`usleep(100)`,
//! counted from when it finished). Rounds without results are skipped over in closed form.
//!
//! **Interactive** (the slides' "Interactive rendering using OpenMP and MPI"). Per frame:
//! Bcast of the start, every client renders its fixed rows at 1 spp over their pixels one
//! at a time and converts each pixel to the display format inside the loop (the slides'
//! kernel calls `omp_convert_to_half_float` per pixel), then Gatherv of the display
//! pixels to the root, whose one adapter takes the clients' contributions one after
//! another as they arrive. Rows are interleaved (row y on client y mod n) or contiguous.
//!
//! The communication thread's share of a core and Blender's own per-frame work are not
//! modelled separately: they are the same at every node count, so the one calibrated
//! per-node speed absorbs them (`experiments/simulate.rs`, profile `cyclesphi`).

use super::super::{Cluster, Costs, Job, Outcome};
use super::{JobShape, RowLayout};
use crate::film::Rect;
use crate::sched::UnitRecord;

/// Result header words (`master_worker::HEADER`) and f64 words per pixel (`wire.rs`).
const HEADER_WORDS: u64 = 7;
const WORDS_PER_PIXEL: u64 = 8;
/// Bytes of one word of the small Gathervs and the Scatterv (an i64).
const WORD: u64 = 8;
/// The render task's poll interval (the slides' `usleep(100)`), ns.
const POLL_NS: f64 = 100_000.0;

/// Makespan (ns) of `tasks` (ns each, in order) greedily on `threads` threads: the thread
/// that frees first takes the next task (OpenMP `schedule(dynamic, 1)`; ties: lowest index).
fn makespan(tasks: impl Iterator<Item = f64>, threads: usize, free: &mut Vec<f64>) -> f64 {
    free.clear();
    free.resize(threads.max(1), 0.0);
    for d in tasks {
        let mut i = 0;
        for k in 1..free.len() {
            if free[k] < free[i] {
                i = k;
            }
        }
        free[i] += d;
    }
    free.iter().cloned().fold(0.0, f64::max)
}

/// The cost (ns, one sample) of every pixel of the target image, row-major: computed once
/// per simulation (or once for many, [`crate::sim::slides`]) and shared by both modes.
#[derive(Clone, Debug)]
pub struct PixelCosts {
    pub width: u32,
    pub height: u32,
    ns: Vec<f64>,
}

impl PixelCosts {
    pub fn new(costs: &Costs) -> Self {
        let (w, h) = (costs.width, costs.height);
        let mut ns = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h {
            for x in 0..w {
                ns.push(costs.rect_ns(Rect::new(x, y, x + 1, y + 1)));
            }
        }
        PixelCosts {
            width: w,
            height: h,
            ns,
        }
    }

    fn row(&self, y: u32) -> &[f64] {
        let w = self.width as usize;
        &self.ns[y as usize * w..(y as usize + 1) * w]
    }
}

fn result_bytes(rect: Rect) -> u64 {
    (HEADER_WORDS + WORDS_PER_PIXEL * rect.area()) * 8
}

/// One client's state in the offline loop.
#[derive(Clone, Copy)]
enum Client {
    /// Waiting for a job; its render task polls from `since`.
    Idle { since: f64 },
    /// Rendering job `job` until `end`.
    Rendering { job: usize, end: f64 },
}

pub(super) fn offline(
    costs: &Costs,
    job: &Job,
    c: &Cluster,
    shape: JobShape,
    record: bool,
) -> Outcome {
    let pc = PixelCosts::new(costs);
    let rendered = job_makespans(&pc, shape, c.threads);
    offline_with(&rendered, 1.0, job, c, shape, pc.width, pc.height, record)
}

/// Each job's render time at one sample per pixel and speed 1, ns: its pixels one at a
/// time on `threads` threads (greedy list scheduling is homogeneous: scaling every pixel
/// by the samples and 1 / speed scales the makespan alike).
pub fn job_makespans(pc: &PixelCosts, shape: JobShape, threads: usize) -> Vec<f64> {
    let mut free = Vec::with_capacity(threads);
    let mut px = Vec::new();
    shape
        .split(pc.width, pc.height)
        .iter()
        .map(|r| {
            px.clear();
            for y in r.y0..r.y1 {
                px.extend_from_slice(&pc.row(y)[r.x0 as usize..r.x1 as usize]);
            }
            makespan(px.iter().copied(), threads, &mut free)
        })
        .collect()
}

/// [`offline`] from each job's makespan ([`job_makespans`]) times `factor` (1 / a speed).
#[allow(clippy::too_many_arguments)]
pub fn offline_with(
    rendered: &[f64],
    factor: f64,
    job: &Job,
    c: &Cluster,
    shape: JobShape,
    width: u32,
    height: u32,
    record: bool,
) -> Outcome {
    let n = c.nodes;
    let p = n + 1; // the clients and the master
    let spp = job.spp() as f64;
    let jobs = shape.split(width, height);
    let share = c.thread_share(1);
    // Each job's render time: its pixels (all samples each) one at a time on the threads,
    // plus the fixed job cost and the packing of its result.
    let times: Vec<f64> = jobs
        .iter()
        .zip(rendered)
        .map(|(r, m)| {
            m * factor * spp / share + c.local.job_ns + r.area() as f64 * c.local.encode_ns_per_px
        })
        .collect();
    let net = c.network;
    let small = (p as u64 - 1) * WORD;
    // The three one-word collectives of every round, and the rows' Gatherv latency.
    let fixed_ns =
        (2.0 * net.gather_s(small, p) + net.gather_s(0, p) + net.scatter_s(WORD, p)) * 1e9;
    let round_ns = |bytes: u64, pixels: u64| {
        fixed_ns + bytes as f64 / net.root_bw * 1e9 + pixels as f64 * c.local.decode_ns_per_px
    };
    let idle_round = round_ns(0, 0);
    let mut clients = vec![Client::Idle { since: 0.0 }; n];
    let mut busy = vec![0.0; n];
    let mut units = Vec::new();
    let (mut r, mut next, mut received) = (0.0f64, 0usize, 0usize);
    let (mut rounds, mut bytes, mut master_busy) = (0u64, 0u64, 0.0f64);
    while received < jobs.len() {
        // Skip the rounds that carry nothing: the next result is collected by the first
        // round starting at or after the earliest end of a job in progress.
        let earliest = clients
            .iter()
            .filter_map(|cl| match *cl {
                Client::Rendering { end, .. } => Some(end),
                Client::Idle { .. } => None,
            })
            .fold(f64::INFINITY, f64::min);
        let any_idle_to_feed =
            next < jobs.len() && clients.iter().any(|cl| matches!(cl, Client::Idle { .. }));
        if !any_idle_to_feed && earliest > r {
            let k = ((earliest - r) / idle_round).ceil();
            r += k * idle_round;
            rounds += k as u64;
            bytes += k as u64 * 3 * small;
        }
        // This round: collect every finished job, then hand out rows to every client at
        // `end_sample` (finished now, or idle).
        let (mut round_bytes, mut round_px) = (0u64, 0u64);
        for cl in clients.iter_mut() {
            if let Client::Rendering { job, end } = *cl
                && end <= r
            {
                round_bytes += result_bytes(jobs[job]);
                round_px += jobs[job].area();
                received += 1;
                *cl = Client::Idle { since: end };
            }
        }
        let d = round_ns(round_bytes, round_px);
        if round_bytes > 0 {
            master_busy += d;
        }
        // As `CommStats` counts them: three one-word messages per client (two Gatherv
        // words, the Scatterv word) and the rows' Gatherv (empty or not).
        bytes += 3 * small + round_bytes;
        rounds += 1;
        let arrival = r + d;
        for (i, cl) in clients.iter_mut().enumerate() {
            if let Client::Idle { since } = *cl
                && next < jobs.len()
            {
                let j = next;
                next += 1;
                // The render task sees the job at its next poll after the Scatterv.
                let start = since + ((arrival - since) / POLL_NS).ceil().max(0.0) * POLL_NS;
                let end = start + times[j];
                busy[i] += times[j];
                if record {
                    units.push(UnitRecord {
                        rect: jobs[j],
                        worker: i as u32 + 1,
                        start_ns: start as u64,
                        end_ns: end as u64,
                        samples: jobs[j].area() * job.spp() as u64,
                        pixels: None,
                    });
                }
                *cl = Client::Rendering { job: j, end };
            }
        }
        r = arrival;
    }
    Outcome {
        work_units: jobs.len(),
        wall_ns: r,
        busy_ns: busy,
        threads_per_worker: c.threads,
        master_busy_ns: master_busy,
        messages: rounds * 4 * (p as u64 - 1),
        bytes,
        units,
        ..Default::default()
    }
}

pub(super) fn interactive(
    costs: &Costs,
    job: &Job,
    c: &Cluster,
    rows: RowLayout,
    record: bool,
) -> Outcome {
    let pc = PixelCosts::new(costs);
    let rendered = client_makespans(&pc, rows, c.nodes, c.threads);
    interactive_with(&rendered, 1.0, job, c, rows, pc.width, pc.height, record)
}

/// Each of `clients` clients' frame render time at speed 1 (its rows' pixels one at a
/// time on `threads` threads), ns, and its pixel count.
pub fn client_makespans(
    pc: &PixelCosts,
    rows: RowLayout,
    clients: usize,
    threads: usize,
) -> Vec<(f64, u64)> {
    let mut free = Vec::with_capacity(threads);
    let mut px = Vec::new();
    (0..clients)
        .map(|i| {
            px.clear();
            for y in rows.rows(pc.height, i as u32, clients as u32) {
                px.extend_from_slice(pc.row(y));
            }
            (
                makespan(px.iter().copied(), threads, &mut free),
                px.len() as u64,
            )
        })
        .collect()
}

/// [`interactive`] from the clients' makespans ([`client_makespans`]) times `factor`.
#[allow(clippy::too_many_arguments)]
pub fn interactive_with(
    rendered: &[(f64, u64)],
    factor: f64,
    job: &Job,
    c: &Cluster,
    rows: RowLayout,
    width: u32,
    height: u32,
    record: bool,
) -> Outcome {
    let bytes_per_px = job.result_bytes_per_px;
    let n = c.nodes;
    let p = n + 1;
    let (w, h) = (width, height);
    let net = c.network;
    let share = c.thread_share(1);
    let bcast = net.bcast_s(WORD, p) * 1e9;
    let mut done: Vec<(f64, u64, usize)> = Vec::with_capacity(n);
    let mut busy = vec![0.0; n];
    let mut units = Vec::new();
    for (i, &(m, pixels)) in rendered.iter().enumerate().take(n) {
        // The pixels' conversion to the display format runs inside the parallel pixel
        // loop (the slides' kernel): spread over the threads.
        let d = m * factor / share + pixels as f64 * c.local.encode_ns_per_px / c.threads as f64;
        busy[i] = d;
        done.push((bcast + d, pixels * bytes_per_px, i));
        if record {
            for y in rows.rows(h, i as u32, n as u32) {
                units.push(UnitRecord {
                    rect: Rect::new(0, y, w, y + 1),
                    worker: i as u32 + 1,
                    start_ns: bcast as u64,
                    end_ns: (bcast + d) as u64,
                    samples: w as u64,
                    pixels: None,
                });
            }
        }
    }
    // Gatherv: the root's adapter takes the contributions in the order they are ready.
    done.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
    let mut t = 0.0f64;
    let mut remote = 0u64;
    for &(ready, b, _) in &done {
        t = t.max(ready) + b as f64 / net.root_bw * 1e9;
        remote += b;
    }
    let gather_fixed = (super::super::Network::tree_depth(p) * net.latency_s
        + (p as f64 - 1.0) * net.overhead_s)
        * 1e9;
    let frame_ns = t + gather_fixed;
    let frames = job.frames.max(1) as f64;
    for b in &mut busy {
        *b *= frames;
    }
    Outcome {
        work_units: h as usize,
        wall_ns: frame_ns * frames,
        frame_ns,
        busy_ns: busy,
        threads_per_worker: c.threads,
        master_busy_ns: (remote as f64 / net.root_bw * 1e9 + gather_fixed) * frames,
        // As `CommStats` counts them: each client's Gatherv (the frame Bcast is not).
        messages: (p as u64 - 1) * frames as u64,
        bytes: remote * frames as u64,
        units,
        ..Default::default()
    }
}
