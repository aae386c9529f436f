//! Integer hashes for counter-based random numbers and per-pixel decorrelation.

/// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer with full
/// avalanche, enough to turn a structured counter into independent-looking bits.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hashes a pixel and a seed into one 64-bit key (the per-pixel `rng_hash` of Cycles).
#[inline]
pub fn pixel_hash(pixel: [u32; 2], seed: u64) -> u64 {
    mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ (((pixel[1] as u64) << 32) | pixel[0] as u64))
}
