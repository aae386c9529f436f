//! Naming a worker that died mid-job.
//!
//! **Why a pidfd watcher.** MPICH 4.0.2's Hydra SIGKILLs every rank within milliseconds of
//! one rank's death (its default auto-cleanup), and prints only the dead process's PID and
//! host. Under `-disable-auto-cleanup` Hydra's proxy usually fails too ("unable to forward
//! PMI response to MPI process") and tears the job down just as fast, so the master's MPI
//! calls never get to return an error (measured here: the master lived 0.1–0.4 s after a
//! worker's SIGKILL in 5 of 6 runs). The master cannot win that race by polling. It can by
//! waiting on the workers' exits directly: every rank tells the master its PID and host at
//! start-up ([`exchange`]), and for each worker on the master's host a thread polls a
//! `pidfd_open(2)` descriptor, which becomes readable the moment that process exits. The
//! thread prints the naming message at once (one `write`, no MPI call: MPI is initialised
//! `Funneled`) and raises a flag the master's dispatch loop checks between messages. The
//! checkpoint a message names is the last one written, so it is intact whether or not
//! Hydra kills the master next.
//!
//! Workers on other hosts cannot be watched this way; their death ends the job through
//! Hydra, and the periodic checkpoint survives all the same.

use super::{Mpi, heartbeat};
use mpi::traits::*;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU32, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Bytes of a host name sent at start-up (longer names are cut).
const HOST_BYTES: usize = 64;

/// One rank's process.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Peer {
    pub rank: i32,
    pub pid: u32,
    pub host: String,
}

/// This machine's host name (`/proc/sys/kernel/hostname`, as `uname -n`).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

/// `rank 0 = pid P on HOST, rank 1 = …`: printed at start-up, so that the PID Hydra
/// names when a rank dies maps to a rank even when the watcher loses the race.
pub fn describe(peers: &[Peer]) -> String {
    peers
        .iter()
        .map(|p| format!("rank {} = pid {} on {}", p.rank, p.pid, p.host))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Gathers every rank's PID and host to rank 0 (empty elsewhere). Collective.
pub fn exchange(mpi: &Mpi) -> Vec<Peer> {
    let mut mine = [0u8; 4 + HOST_BYTES];
    mine[..4].copy_from_slice(&std::process::id().to_le_bytes());
    let host = host_name();
    let n = host.len().min(HOST_BYTES);
    mine[4..4 + n].copy_from_slice(&host.as_bytes()[..n]);
    let root = mpi.world.process_at_rank(0);
    if mpi.rank != 0 {
        root.gather_into(&mine[..]);
        return Vec::new();
    }
    let mut all = vec![0u8; mine.len() * mpi.size as usize];
    root.gather_into_root(&mine[..], &mut all[..]);
    all.chunks(mine.len())
        .enumerate()
        .map(|(r, c)| {
            let host = &c[4..];
            let end = host.iter().position(|&b| b == 0).unwrap_or(host.len());
            Peer {
                rank: r as i32,
                pid: u32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                host: String::from_utf8_lossy(&host[..end]).into_owned(),
            }
        })
        .collect()
}

/// What the naming message says about the checkpoint: updated by the master after every
/// checkpoint it writes.
#[derive(Debug)]
pub struct CheckpointState {
    pub path: Option<PathBuf>,
    /// Completed jobs in the last checkpoint written (`usize::MAX`: none written yet).
    pub jobs_written: AtomicUsize,
    pub jobs_total: usize,
}

impl CheckpointState {
    fn describe(&self) -> String {
        let k = self.jobs_written.load(Ordering::SeqCst);
        match &self.path {
            Some(p) if k != usize::MAX => format!(
                "checkpoint of {k}/{} jobs at {}; continue with the same command plus \
                 `--resume {}`",
                self.jobs_total,
                p.display(),
                p.display()
            ),
            Some(p) => format!(
                "no checkpoint written yet ({} would have held it)",
                p.display()
            ),
            None => "no checkpoint (run with --checkpoint-every SECONDS to keep the \
                     completed jobs)"
                .into(),
        }
    }
}

/// Watches the workers on this host; see the module documentation.
pub struct Watcher {
    dead: Arc<AtomicI32>,
    /// Set once every job is in: workers exiting after that are not failures.
    finished: Arc<AtomicBool>,
    /// Per rank: jobs handed out and not yet returned. A worker that exits owing none
    /// (an `async` worker told "no more jobs") ends normally and is not reported.
    owed: Arc<Vec<AtomicU32>>,
    checkpoint: Arc<CheckpointState>,
    peers: Vec<Peer>,
}

impl Watcher {
    /// Starts watching every peer other than this process that runs on this host. Peers
    /// whose pidfd cannot be opened (another PID namespace, an old kernel) are not
    /// watched; the job still ends through Hydra if they die.
    ///
    /// With `beats` (rank 0's [`heartbeat::Listener`]) a second thread also names a worker
    /// that falls silent for [`heartbeat::LOST_AFTER`], on any host: a rank whose link is
    /// down. `every_rank_needed`: the protocol's collectives wait for every rank (`cyclesphi`,
    /// `blocking-rounds`), so a silent rank is lost even if it owes no job.
    pub fn start(
        peers: Vec<Peer>,
        checkpoint: Arc<CheckpointState>,
        beats: Option<heartbeat::Listener>,
        every_rank_needed: bool,
    ) -> Watcher {
        let dead = Arc::new(AtomicI32::new(-1));
        let finished = Arc::new(AtomicBool::new(false));
        let owed: Arc<Vec<AtomicU32>> = Arc::new(peers.iter().map(|_| 0.into()).collect());
        let here = host_name();
        let me = std::process::id();
        let mut fds = Vec::new();
        for p in &peers {
            if p.host != here || p.pid == me {
                continue;
            }
            // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or −1.
            let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, p.pid as libc::pid_t, 0) };
            if fd >= 0 {
                fds.push((fd as libc::c_int, p.clone()));
            }
        }
        if !fds.is_empty() {
            let (dead, finished, owed, ck) = (
                dead.clone(),
                finished.clone(),
                owed.clone(),
                checkpoint.clone(),
            );
            let spawned = std::thread::Builder::new()
                .name("ptlab-mpi-watch".into())
                .spawn(move || watch(fds, &dead, &finished, &owed, &ck));
            if let Err(e) = spawned {
                eprintln!(
                    "warning: cannot watch the MPI workers ({e}); a dead worker is not named"
                );
            }
        }
        if let Some(beats) = beats {
            let (dead, finished, owed, ck, peers) = (
                dead.clone(),
                finished.clone(),
                owed.clone(),
                checkpoint.clone(),
                peers.clone(),
            );
            let spawned = std::thread::Builder::new()
                .name("ptlab-mpi-beats".into())
                .spawn(move || {
                    watch_beats(
                        &beats,
                        &peers,
                        &dead,
                        &finished,
                        &owed,
                        every_rank_needed,
                        &ck,
                    )
                });
            if let Err(e) = spawned {
                eprintln!(
                    "warning: cannot watch the MPI workers' heartbeats ({e}); a worker whose \
                     link goes down is not named"
                );
            }
        }
        Watcher {
            dead,
            finished,
            owed,
            checkpoint,
            peers,
        }
    }

    /// The rank of a worker seen to exit, if any.
    pub fn dead_rank(&self) -> Option<&Peer> {
        let r = self.dead.load(Ordering::SeqCst);
        (r >= 0).then(|| &self.peers[r as usize])
    }

    /// Job handed to `rank`.
    pub fn assigned(&self, rank: i32) {
        self.owed[rank as usize].fetch_add(1, Ordering::SeqCst);
    }

    /// `rank` returned a job.
    pub fn returned(&self, rank: i32) {
        self.owed[rank as usize].fetch_sub(1, Ordering::SeqCst);
    }

    /// Every job is in: from now on a worker's exit is the normal end of the job.
    pub fn finish(&self) {
        self.finished.store(true, Ordering::SeqCst);
    }

    pub fn checkpoint(&self) -> &CheckpointState {
        &self.checkpoint
    }
}

