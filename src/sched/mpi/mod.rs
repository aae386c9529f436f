//! Distributed rendering over MPI (feature `mpi`), after CyclesPhi's design:
//!
//! * rank 0 loads the scene and broadcasts it ([`broadcast`]; the slides' Bcast of
//!   KernelData/KernelTextures) so other ranks need no file system;
//! * offline frames: master–worker ([`master_worker`]): CyclesPhi's continuous
//!   Gatherv/Scatterv loop on a communication thread beside the renderer (`cyclesphi`),
//!   ptlab's rounds that wait for every job (`blocking-rounds`), or point-to-point
//!   request/reply with optional prefetch (`async`);
//! * interactive frames: fixed rows per rank (interleaved or contiguous), each 1-spp frame
//!   gathered to rank 0 with Gatherv ([`static_rows`]), in full or compact pixel formats.
//!
//! Every rank renders with all its threads (rayon inside the rank; MPI is initialised with
//! `Threading::Funneled`, so only the main thread calls MPI — in `cyclesphi` the main thread
//! is the communication loop and a spawned thread drives the rayon pool). Jobs carry whole pixels'
//! accumulators for a sample range that starts from an empty film, so the gathered image is
//! bit-identical to a single-process render.

pub mod broadcast;
pub mod heartbeat;
pub mod job_checkpoint;
/// The job lists and row layouts (ungated: the simulator models them too).
pub use crate::sched::jobs;
pub mod liveness;
pub mod master_worker;
pub mod static_rows;
pub mod supervisor;
pub mod wire;

use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

pub use jobs::JobShape;

/// The MPI environment of this process.
pub struct Mpi {
    _universe: mpi::environment::Universe,
    pub world: SimpleCommunicator,
    pub rank: i32,
    pub size: i32,
}

impl Mpi {
    /// Initialises MPI with at least `Funneled` threading and installs a panic hook that
    /// names the rank and aborts the whole job (so a failing rank never leaves the others
    /// waiting in a collective).
    pub fn init() -> crate::Result<Mpi> {
        let (universe, threading) = mpi::initialize_with_threading(mpi::Threading::Funneled)
            .ok_or_else(|| crate::Error::Invalid("MPI was already initialised".into()))?;
        if threading < mpi::Threading::Funneled {
            return Err(crate::Error::Invalid(format!(
                "the MPI library provides only {threading:?} threading; ptlab needs Funneled"
            )));
        }
        let world = universe.world();
        let rank = world.rank();
        let size = world.size();
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            eprintln!("error: rank {rank} of {size} panicked: {info}");
            default(info);
            SimpleCommunicator::world().abort(3);
        }));
        Ok(Mpi {
            _universe: universe,
            world,
            rank,
            size,
        })
    }

    /// Ends the job with exit status 1 after an error every rank knows about (rank 0's
    /// broadcast load failure): rank 0 prints `msg`, then all ranks meet in a barrier and
    /// finalise before exiting. Exiting early would make MPICH's Hydra SIGKILL the other
    /// ranks, and a rank 0 still on its way to printing loses its message (seen in CI).
    pub fn fail_collectively(self, msg: &str) -> ! {
        if self.rank == 0 {
            eprintln!("error: {msg}");
        }
        self.end(1)
    }

    /// Ends MPI on every rank after a job all ranks completed (collective): a barrier, so
    /// that no rank leaves while another still expects a message from it, then
    /// `MPI_Finalize` — except on MPICH's `ch4:ucx` device, where the process exits at once
    /// after the barrier without finalising.
    ///
    /// **Why.** MPICH 4.0.2's UCX finalize hook closes every endpoint with
    /// `ucp_disconnect_nb` (flush mode) and then blocks in a PMI barrier without progressing
    /// UCX. Over UCX's TCP transport (ranks on different hosts, `UCX_TLS=tcp,self`) the flush
    /// of an endpoint can need the peer's progress, and a peer that finished its own
    /// disconnects first sits in the PMI read: both wait forever (seen across emulated hosts
    /// in 5 of 6 runs of a plain C program that broadcasts 1 MB; gdb: two ranks in
    /// `uct_tcp_iface_progress` under `PMPI_Finalize`, the third in the PMI `read`). It is
    /// the deadlock of UCX issue #8738 / Open MPI #11087, which Open MPI fixed by
    /// progressing during its fence. Leaving after the barrier is safe: every rank's
    /// outputs are written and renamed, every message of the job has been received (the
    /// barrier orders them), and the rank still tells Hydra it finalised ([`pmi_finalize`]),
    /// so that its exit is taken as a normal one.
    pub fn finish(self) {
        if skip_finalize() {
            self.end(0)
        }
        self.world.barrier();
        drop(self);
    }

    /// Barrier, then finalise (or not, see [`Mpi::finish`]) and exit with `code`.
    fn end(self, code: i32) -> ! {
        self.world.barrier();
        if skip_finalize() {
            use std::io::Write;
            let _ = std::io::stdout().flush();
            let _ = std::io::stderr().flush();
            pmi_finalize();
            // SAFETY: ends this process without running MPI's or UCX's teardown (see
            // `finish`); stdio is flushed above and every output file is closed.
            unsafe { libc::_exit(code) }
        }
        drop(self);
        std::process::exit(code)
    }

    /// Ends the whole job from any rank with a message naming it (MPI_Abort).
    pub fn fail(&self, msg: &str) -> ! {
        print_line(&format!(
            "error: rank {} of {}: {msg}",
            self.rank, self.size
        ));
        // MPI_Abort makes Hydra kill every rank at once, dropping output its proxies have not
        // forwarded yet (this message, or a supervisor's naming a dead rank): give them time.
        std::thread::sleep(OUTPUT_DRAIN);
        self.world.abort(1)
    }
}

