//! Nested uniform ("Owen") scrambling in base 2 (Owen 1995, "Randomly permuted (t,m,s)-nets
//! and (t,s)-sequences").
//!
//! A nested uniform scramble flips bit `k` (counted from the most significant) of a
//! coordinate by a random bit that depends on the `k` bits above it. Laine & Karras (2011,
//! "Stratified sampling for stochastic transparency") observed that in *bit-reversed*
//! order, any function in which each output bit depends only on lower input bits —
//! multiplication by an even constant, addition — has exactly that dependency structure, so
//! a few multiply–xor rounds give a cheap approximate Owen scramble. Burley 2020
//! ("Practical Hash-based Owen Scrambling", JCGT 9(4)) made this practical for rendering,
//! also using it to shuffle sample indices; Vegdahl (2021, "Building a better LK hash")
//! found constants with much better avalanche, which `sobol_burley` 0.5 uses.
//!
//! All three are bijections of `u32` that preserve (t,m,s)-net structure (each maps every
//! elementary interval of length 2^-k onto one), which the tests check.

use crate::sampler::hash::mix64;

/// The Laine–Karras permutation as published in Burley 2020 (listing 1), acting on
/// bit-reversed values.
#[inline(always)]
pub fn laine_karras_rev(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Vegdahl's improved LK-style hash (the one in `sobol_burley` 0.5), acting on bit-reversed
/// values. `seed` must already be well mixed.
#[inline(always)]
pub fn vegdahl_rev(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Burley's `nested_uniform_scramble` with the original Laine–Karras permutation.
#[inline(always)]
pub fn owen_lk(x: u32, seed: u32) -> u32 {
    laine_karras_rev(x.reverse_bits(), seed).reverse_bits()
}

/// Hash-based Owen scramble with Vegdahl's improved hash (the default `owen`).
#[inline(always)]
pub fn owen_vegdahl(x: u32, seed: u32) -> u32 {
    vegdahl_rev(x.reverse_bits(), seed).reverse_bits()
}

/// A full nested uniform scramble: the flip of bit `k` is a hash of the seed and the `k`
/// bits above it. 32 hashes per value — a reference for the fast LK-style hashes (and the
/// `owen-exact` randomisation), not a fast path.
pub fn owen_exact(x: u32, seed: u32) -> u32 {
    let mut out = x;
    let key = (seed as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    for k in 0..32u32 {
        // The prefix of the k most significant bits, tagged with k so that levels differ.
        let prefix = if k == 0 { 0 } else { (x >> (32 - k)) as u64 };
        let node = (1u64 << k) | prefix;
        let flip = (mix64(key ^ node) >> 63) as u32;
        out ^= flip << (31 - k);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nested structure: points sharing their top k bits still share them after the
    /// scramble (the scramble maps elementary intervals onto elementary intervals), and the
    /// map is a bijection (checked on a 2^16 subset of distinct inputs).
    #[test]
    fn scrambles_are_nested_bijections() {
        let fs: [fn(u32, u32) -> u32; 3] = [owen_lk, owen_vegdahl, owen_exact];
        for f in fs {
            for seed in [1u32, 0xdead_beef, 0x1234_5678] {
                let mut seen = std::collections::HashSet::new();
                for i in 0..(1u32 << 16) {
                    let x = i.wrapping_mul(0x9e37_79b9); // distinct inputs
                    let y = x ^ 0x0000_ffff; // same top 16 bits
                    let (fx, fy) = (f(x, seed), f(y, seed));
                    assert_eq!(fx >> 16, fy >> 16);
                    assert!(seen.insert(fx), "collision: not a bijection");
                }
                // Top-k prefixes of 0..2^k map onto all 2^k prefixes (bijective per level).
                for k in 1..=12u32 {
                    let mut hit = vec![false; 1 << k];
                    for p in 0..(1u32 << k) {
                        hit[(f(p << (32 - k), seed) >> (32 - k)) as usize] = true;
                    }
                    assert!(hit.iter().all(|&h| h));
                }
            }
        }
    }
}
