//! A discrete-event simulator of every scheduler at 1…1024 nodes (issue #8).
//!
//! A simulation takes a [`Costs`] model (a measured per-pixel cost map seen at the target
//! resolution and core speed), a [`Job`] (sample passes and what a result weighs on the
//! wire), a [`Cluster`] (nodes × threads, cores, background load, the α–β [`Network`]) and a
//! [`Policy`] (one per real scheduler, with its real parameters and unit shapes), and
//! replays the policy's decisions in simulated time: which worker takes which unit when,
//! what each claim, steal, message and collective costs. It returns an [`Outcome`] — wall
//! time, per-worker busy time, per-node idle, the master's utilisation, messages and bytes,
//! and (on request) the unit trace in the real `--stats` format ([`trace`]).
//!
//! Deterministic: no wall clock, time-ordered events with insertion-order ties
//! ([`event::EventQueue`]), seeded victim choice for work stealing.
//!
//! Modelling choices (each a stated assumption, tested where a closed form exists):
//! * A worker renders a unit in `cost(unit) · spp / s` where `s` is its thread's share of a
//!   core: `min(1, cores / (runnable threads))`, counting every rank's threads on the host
//!   (MPI ranks busy-poll while they wait, as MPICH's default progress engine does) and the
//!   host's background load (other processes; on this machine, the load average).
//! * The shared-memory policies are simulated over `nodes × threads` workers. On one node
//!   this is the real scheduler; on more it is its distributed analogue: static policies
//!   need no messages until a final gather of every other node's pixels, dynamic ones take
//!   units from one queue on node 0 (a remote claim is a request/reply through node 0's
//!   serial message handler, a remote result is its pixels sent there), work stealing
//!   steals between random victims (a remote steal is a round trip).
//! * `mpi-master-worker` and `mpi-static-rows` follow `sched::mpi` message for message:
//!   result messages carry a 7-word header and 8 f64 words per pixel (`wire.rs`), jobs are
//!   one i64, blocking rounds are Scatter + Bcast + render + Gather + Gatherv, async is
//!   request/reply with an optional prefetched job; interactive frames are Bcast + render +
//!   Gatherv of the display pixels.
//! * `cyclesphi` follows CyclesPhi's protocols as `sched::mpi` builds them, on `nodes`
//!   clients plus a master node: the offline collective loop running concurrently with
//!   rendering, and interactive frames over interleaved (or contiguous) rows
//!   ([`policies::cyclesphi`]).

pub mod cost_map;
pub mod event;
pub mod measured;
pub mod network;
pub mod policies;
pub mod slides;
pub mod trace;
pub mod validation;

pub use cost_map::{CostMap, Costs};
pub use network::Network;
pub use policies::{JobShape, Policy, Protocol, RowLayout};

use crate::sched::UnitRecord;
use serde::{Deserialize, Serialize};

/// Costs of the shared-memory machinery inside one process (ns).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalCosts {
    /// Taking a unit from a shared queue (a contended atomic or mutex).
    pub claim_ns: f64,
    /// One steal attempt between threads of a process.
    pub steal_ns: f64,
    /// Starting a pass: spawning or waking the threads, once per pass.
    pub pass_start_ns: f64,
    /// Fixed cost of one MPI job on a rank (entering the pool, packing the header).
    pub job_ns: f64,
    /// Packing (encode) one pixel into a message, per pixel, on the sender.
    pub encode_ns_per_px: f64,
    /// Unpacking one pixel into the film on the root.
    pub decode_ns_per_px: f64,
}

impl Default for LocalCosts {
    /// Order-of-magnitude costs of the operations on a current x86 core (an uncontended
    /// atomic ≈ 20 ns, contended ≈ 100 ns; a thread wake-up ≈ 10–50 µs; copying 64 bytes
    /// ≈ a few ns). They matter only at the finest granularities.
    fn default() -> Self {
        LocalCosts {
            claim_ns: 100.0,
            steal_ns: 500.0,
            pass_start_ns: 50_000.0,
            job_ns: 5_000.0,
            encode_ns_per_px: 3.0,
            decode_ns_per_px: 3.0,
        }
    }
}

/// The machine: `nodes` ranks (or hosts), each rendering with `threads` threads.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    pub nodes: usize,
    pub threads: usize,
    /// Cores of one host.
    pub cores_per_host: f64,
    /// Ranks sharing one host: 1 on a cluster; N when N ranks run on this machine.
    pub ranks_per_host: usize,
    /// Cores one process can get at most: the host's on a cluster; less on a shared
    /// machine whose scheduler gives each process group a fair share (Linux autogroup).
    pub process_cores: f64,
    /// Runnable threads of other processes per host (the background load).
    pub background: f64,
    pub network: Network,
    pub local: LocalCosts,
}

impl Cluster {
    /// `nodes` Salomon nodes (24 cores, one rank per node, 24 threads, FDR56).
    pub fn salomon(nodes: usize) -> Self {
        Cluster {
            nodes,
            threads: 24,
            cores_per_host: 24.0,
            ranks_per_host: 1,
            process_cores: 24.0,
            background: 0.0,
            network: Network::salomon_fdr(),
            local: LocalCosts::default(),
        }
    }