/// The process-manager half of `MPI_Finalize`, without the network teardown: tells
/// Hydra this rank ended normally (PMI-1 wire protocol, which MPICH's client speaks on the
/// descriptor `PMI_FD`: `cmd=finalize`, answered by `cmd=finalize_ack`). Without it,
/// Hydra's proxy takes the exit of a rank that did not finalise as a failure and SIGKILLs
/// the ranks it runs beside (seen with several ranks on one host: exit code 9). Waits at
/// most 10 s for the answer; returns whether it came.
fn pmi_finalize() -> bool {
    let Some(fd) = std::env::var("PMI_FD")
        .ok()
        .and_then(|v| v.parse::<libc::c_int>().ok())
    else {
        return false;
    };
    let msg = b"cmd=finalize\n";
    let mut sent = 0;
    while sent < msg.len() {
        // SAFETY: writes from a live buffer to a descriptor this process inherited.
        let n = unsafe { libc::write(fd, msg[sent..].as_ptr().cast(), msg.len() - sent) };
        if n <= 0 {
            return false;
        }
        sent += n as usize;
    }
    let mut got = Vec::new();
    let mut buf = [0u8; 256];
    while !got.contains(&b'\n') {
        let mut p = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd; then a read into a live buffer of its length.
        let n = unsafe {
            if libc::poll(&mut p, 1, 10_000) != 1 {
                return false;
            }
            libc::read(fd, buf.as_mut_ptr().cast(), buf.len())
        };
        if n <= 0 {
            return false;
        }
        got.extend_from_slice(&buf[..n as usize]);
    }
    String::from_utf8_lossy(&got).contains("finalize_ack")
}

/// Whether this MPI library's `MPI_Finalize` can deadlock across hosts and is skipped at
/// the end of a job (MPICH's `ch4:ucx` device; see [`Mpi::finish`]).
fn skip_finalize() -> bool {
    mpi::environment::library_version()
        .map(|v| v.contains("ch4:ucx"))
        .unwrap_or(false)
}

/// How long a rank that ends the job waits after its last message before it exits or
/// aborts, so that Hydra forwards the message before tearing the job down.
pub const OUTPUT_DRAIN: std::time::Duration = std::time::Duration::from_millis(300);

/// Writes `line` and a newline to stderr in one `write(2)`: ranks share Hydra's output
/// stream, and a message written in pieces interleaves with another rank's (seen when the
/// supervisor and rank 0's watcher report the same death at once).
pub fn print_line(line: &str) {
    let mut b = String::with_capacity(line.len() + 1);
    b.push_str(line);
    b.push('\n');
    let _ = std::io::Write::write_all(&mut std::io::stderr().lock(), b.as_bytes());
}

/// Per-rank communication counters.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct CommStats {
    pub rank: i32,
    pub messages_sent: u64,
    pub bytes_sent: u64,
    pub messages_received: u64,
    pub bytes_received: u64,
    /// Seconds spent inside MPI calls (including waiting in them).
    pub mpi_seconds: f64,
    /// Seconds spent rendering.
    pub busy_seconds: f64,
    pub jobs: u64,
}

impl CommStats {
    pub fn sent(&mut self, bytes: usize) {
        self.messages_sent += 1;
        self.bytes_sent += bytes as u64;
    }
    pub fn received(&mut self, bytes: usize) {
        self.messages_received += 1;
        self.bytes_received += bytes as u64;
    }
    /// Times an MPI call.
    pub fn timed<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let r = f();
        self.mpi_seconds += t.elapsed().as_secs_f64();
        r
    }
    fn to_f64s(self) -> [f64; 8] {
        [
            self.rank as f64,
            self.messages_sent as f64,
            self.bytes_sent as f64,
            self.messages_received as f64,
            self.bytes_received as f64,
            self.mpi_seconds,
            self.busy_seconds,
            self.jobs as f64,
        ]
    }
    fn from_f64s(v: &[f64]) -> CommStats {
        CommStats {
            rank: v[0] as i32,
            messages_sent: v[1] as u64,
            bytes_sent: v[2] as u64,
            messages_received: v[3] as u64,
            bytes_received: v[4] as u64,
            mpi_seconds: v[5],
            busy_seconds: v[6],
            jobs: v[7] as u64,
        }
    }
}

/// Gathers every rank's counters to rank 0 (`None` elsewhere).
pub fn gather_comm_stats(mpi: &Mpi, mine: CommStats) -> Option<Vec<CommStats>> {
    let root = mpi.world.process_at_rank(0);
    let send = mine.to_f64s();
    if mpi.rank == 0 {
        let mut all = vec![0f64; 8 * mpi.size as usize];
        root.gather_into_root(&send[..], &mut all[..]);
        Some(all.chunks(8).map(CommStats::from_f64s).collect())
    } else {
        root.gather_into(&send[..]);
        None
    }
}
