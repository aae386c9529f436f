//! Run statistics: one record per work unit, so experiments can explain why a policy wins.

use crate::film::Rect;
use crate::kernel::KernelStats;
use serde::{Deserialize, Serialize};

/// One work unit as it ran.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct UnitRecord {
    pub rect: Rect,
    pub worker: u32,
    /// Nanoseconds since the job started.
    pub start_ns: u64,
    pub end_ns: u64,
    pub samples: u64,
}

/// Statistics of one scheduler run.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunStats {
    pub scheduler: String,
    pub threads: usize,
    pub wall_ns: u64,
    pub kernel: KernelStats,
    pub units: Vec<UnitRecord>,
}

impl RunStats {
    pub fn wall_seconds(&self) -> f64 {
        self.wall_ns as f64 * 1e-9
    }
    /// Busy time per worker (sum of its units' durations), in ns.
    pub fn busy_ns(&self) -> Vec<u64> {
        let mut busy = vec![0u64; self.threads.max(1)];
        for u in &self.units {
            if let Some(b) = busy.get_mut(u.worker as usize) {
                *b += u.end_ns - u.start_ns;
            }
        }
        busy
    }
    /// Load imbalance: max busy / mean busy (1 = perfect).
    pub fn imbalance(&self) -> f64 {
        let busy = self.busy_ns();
        let max = *busy.iter().max().unwrap_or(&0) as f64;
        let mean = busy.iter().sum::<u64>() as f64 / busy.len() as f64;
        if mean > 0.0 { max / mean } else { 1.0 }
    }
}
