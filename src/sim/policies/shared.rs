//! The shared-memory schedulers, simulated over `nodes × threads` workers (on one node:
//! the real scheduler; on more: its distributed analogue, `sim` module docs).
//!
//! * `static-tiles`, `static-rows`: each worker's units fixed up front (`StaticTiles::owner`,
//!   `even_cuts` — the real functions), rendered back to back.
//! * `dynamic-rows`, `dynamic-pixels`, `tile-stack`: one queue in the real order (rows or
//!   pixel chunks in scanline order, tiles in the tile order); a free worker takes the next
//!   unit. Local claims serialise on the queue's lock (`claim_ns`); a remote node's claim
//!   and result go through node 0's serial message handler.
//! * `work-stealing`: the leaves of `work_stealing`'s recursive split in depth-first order,
//!   dealt in contiguous runs (what the recursive split leaves each thread once it has
//!   spread); an idle worker steals the back half of a random non-empty victim's run,
//!   after the geometric number of failed attempts uniform victim choice needs to find one.
//! * `balanced-rows`: a pilot pass (rows from a shared counter at `pilot_spp`) timed
//!   exactly, cut by the real `cut_rows`, then one band per worker.

use super::super::event::EventQueue;
use super::super::{Cluster, Costs, Job, Outcome};
use super::Policy;
use crate::film::Rect;
use crate::sched::balanced_rows::cut_rows;
use crate::sched::static_rows::even_cuts;
use crate::sched::{StaticTiles, TileGrid, TileOrder, UnitRecord};
use rand::{RngExt, SeedableRng, rngs::SmallRng};

/// A work unit: its rectangle (or linear pixel span) and its cost per sample per pixel.
#[derive(Clone, Copy, Debug)]
struct Unit {
    rect: Rect,
    span: Option<[u64; 2]>,
    pixels: u64,
    cost: f64,
}

fn rect_unit(costs: &Costs, rect: Rect) -> Unit {
    Unit {
        rect,
        span: None,
        pixels: rect.area(),
        cost: costs.rect_ns(rect),
    }
}

fn row_units(costs: &Costs, chunk: u32) -> Vec<Unit> {
    let (w, h) = (costs.width, costs.height);
    let chunk = chunk.max(1);
    (0..h)
        .step_by(chunk as usize)
        .map(|y| rect_unit(costs, Rect::new(0, y, w, (y + chunk).min(h))))
        .collect()
}

fn pixel_units(costs: &Costs, chunk: u32) -> Vec<Unit> {
    let w = costs.width as u64;
    let n = w * costs.height as u64;
    let chunk = chunk.max(1) as u64;
    (0..n.div_ceil(chunk))
        .map(|i| {
            let (first, end) = (i * chunk, ((i + 1) * chunk).min(n));
            let (y0, y1) = (first / w, (end - 1) / w + 1);
            let (rect, span) = if y1 - y0 == 1 {
                (
                    Rect::new(
                        (first % w) as u32,
                        y0 as u32,
                        ((end - 1) % w + 1) as u32,
                        y1 as u32,
                    ),
                    None,
                )
            } else {
                (
                    Rect::new(0, y0 as u32, w as u32, y1 as u32),
                    Some([first, end]),
                )
            };
            Unit {
                rect,
                span,
                pixels: end - first,
                cost: costs.span_ns(first, end),
            }
        })
        .collect()
}

/// Depth-first leaves of `work_stealing`'s split (same rule: halve the longer side).
fn leaves(r: Rect, min: u32, out: &mut Vec<Rect>) {
    let (w, h) = (r.width(), r.height());
    if w <= min && h <= min {
        out.push(r);
    } else if w >= h {
        let xm = r.x0 + w / 2;
        leaves(Rect::new(r.x0, r.y0, xm, r.y1), min, out);
        leaves(Rect::new(xm, r.y0, r.x1, r.y1), min, out);
    } else {
        let ym = r.y0 + h / 2;
        leaves(Rect::new(r.x0, r.y0, r.x1, ym), min, out);
        leaves(Rect::new(r.x0, ym, r.x1, r.y1), min, out);
    }
}

/// Running totals of one simulation.
struct State<'a> {
    cluster: &'a Cluster,
    job: &'a Job,
    share: f64,
    busy: Vec<f64>,
    units: Vec<UnitRecord>,
    record: bool,
    /// Node 0's message handler is free from this time.
    server_free: f64,
    master_busy: f64,
    messages: u64,
    bytes: u64,
    /// Pixels rendered off node 0 (gathered at the end by the static policies).
    remote_px: u64,
}

