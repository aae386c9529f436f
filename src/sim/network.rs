//! The α–β (Hockney) network model: a message of `n` bytes between two ranks costs
//! `α + n/β`; an endpoint also spends `o` of CPU per message (LogP's overhead). Collectives
//! follow the binomial-tree costs of Thakur, Rabenseifner & Gropp, "Optimization of
//! Collective Communication Operations in MPICH" (IJHPCA 19(1), 2005): broadcast, scatter
//! and gather of small items take `⌈log₂P⌉·α` plus their bytes through the root's link;
//! a Gatherv to one root is bounded by the root's injection bandwidth (every byte enters
//! through the root's one adapter), which is what saturates an interactive frame's gather.
//!
//! Salomon defaults ([`Network::salomon_fdr`]): IT4Innovations' Salomon (2015–2021; 1008
//! nodes of 2× Intel Xeon E5-2680v3, 24 cores) is linked by InfiniBand FDR56 in a 7D
//! enhanced hypercube (IT4I documentation, "Salomon — Network", docs.it4i.cz). FDR 4×
//! signals 4 × 14.0625 Gb/s with 64b/66b coding = 54.5 Gb/s ≈ 6.8 GB/s of data per
//! direction (InfiniBand Architecture Specification, rel. 1.3); MPI achieves about 6 GB/s
//! of it, with ≈ 1 µs end-to-end latency for small messages (Mellanox ConnectX-3 FDR
//! figures; the hypercube adds ≈ 0.1 µs per switch hop, a few hops at 64+ nodes). These are
//! sourced estimates, not measurements on Salomon.

use serde::{Deserialize, Serialize};

/// Network parameters (seconds, bytes per second).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// α: latency of one message, s.
    pub latency_s: f64,
    /// β: point-to-point bandwidth of one link, B/s.
    pub link_bw: f64,
    /// Bandwidth of the root's injection (its adapter), B/s; bounds gathers to rank 0.
    pub root_bw: f64,
    /// o: CPU time an endpoint spends per message sent or received, s.
    pub overhead_s: f64,
    /// Messages above this size use the rendezvous protocol: the sender waits until the
    /// receiver has posted the matching receive (MPICH's default eager limit is 64 KiB).
    pub eager_limit: u64,
}

impl Network {
    /// Salomon's InfiniBand FDR56 (module docs for the sources).
    pub fn salomon_fdr() -> Self {
        Network {
            latency_s: 1.5e-6,
            link_bw: 6.0e9,
            root_bw: 6.0e9,
            overhead_s: 0.5e-6,
            eager_limit: 64 * 1024,
        }
    }

    /// Ranks on one host talking through shared memory (MPICH's nemesis channel: sub-µs
    /// latency, a few GB/s of memory copy). Oversubscribed ranks add their wait for a core,
    /// which the cluster model charges separately.
    pub fn shared_memory() -> Self {
        Network {
            latency_s: 0.5e-6,
            link_bw: 4.0e9,
            root_bw: 4.0e9,
            overhead_s: 0.3e-6,
            eager_limit: 64 * 1024,
        }
    }

    /// ⌈log₂ P⌉, the depth of a binomial tree over `p` ranks.
    pub fn tree_depth(p: usize) -> f64 {
        if p <= 1 {
            0.0
        } else {
            (usize::BITS - (p - 1).leading_zeros()) as f64
        }
    }

    /// One message of `bytes`, s.
    pub fn p2p_s(&self, bytes: u64) -> f64 {
        self.latency_s + bytes as f64 / self.link_bw
    }

    /// Broadcast of `bytes` from the root (binomial tree).
    pub fn bcast_s(&self, bytes: u64, p: usize) -> f64 {
        Self::tree_depth(p) * (self.latency_s + bytes as f64 / self.link_bw)
    }

    /// Scatter of `bytes` to each rank (binomial tree: the root's link carries all but its
    /// own share).
    pub fn scatter_s(&self, bytes_each: u64, p: usize) -> f64 {
        if p <= 1 {
            return 0.0;
        }
        Self::tree_depth(p) * self.latency_s + (p as f64 - 1.0) * bytes_each as f64 / self.root_bw
    }

    /// Gather of `total_bytes` (from all ranks but the root) to the root: tree latency plus
    /// every byte through the root's adapter, plus the root's per-message overhead for each
    /// of the `p − 1` contributions (MPICH's Gatherv posts one receive per rank).
    pub fn gather_s(&self, total_bytes: u64, p: usize) -> f64 {
        if p <= 1 {
            return 0.0;
        }
        Self::tree_depth(p) * self.latency_s
            + (p as f64 - 1.0) * self.overhead_s
            + total_bytes as f64 / self.root_bw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_depth_is_ceil_log2() {
        let d: Vec<f64> = [1, 2, 3, 4, 5, 64, 65, 1024]
            .iter()
            .map(|&p| Network::tree_depth(p))
            .collect();
        assert_eq!(d, vec![0.0, 1.0, 2.0, 2.0, 3.0, 6.0, 7.0, 10.0]);
    }

    /// A 1080p f32 frame (24.9 MB) through one FDR adapter takes ≈ 4 ms: the interactive
    /// gather's bandwidth floor at any node count.
    #[test]
    fn gather_is_bounded_by_root_bandwidth() {
        let n = Network::salomon_fdr();
        let bytes = 1920 * 1080 * 12;
        let t = n.gather_s(bytes, 64);
        assert!(
            t > bytes as f64 / 6.0e9 && t < bytes as f64 / 6.0e9 + 1e-4,
            "{t}"
        );
    }
}