    /// A thread's share of a core (≤ 1) while `renderers` ranks of the host render: the
    /// host's cores over its runnable threads (ours and the background's), and at most
    /// the process's own cap over its threads. A master that only waits for messages
    /// (blocked in MPI) is not counted.
    pub fn thread_share(&self, renderers: usize) -> f64 {
        let runnable = (renderers.max(1) * self.threads) as f64 + self.background;
        let host = self.cores_per_host / runnable.max(1e-9);
        let process = self.process_cores / self.threads as f64;
        host.min(process).min(1.0)
    }

    /// A thread's share of a core while `running` threads of one process (one per host)
    /// render: as [`Cluster::thread_share`] with the process's running threads in place of
    /// all its threads (processor sharing, used by the static policies' tails).
    pub fn running_share(&self, running: usize) -> f64 {
        let k = running.max(1) as f64;
        let host = self.cores_per_host / (k + self.background).max(1e-9);
        (host.min(self.process_cores / k)).min(1.0)
    }

    pub fn workers(&self) -> usize {
        self.nodes * self.threads
    }
}

/// What is rendered: sample passes (each a whole-image scheduler call, as `ptlab render`
/// runs them) and what a pixel weighs in a result message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// Samples per pixel of each pass, in order.
    pub passes: Vec<u32>,
    /// Bytes per pixel of a result sent to the root (64: eight f64 accumulator words).
    pub result_bytes_per_px: u64,
    /// Interactive frames (`mpi-static-rows` only): frames rendered at 1 spp each.
    pub frames: u32,
    /// An interactive frame (display pixels gathered), not an offline render: selects
    /// the mode of policies that have both (`cyclesphi`).
    #[serde(default)]
    pub interactive: bool,
}

impl Job {
    /// One pass of `spp` samples, results as f64 accumulators (offline).
    pub fn offline(spp: u32) -> Self {
        Job {
            passes: vec![spp],
            result_bytes_per_px: 64,
            frames: 1,
            interactive: false,
        }
    }

    /// One 1-spp frame whose results are display pixels of `bytes_per_px` (interactive).
    pub fn frame(bytes_per_px: u64) -> Self {
        Job {
            passes: vec![1],
            result_bytes_per_px: bytes_per_px,
            frames: 1,
            interactive: true,
        }
    }

    pub fn spp(&self) -> u32 {
        self.passes.iter().sum()
    }
}

/// What a simulation predicts.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Outcome {
    pub policy: String,
    pub wall_ns: f64,
    /// Busy (rendering) time per worker: per thread for the shared-memory policies, per
    /// rank for the MPI ones.
    pub busy_ns: Vec<f64>,
    /// Threads per worker (1, or the rank's threads for MPI policies).
    pub threads_per_worker: usize,
    pub nodes: usize,
    /// Time the root spent handling messages (and rendering, with `master_renders`).
    pub master_busy_ns: f64,
    pub messages: u64,
    pub bytes: u64,
    /// Interactive: time of one frame (ns), else 0.
    pub frame_ns: f64,
    /// Work units of one pass (tiles, rows, chunks, leaves, jobs, bands).
    pub work_units: usize,
    /// The simulated unit trace (when asked for), `worker` as in `busy_ns`.
    #[serde(skip)]
    pub units: Vec<UnitRecord>,
}

impl Outcome {
    /// `max(busy) / mean(busy)`, as `RunStats::imbalance` (1 = perfect).
    pub fn imbalance(&self) -> f64 {
        let n = self.busy_ns.len().max(1) as f64;
        let mean = self.busy_ns.iter().sum::<f64>() / n;
        let max = self.busy_ns.iter().cloned().fold(0.0, f64::max);
        if mean > 0.0 { max / mean } else { 1.0 }
    }

    /// Fraction of each node's thread time not spent rendering.
    pub fn node_idle(&self) -> Vec<f64> {
        let per_node = (self.busy_ns.len() / self.nodes.max(1)).max(1);
        let cap = self.wall_ns * (per_node * self.threads_per_worker) as f64;
        self.busy_ns
            .chunks(per_node)
            .map(|c| {
                let busy = c.iter().sum::<f64>() * self.threads_per_worker as f64;
                if cap > 0.0 { 1.0 - busy / cap } else { 0.0 }
            })
            .collect()
    }

    /// Mean of [`Outcome::node_idle`].
    pub fn mean_node_idle(&self) -> f64 {
        let v = self.node_idle();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    }

    /// Fraction of the wall time the root was busy with messages (1 = saturated).
    pub fn master_utilisation(&self) -> f64 {
        if self.wall_ns > 0.0 {
            self.master_busy_ns / self.wall_ns
        } else {
            0.0
        }
    }
}

/// Simulates `policy` rendering `job` on `cluster`; `record` keeps the unit trace.
pub fn simulate(
    policy: &Policy,
    costs: &Costs,
    job: &Job,
    cluster: &Cluster,
    record: bool,
) -> crate::Result<Outcome> {
    if cluster.nodes == 0 || cluster.threads == 0 || job.passes.is_empty() {
        return Err(crate::Error::Invalid(format!(
            "simulate: {} nodes × {} threads, {} passes (expected at least one of each)",
            cluster.nodes,
            cluster.threads,
            job.passes.len()
        )));
    }
    if job.passes.contains(&0) {
        return Err(crate::Error::Invalid("simulate: a pass of 0 spp".into()));
    }
    let mut out = policies::run(policy, costs, job, cluster, record)?;
    out.policy = policy.name();
    out.nodes = cluster.nodes;
    Ok(out)
}