impl State<'_> {
    fn node(&self, worker: usize) -> usize {
        worker / self.cluster.threads
    }

    fn duration(&self, u: &Unit, spp: u32) -> f64 {
        u.cost * spp as f64 / self.share
    }

    fn done(&mut self, worker: usize, u: &Unit, spp: u32, start: f64, end: f64, busy: bool) {
        if !busy {
            return;
        }
        self.busy[worker] += end - start;
        if self.node(worker) != 0 {
            self.remote_px += u.pixels;
        }
        if self.record {
            self.units.push(UnitRecord {
                rect: u.rect,
                worker: worker as u32,
                start_ns: start as u64,
                end_ns: end as u64,
                samples: u.pixels * spp as u64,
                pixels: u.span,
            });
        }
    }

    /// Node 0's handler serves one message arriving at `arrive` for `service` ns; returns
    /// when it is done.
    fn serve(&mut self, arrive: f64, service: f64) -> f64 {
        let s = arrive.max(self.server_free);
        self.server_free = s + service;
        self.master_busy += service;
        self.messages += 1;
        self.server_free
    }

    /// Workers render their fixed lists from `t0`; returns the pass's end.
    ///
    /// The threads of a node share its cores by processor sharing: while `k` of them still
    /// render, each runs at `Cluster::running_share(k)`, so a thread whose list is done
    /// frees its share for the others (on a machine with fewer cores than runnable threads
    /// the last thread speeds up — the static policies' tail is shorter than their cost
    /// imbalance alone says). All running threads of a node progress at the same rate, so
    /// one common progress curve per node gives every unit's start and end.
    fn fixed(&mut self, lists: &[Vec<Unit>], spp: u32, t0: f64) -> f64 {
        let threads = self.cluster.threads;
        let mut end = t0;
        for (node, node_lists) in lists.chunks(threads).enumerate() {
            // Work of each thread's list in full-core ns.
            let work: Vec<f64> = node_lists
                .iter()
                .map(|l| l.iter().map(|u| u.cost * spp as f64).sum())
                .collect();
            // Breakpoints of the common progress curve: (progress, time) at each finish.
            let mut sorted = work.clone();
            sorted.sort_by(f64::total_cmp);
            let mut curve = Vec::with_capacity(sorted.len() + 1);
            let (mut x, mut t) = (0.0, t0);
            curve.push((x, t));
            for (i, &wk) in sorted.iter().enumerate() {
                let running = sorted.len() - i;
                if wk > x {
                    t += (wk - x) / self.cluster.running_share(running);
                    x = wk;
                    curve.push((x, t));
                }
            }
            // Time at which the common progress reaches `p`.
            let time_at = |p: f64| -> f64 {
                let k = curve
                    .partition_point(|c| c.0 < p)
                    .clamp(1, curve.len().max(2) - 1);
                let ((xa, ta), (xb, tb)) = (curve[k - 1], curve[k.min(curve.len() - 1)]);
                if xb > xa {
                    ta + (p - xa) / (xb - xa) * (tb - ta)
                } else {
                    ta
                }
            };
            for (i, list) in node_lists.iter().enumerate() {
                let w = node * threads + i;
                let mut p = 0.0;
                for u in list {
                    let (a, b) = (time_at(p), time_at(p + u.cost * spp as f64));
                    self.done(w, u, spp, a, b, true);
                    p += u.cost * spp as f64;
                }
                end = end.max(time_at(p));
            }
        }
        end
    }

    /// One shared queue of `units` (in order); returns the pass's end.
    fn central(&mut self, units: &[Unit], spp: u32, t0: f64, busy: bool) -> f64 {
        /// A worker is free, or a remote worker's result reaches node 0.
        enum Ev {
            Free(usize),
            Result(usize, u64, bool),
        }
        let net = self.cluster.network;
        let local = self.cluster.local;
        let workers = self.busy.len();
        let mut q = EventQueue::with_capacity(2 * workers);
        for w in 0..workers {
            q.push(t0, Ev::Free(w));
        }
        let (mut next, mut lock_free, mut end) = (0usize, t0, t0);
        let lat = net.latency_s * 1e9;
        while let Some((t, ev)) = q.pop() {
            let w = match ev {
                Ev::Free(w) => w,
                Ev::Result(w, px, rendezvous) => {
                    // Node 0 takes the result in arrival order.
                    let bytes = px * self.job.result_bytes_per_px;
                    let service = net.overhead_s * 1e9
                        + bytes as f64 / net.root_bw * 1e9
                        + px as f64 * local.decode_ns_per_px;
                    let taken = self.serve(t, service);
                    end = end.max(taken);
                    if rendezvous {
                        q.push(taken, Ev::Free(w));
                    }
                    continue;
                }
            };
            if next >= units.len() {
                end = end.max(t);
                continue;
            }
            let u = units[next];
            next += 1;
            let start = if self.node(w) == 0 {
                lock_free = lock_free.max(t) + local.claim_ns;
                lock_free
            } else {
                // Request and reply through node 0's handler (events near in time are
                // served in the order they are simulated: a small reordering).
                let served = self.serve(t + lat, net.overhead_s * 1e9 + local.claim_ns);
                self.bytes += 16;
                served + lat
            };
            let d = self.duration(&u, spp);
            let fin = start + d;
            self.done(w, &u, spp, start, fin, busy);
            if busy && self.node(w) != 0 {
                // The result goes to node 0: eager sends return after the copy, larger
                // ones wait until node 0 takes them (rendezvous).
                let bytes = u.pixels * self.job.result_bytes_per_px;
                self.bytes += bytes;
                self.remote_px -= u.pixels; // delivered now, not in the final gather
                let rendezvous = bytes > net.eager_limit;
                q.push(
                    fin + net.p2p_s(bytes) * 1e9,
                    Ev::Result(w, u.pixels, rendezvous),
                );
                if !rendezvous {
                    let copy = (net.overhead_s + bytes as f64 / net.link_bw) * 1e9
                        + u.pixels as f64 * local.encode_ns_per_px;
                    q.push(fin + copy, Ev::Free(w));
                }
            } else {
                q.push(fin, Ev::Free(w));
            }
        }
        end
    }

    /// Random work stealing over `units` dealt in contiguous runs; returns the pass's end.
    fn stealing(&mut self, units: &[Unit], spp: u32, t0: f64, rng: &mut SmallRng) -> f64 {
        let net = self.cluster.network;
        let local = self.cluster.local;
        let workers = self.busy.len();
        let n = units.len();
        // Worker w's run is [lo[w], hi[w]) of the depth-first leaves.
        let mut lo: Vec<usize> = (0..workers).map(|w| w * n / workers).collect();
        let mut hi: Vec<usize> = (0..workers).map(|w| (w + 1) * n / workers).collect();
        // Workers with unstarted units, with each one's position (O(1) removal).
        let mut nonempty: Vec<usize> = (0..workers).filter(|&w| hi[w] > lo[w]).collect();
        let mut pos = vec![usize::MAX; workers];
        for (i, &w) in nonempty.iter().enumerate() {
            pos[w] = i;
        }
        let remove = |w: usize, nonempty: &mut Vec<usize>, pos: &mut Vec<usize>| {
            let i = pos[w];
            if i != usize::MAX {
                nonempty.swap_remove(i);
                if i < nonempty.len() {
                    pos[nonempty[i]] = i;
                }
                pos[w] = usize::MAX;
            }
        };
        let mut q = EventQueue::with_capacity(workers);
        for w in 0..workers {
            q.push(t0, w);
        }
        let mut end = t0;
        while let Some((t, w)) = q.pop() {
            if hi[w] > lo[w] {
                let u = units[lo[w]];
                lo[w] += 1;
                if hi[w] == lo[w] {
                    remove(w, &mut nonempty, &mut pos);
                }
                let d = self.duration(&u, spp);
                self.done(w, &u, spp, t, t + d, true);
                q.push(t + d, w);
                continue;
            }
            if nonempty.is_empty() {
                end = end.max(t);
                continue;
            }
            // Uniform victims among the other workers: the attempts until a non-empty one
            // is hit are geometric with mean (workers − 1) / non-empty.
            let attempts = ((workers - 1) as f64 / nonempty.len() as f64)
                .ceil()
                .max(1.0);
            let v = nonempty[rng.random_range(0..nonempty.len())];
            let one = if self.node(v) == self.node(w) {
                local.steal_ns
            } else {
                (2.0 * net.latency_s + net.overhead_s) * 1e9
            };
            if self.node(v) != self.node(w) {
                self.messages += 2 * attempts as u64;
            }
            let len = hi[v] - lo[v];
            let mid = lo[v] + len / 2;
            lo[w] = mid;
            hi[w] = hi[v];
            hi[v] = mid;
            if hi[v] == lo[v] {
                remove(v, &mut nonempty, &mut pos);
            }
            // The thief runs the first stolen unit at once (as a rayon thief runs the job
            // it stole); the rest of the run stays stealable from it.
            let start = t + attempts * one;
            let u = units[lo[w]];
            lo[w] += 1;
            if hi[w] > lo[w] {
                pos[w] = nonempty.len();
                nonempty.push(w);
            }
            let d = self.duration(&u, spp);
            self.done(w, &u, spp, start, start + d, true);
            q.push(start + d, w);
        }
        end
    }
}