/// The watcher thread: blocks in `poll(2)` on the pidfds until one becomes readable (its
/// process exited). A worker that owed jobs is named on stderr and recorded for the
/// master, whose waits poll [`Watcher::dead_rank`]; one that owed none is dropped from
/// the watch. The descriptors live as long as the process.
fn watch(
    mut fds: Vec<(libc::c_int, Peer)>,
    dead: &AtomicI32,
    finished: &AtomicBool,
    owed: &[AtomicU32],
    ck: &CheckpointState,
) {
    let mut polls: Vec<libc::pollfd> = fds
        .iter()
        .map(|(fd, _)| libc::pollfd {
            fd: *fd,
            events: libc::POLLIN,
            revents: 0,
        })
        .collect();
    while !polls.is_empty() {
        // SAFETY: `polls` is a valid array of `polls.len()` pollfd structs.
        let n = unsafe { libc::poll(polls.as_mut_ptr(), polls.len() as libc::nfds_t, -1) };
        if n < 0 {
            if std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return;
        }
        if let Some(i) = polls.iter().position(|p| p.revents != 0) {
            if finished.load(Ordering::SeqCst) {
                return;
            }
            if owed[fds[i].1.rank as usize].load(Ordering::SeqCst) == 0 {
                polls.swap_remove(i);
                fds.swap_remove(i);
                continue;
            }
            let p = &fds[i].1;
            super::print_line(&format!(
                "error: rank {} (pid {} on {}) stopped responding: its process exited \
                 mid-job; {}",
                p.rank,
                p.pid,
                p.host,
                ck.describe()
            ));
            dead.store(p.rank, Ordering::SeqCst);
            return;
        }
    }
}

/// How long the beats' watcher leaves the master, after naming a lost rank, to give up by
/// itself (save a final checkpoint, `MPI_Abort`) before it ends the process: the master may
/// be blocked in a collective step that waits for the lost rank and never polls again.
const GIVE_UP_GRACE: Duration = Duration::from_secs(2);

