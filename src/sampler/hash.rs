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

/// A 32-bit integer hash with low bias (Wellons' `lowbias32`, hash-prospector), used to turn
/// structured seeds into the well-mixed scramble keys that hash-based Owen scrambling needs
/// (Burley 2020 §3: the Laine–Karras permutation is only as random as its seed).
#[inline]
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// Derives a 32-bit key for sub-stream `tag` (a dimension, a digit position, …) of a
/// 64-bit key: distinct tags give unrelated keys.
#[inline]
pub fn derive32(key: u64, tag: u64) -> u32 {
    (mix64(key ^ tag.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15)) >> 32) as u32
}

/// Independent uniform bits of `(pixel key, index, dim)`: the padding values of the
/// structured samplers (the same construction as [`super::Independent`]).
#[inline]
pub fn independent_bits(pixel_key: u64, index: u32, dim: u32) -> u32 {
    let c = mix64(
        pixel_key ^ (((index as u64) << 32) | dim as u64).wrapping_mul(0xd6e8_feb8_6659_fd93),
    );
    (c >> 32) as u32
}