pub(super) fn run(
    policy: &Policy,
    costs: &Costs,
    job: &Job,
    cluster: &Cluster,
    record: bool,
) -> Outcome {
    let workers = cluster.workers();
    let (w, h) = (costs.width, costs.height);
    let mut st = State {
        cluster,
        job,
        share: cluster.thread_share(1),
        busy: vec![0.0; workers],
        units: Vec::new(),
        record,
        server_free: 0.0,
        master_busy: 0.0,
        messages: 0,
        bytes: 0,
        remote_px: 0,
    };
    // Unit lists do not depend on the pass: build them once.
    let (lists, queue): (Vec<Vec<Unit>>, Vec<Unit>) = match *policy {
        Policy::StaticTiles { tile, assign } => {
            let rects = TileGrid::new(w, h, tile).rects(TileOrder::Scanline);
            let s = StaticTiles { tile, assign };
            let mut lists = vec![Vec::new(); workers];
            for (i, r) in rects.iter().enumerate() {
                lists[s.owner(i, rects.len(), workers)].push(rect_unit(costs, *r));
            }
            (lists, Vec::new())
        }
        Policy::StaticRows => (band_lists(costs, &even_cuts(h, workers)), Vec::new()),
        Policy::DynamicRows { chunk } => (Vec::new(), row_units(costs, chunk)),
        Policy::DynamicPixels { chunk } => (Vec::new(), pixel_units(costs, chunk)),
        Policy::TileStack { tile, order } => (
            Vec::new(),
            TileGrid::new(w, h, tile)
                .rects(order)
                .into_iter()
                .map(|r| rect_unit(costs, r))
                .collect(),
        ),
        Policy::WorkStealing { min_split, .. } => {
            let mut rects = Vec::new();
            leaves(Rect::new(0, 0, w, h), min_split.max(1), &mut rects);
            (
                Vec::new(),
                rects.into_iter().map(|r| rect_unit(costs, r)).collect(),
            )
        }
        Policy::BalancedRows { .. } => (Vec::new(), row_units(costs, 1)),
        Policy::MasterWorker { .. }
        | Policy::StaticRowsGather { .. }
        | Policy::CyclesPhi { .. } => {
            unreachable!("MPI policies are simulated by sim::policies::mpi")
        }
    };
    let mut rng = SmallRng::seed_from_u64(match *policy {
        Policy::WorkStealing { seed, .. } => seed,
        _ => 0,
    });
    let mut t = 0.0;
    for &spp in &job.passes {
        let t0 = t + cluster.local.pass_start_ns;
        t = match *policy {
            Policy::StaticTiles { .. } | Policy::StaticRows => st.fixed(&lists, spp, t0),
            Policy::WorkStealing { .. } => st.stealing(&queue, spp, t0, &mut rng),
            Policy::BalancedRows { pilot_spp } => {
                let t1 = st.central(&queue, pilot_spp, t0, false);
                // The pilot times every row exactly (its noise is not modelled).
                let row_cost: Vec<u64> = queue
                    .iter()
                    .map(|u| (u.cost * pilot_spp as f64 / st.share).round() as u64)
                    .collect();
                let bands = band_lists(costs, &cut_rows(&row_cost, workers));
                st.fixed(&bands, spp, t1 + cluster.local.pass_start_ns)
            }
            _ => st.central(&queue, spp, t0, true),
        };
    }
    // Pixels still on other nodes are gathered to node 0 once, at the end.
    if cluster.nodes > 1 && st.remote_px > 0 {
        let bytes = st.remote_px * job.result_bytes_per_px;
        let g = cluster.network.gather_s(bytes, cluster.nodes) * 1e9
            + st.remote_px as f64 * cluster.local.decode_ns_per_px;
        st.master_busy += g;
        st.messages += cluster.nodes as u64 - 1;
        st.bytes += bytes;
        t += g;
    }
    let wall = t.max(st.server_free);
    Outcome {
        work_units: lists.iter().map(Vec::len).sum::<usize>() + queue.len(),
        wall_ns: wall,
        busy_ns: st.busy,
        threads_per_worker: 1,
        master_busy_ns: st.master_busy,
        messages: st.messages,
        bytes: st.bytes,
        units: st.units,
        ..Default::default()
    }
}

/// Row bands `cuts[k]..cuts[k+1]` as one-row units, one list per worker.
fn band_lists(costs: &Costs, cuts: &[u32]) -> Vec<Vec<Unit>> {
    cuts.windows(2)
        .map(|c| {
            (c[0]..c[1])
                .map(|y| rect_unit(costs, Rect::new(0, y, costs.width, y + 1)))
                .collect()
        })
        .collect()
}
