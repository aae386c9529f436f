//! Per-rank supervision, so that a rank killed outright is named on the job's stderr.
//!
//! MPICH's Hydra tears a job down ≈ 20 ms after one of its processes dies, as soon as the
//! proxy sees that process's stdio pipes and PMI socket close — faster than any watcher in
//! the surviving ranks can print (measured: rank 0's pidfd watcher got its message out in
//! about two of three kills). So the process Hydra launches does not render: it forks the
//! real rank and keeps the PMI socket and stdio open. When the rank dies by a signal, Hydra
//! has seen nothing yet; the supervisor prints which rank, pid and host died and how, and
//! only then exits, which ends the job as before. The rank runs with
//! `PR_SET_PDEATHSIG(SIGKILL)`, so it never outlives its supervisor.

/// The environment variable that marks the supervised child (tests find the rank's real
/// pid by it).
pub const SUPERVISED_ENV: &str = "PTLAB_MPI_SUPERVISED";

/// Under an MPI launcher (Hydra's `PMI_RANK` set), forks: returns in the child, which
/// goes on to be the MPI rank; the parent waits for it, reports a death by signal naming
/// `PMI_RANK`, pid and host plus `hint`, and exits with the child's status. Without a
/// launcher, or when already supervised, returns at once. Must be called before any
/// thread is started and before MPI is initialised.
pub fn supervise(hint: &str) {
    let Ok(rank) = std::env::var("PMI_RANK") else {
        return;
    };
    if std::env::var_os(SUPERVISED_ENV).is_some() {
        return;
    }
    // SAFETY: single-threaded here (called first thing in the MPI render path); the child
    // continues with a copy of this process, the parent only waits and prints.
    let pid = unsafe { libc::fork() };
    if pid < 0 {
        // No supervision possible; render unsupervised rather than not at all.
        return;
    }
    if pid == 0 {
        // SAFETY: plain syscalls on this process.
        unsafe {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            // The parent may have died between fork and prctl.
            if libc::getppid() == 1 {
                libc::_exit(1);
            }
            std::env::set_var(SUPERVISED_ENV, "1");
        }
        return;
    }
    // SIGINT/SIGTERM from the launcher (Hydra forwards Ctrl-C to the processes it
    // started) are passed on to the rank; the supervisor stays to report. They are blocked
    // here and taken synchronously, so no handler and no shared state are needed; SIGCHLD
    // too, so that the wait wakes when the rank ends.
    let mut status: libc::c_int = 0;
    // SAFETY: plain signal-mask and wait syscalls on this process and its own child; the
    // mask is this (single-threaded) parent's, the child keeps its default dispositions.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGCHLD] {
            libc::sigaddset(&mut set, sig);
        }
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        loop {
            let r = libc::waitpid(pid, &mut status, libc::WNOHANG);
            if r == pid {
                break;
            }
            if r < 0 && std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted {
                std::process::exit(1);
            }
            let mut info: libc::siginfo_t = std::mem::zeroed();
            let wait = libc::timespec {
                tv_sec: 0,
                tv_nsec: 100_000_000,
            };
            let sig = libc::sigtimedwait(&set, &mut info, &wait);
            if sig == libc::SIGINT || sig == libc::SIGTERM {
                libc::kill(pid, sig);
            }
        }
    }
    if libc::WIFEXITED(status) {
        std::process::exit(libc::WEXITSTATUS(status));
    }
    let sig = if libc::WIFSIGNALED(status) {
        libc::WTERMSIG(status)
    } else {
        0
    };
    super::print_line(&format!(
        "error: rank {rank} (pid {pid} on {}) was killed by signal {sig} ({}); the job ends. {hint}",
        super::liveness::host_name(),
        signal_name(sig)
    ));
    std::thread::sleep(super::OUTPUT_DRAIN);
    std::process::exit(128 + sig);
}

fn signal_name(sig: libc::c_int) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGBUS => "SIGBUS",
        libc::SIGABRT => "SIGABRT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        _ => "signal",
    }
}
