//! What this process has used: CPU time (user + system, all threads) and peak resident
//! set size, from `getrusage(RUSAGE_SELF)` (POSIX; `ru_maxrss` is in KiB on Linux).
//!
//! The peer harness (`experiments/peers.rs`) compares ptlab with Mitsuba 3 in samples per
//! CPU-second; the Mitsuba side reads the same counters through Python's
//! `resource.getrusage(RUSAGE_SELF)`, so both renderers are measured by one definition:
//! the CPU-time difference across the render call, every worker thread included.

use serde::{Deserialize, Serialize};

/// A snapshot of the process's resource counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Usage {
    /// User + system CPU seconds of all threads so far.
    pub cpu_s: f64,
    /// Peak resident set size so far, bytes.
    pub peak_rss_bytes: u64,
}

impl Usage {
    /// The counters now (zeros if the call fails, which POSIX only allows for a bad
    /// argument).
    pub fn now() -> Usage {
        let mut ru = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: `ru` is a valid, writable `rusage`; RUSAGE_SELF is a valid `who`.
        let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, ru.as_mut_ptr()) };
        if rc != 0 {
            return Usage::default();
        }
        // SAFETY: getrusage succeeded, so it filled the struct (and zeroed() covered it).
        let ru = unsafe { ru.assume_init() };
        let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        Usage {
            cpu_s: secs(ru.ru_utime) + secs(ru.ru_stime),
            peak_rss_bytes: (ru.ru_maxrss.max(0) as u64) * 1024,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CPU time is monotone and grows by roughly the work done; the peak RSS covers an
    /// allocation that was touched.
    #[test]
    fn counts_work_and_memory() {
        let a = Usage::now();
        let mut x = 0u64;
        let t = std::time::Instant::now();
        while t.elapsed().as_secs_f64() < 0.2 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(std::hint::black_box(1));
        }
        std::hint::black_box(x);
        let big = vec![1u8; 64 << 20];
        std::hint::black_box(&big);
        let b = Usage::now();
        assert!(b.cpu_s >= a.cpu_s + 0.05, "{a:?} -> {b:?}");
        assert!(b.peak_rss_bytes >= 64 << 20, "{b:?}");
    }
}
