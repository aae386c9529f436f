//! Helpers shared by the integration tests (each test binary uses a subset).
#![allow(dead_code)]

pub mod chi2;

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// A seeded generator, so that a failure reproduces.
pub fn rng(seed: u64) -> SmallRng {
    SmallRng::seed_from_u64(seed)
}

pub fn u2(r: &mut SmallRng) -> [f32; 2] {
    [r.random::<f32>(), r.random::<f32>()]
}

/// `|a − b| ≤ tol · max(|a|, |b|, floor)`.
pub fn close(a: f32, b: f32, tol: f32, floor: f32) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(floor)
}