/// The heartbeats' watcher thread (see [`heartbeat`]): records when each rank last beat;
/// a rank silent for [`heartbeat::LOST_AFTER`] that the job still needs is named on
/// stderr with its host and recorded for the master. If the master has not ended the job
/// [`GIVE_UP_GRACE`] later, this thread ends the process (exit status 1); the last
/// periodic checkpoint, written whole and renamed into place, is what the message names.
fn watch_beats(
    beats: &heartbeat::Listener,
    peers: &[Peer],
    dead: &AtomicI32,
    finished: &AtomicBool,
    owed: &[AtomicU32],
    every_rank_needed: bool,
    ck: &CheckpointState,
) {
    let t0 = Instant::now();
    let mut last = vec![t0; peers.len()];
    loop {
        if finished.load(Ordering::SeqCst) || dead.load(Ordering::SeqCst) >= 0 {
            return;
        }
        if let Some(r) = beats.receive(heartbeat::PERIOD)
            && r > 0
            && (r as usize) < last.len()
        {
            last[r as usize] = Instant::now();
        }
        let lost = (1..peers.len()).find(|&r| {
            last[r].elapsed() > heartbeat::LOST_AFTER
                && (every_rank_needed || owed[r].load(Ordering::SeqCst) > 0)
        });
        let Some(r) = lost else { continue };
        if finished.load(Ordering::SeqCst)
            || dead
                .compare_exchange(-1, r as i32, Ordering::SeqCst, Ordering::SeqCst)
                .is_err()
        {
            return;
        }
        let p = &peers[r];
        super::print_line(&format!(
            "error: rank {} (pid {} on {}) stopped responding: no heartbeat for {:.1} s \
             (its host or its link is down); {}",
            p.rank,
            p.pid,
            p.host,
            last[r].elapsed().as_secs_f64(),
            ck.describe()
        ));
        std::thread::sleep(GIVE_UP_GRACE);
        if !finished.load(Ordering::SeqCst) {
            super::print_line(&format!(
                "error: rank 0 ends the job: it is still waiting for rank {} in MPI",
                p.rank
            ));
            std::thread::sleep(super::OUTPUT_DRAIN);
            // SAFETY: ends the process; no MPI call from this thread (Funneled).
            unsafe { libc::_exit(1) }
        }
        return;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn sleeper() -> std::process::Child {
        std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .expect("spawn sleep")
    }

    fn peers(children: &[&std::process::Child]) -> Vec<Peer> {
        let me = Peer {
            rank: 0,
            pid: std::process::id(),
            host: host_name(),
        };
        std::iter::once(me)
            .chain(children.iter().enumerate().map(|(i, c)| Peer {
                rank: i as i32 + 1,
                pid: c.id(),
                host: host_name(),
            }))
            .collect()
    }

    fn state() -> Arc<CheckpointState> {
        Arc::new(CheckpointState {
            path: Some("x.ckpt".into()),
            jobs_written: 3.into(),
            jobs_total: 8,
        })
    }

    /// Property: of two watched processes on this host, the one SIGKILLed is reported
    /// (with its rank and pid) within 10 s, and the other is not.
    #[test]
    fn names_the_process_that_died() {
        let (mut a, mut b) = (sleeper(), sleeper());
        let w = Watcher::start(peers(&[&a, &b]), state(), None, false);
        w.assigned(1);
        w.assigned(2);
        assert!(w.dead_rank().is_none());
        b.kill().unwrap();
        let t0 = Instant::now();
        while w.dead_rank().is_none() {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "death not seen in 10 s"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        let dead = w.dead_rank().unwrap().clone();
        assert_eq!((dead.rank, dead.pid), (2, b.id()));
        a.kill().unwrap();
        let _ = (a.wait(), b.wait());
        assert!(
            w.checkpoint()
                .describe()
                .contains("checkpoint of 3/8 jobs at x.ckpt")
        );
    }

    /// Property: a worker exiting with no job owed, or after every job is in, is the
    /// normal end of its part and is not reported; a later death of one owing a job is.
    #[test]
    fn a_worker_owing_nothing_is_not_reported() {
        let (mut a, mut b) = (sleeper(), sleeper());
        let w = Watcher::start(peers(&[&a, &b]), state(), None, false);
        w.assigned(1);
        w.returned(1);
        a.kill().unwrap();
        a.wait().unwrap();
        std::thread::sleep(Duration::from_millis(200));
        assert!(w.dead_rank().is_none());
        w.assigned(2);
        b.kill().unwrap();
        let t0 = Instant::now();
        while w.dead_rank().is_none() {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "death not seen in 10 s"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(w.dead_rank().unwrap().rank, 2);
        let _ = b.wait();
        let mut c = sleeper();
        let w = Watcher::start(peers(&[&c]), state(), None, false);
        w.assigned(1);
        w.finish();
        c.kill().unwrap();
        c.wait().unwrap();
        std::thread::sleep(Duration::from_millis(200));
        assert!(w.dead_rank().is_none());
    }
}
