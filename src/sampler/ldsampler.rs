//! Mitsuba 3's `ldsampler` (`src/samplers/ldsampler.cpp`, after Mitsuba 0.x's default
//! sampler): Kollig and Keller's (2002, "Efficient multidimensional sampling") padded
//! (0, 2)-sequence. Every 2D draw takes the same (0, 2)-sequence — van der Corput
//! (`radical_inverse_2`) in x, the second Sobol dimension (`sobol_2`) in y — digitally
//! shifted by a per-pixel XOR scramble and with the sample order shuffled per dimension
//! (a Kensler permutation of `0..spp`); 1D draws take the scrambled van der Corput
//! sequence the same way. Because `spp` is a power of two (and, as in Mitsuba, a square),
//! the shuffled set of a pixel is the whole `(0, m, 2)`-net: every elementary interval of
//! area `1/spp` holds exactly one point, in every 2D draw; each 1D draw hits every one of
//! the `spp` strata once. No jitter: the 1D projections are exactly the stratum corners
//! plus the scramble.
//!
//! Where ptlab differs from Mitsuba, and why: Mitsuba derives its scramble and permutation
//! seeds from a per-wavefront seed and its dimension counter; here they are hashes of
//! `(pixel, seed)` and `(pixel, dimension, seed)`, so values depend only on `(pixel, index,
//! dimension, seed)`. Mitsuba rounds `spp` up to a power of four and warns; ptlab requires
//! one. Values are the top 24 bits of the 32-bit fixed-point result, so never 1.0.

use super::hash::{derive32, mix64, pixel_hash};
use super::stratified::permute;
use super::{SampleKey, Sampler, u32_to_unit_f32};
use crate::scene::SceneSamplerParams;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

/// The `ldsampler` sampler.
#[derive(Clone, Debug)]
pub struct LdSampler {
    spp: u32,
    seed: u64,
    key: u64,
}

/// `sobol_2(index, scramble)` of Mitsuba's `qmc.h`: the second Sobol dimension (generator
/// matrix with columns `v_k = v_{k−1} ^ (v_{k−1} >> 1)`, `v_0 = 2^31`), XOR-scrambled.
#[inline]
pub fn sobol_2(mut index: u32, mut scramble: u32) -> u32 {
    let mut v = 1u32 << 31;
    while index != 0 {
        if index & 1 != 0 {
            scramble ^= v;
        }
        index >>= 1;
        v ^= v >> 1;
    }
    scramble
}

/// `radical_inverse_2(index, scramble)`: van der Corput in base 2, XOR-scrambled.
#[inline]
pub fn radical_inverse_2(index: u32, scramble: u32) -> u32 {
    index.reverse_bits() ^ scramble
}

impl LdSampler {
    /// `spp` must be a power of four (a square power of two: 1, 4, 16, 64, …).
    pub fn new(spp: u64, seed: u64) -> crate::Result<Self> {
        if spp == 0
            || !spp.is_power_of_two()
            || !spp.trailing_zeros().is_multiple_of(2)
            || spp > 1 << 30
        {
            let mut lo = 1u64;
            while lo * 4 <= spp.max(1) {
                lo *= 4;
            }
            return Err(crate::Error::Invalid(format!(
                "sampler `ldsampler` needs spp to be a power of four (a square power of two, as \
                 Mitsuba's ldsampler); {spp} is not — use {lo} or {}",
                lo * 4
            )));
        }
        Ok(LdSampler {
            spp: spp as u32,
            seed,
            key: mix64(seed ^ 0x6c64_7361_6d70_6c65),
        })
    }
    pub fn describe(&self) -> String {
        format!("ldsampler(spp={}, seed={})", self.spp, self.seed)
    }
}

impl Sampler for LdSampler {
    fn name(&self) -> String {
        "ldsampler".into()
    }
    fn max_samples(&self) -> u64 {
        self.spp as u64
    }
    /// Every draw is the full net (its own shuffle), so there is no limit.
    fn max_dimensions(&self) -> u32 {
        u32::MAX
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        let pk = pixel_hash(key.pixel, self.key);
        let i = permute(key.index % self.spp, self.spp, derive32(pk, dim as u64));
        u32_to_unit_f32(radical_inverse_2(i, derive32(pk, 0x48bc_48eb << 32)))
    }
    #[inline]
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        let pk = pixel_hash(key.pixel, self.key);
        let i = permute(
            key.index % self.spp,
            self.spp,
            derive32(pk, dim as u64 | 1 << 40),
        );
        let scramble = mix64(pk ^ 0x98bc_51ab);
        [
            u32_to_unit_f32(radical_inverse_2(i, scramble as u32)),
            u32_to_unit_f32(sobol_2(i, (scramble >> 32) as u32)),
        ]
    }
}

// ---------------------------------------------------------------- parameters

/// `ldsampler.cpp`'s parameters: those of Mitsuba's `Sampler` base only (`sample_count`,
/// `seed`: [`super::base_params`]).
pub(crate) fn from_props(
    _: &mut Builder<'_>,
    p: &Props<'_>,
) -> crate::Result<(u32, SceneSamplerParams)> {
    super::base_params(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(px: [u32; 2], index: u32) -> SampleKey {
        SampleKey { pixel: px, index }
    }

    /// The (0, m, 2)-net property: for spp = 2^m, every elementary interval
    /// [a/2^k, (a+1)/2^k) × [b/2^(m−k), (b+1)/2^(m−k)) holds exactly one of a pixel's
    /// points, for every k, every 2D draw; 1D draws hit every stratum once.
    #[test]
    fn zero_two_net_property() {
        for spp in [4u32, 16, 64, 256] {
            let s = LdSampler::new(spp as u64, 7).unwrap();
            let m = spp.trailing_zeros();
            for px in [[0u32, 0], [3, 8]] {
                for dim in [0u32, 2, 13] {
                    let pts: Vec<[f32; 2]> =
                        (0..spp).map(|i| s.sample_2d(key(px, i), dim)).collect();
                    for k in 0..=m {
                        let (nx, ny) = (1usize << k, 1usize << (m - k));
                        let mut h = vec![0; spp as usize];
                        for [x, y] in &pts {
                            h[(x * nx as f32) as usize + nx * (y * ny as f32) as usize] += 1;
                        }
                        assert!(h.iter().all(|&c| c == 1), "spp {spp} k {k}: {h:?}");
                    }
                    let mut h = vec![0; spp as usize];
                    for i in 0..spp {
                        h[(s.sample_1d(key(px, i), dim) * spp as f32) as usize] += 1;
                    }
                    assert!(h.iter().all(|&c| c == 1));
                }
            }
        }
    }

    /// Mitsuba's qmc.h definitions on known values: the first points of the (0, 2)-sequence.
    #[test]
    fn sequence_values() {
        let vdc: Vec<u32> = (0..4).map(|i| radical_inverse_2(i, 0) >> 30).collect();
        assert_eq!(vdc, [0, 2, 1, 3]);
        let s2: Vec<u32> = (0..4).map(|i| sobol_2(i, 0) >> 30).collect();
        assert_eq!(s2, [0, 2, 3, 1]);
    }

    /// Pooled over pixels (one sample per pixel) values are uniform: χ², 64 bins, 63 dof,
    /// p = 0.001 critical value 103.4.
    #[test]
    fn uniform_chi_square() {
        let s = LdSampler::new(16, 2).unwrap();
        let mut bins = [[0u32; 64]; 3];
        for q in 0..4000u32 {
            let k = key([q % 59, q / 59], q % 16);
            let [x, y] = s.sample_2d(k, 4);
            bins[0][(x * 64.0) as usize] += 1;
            bins[1][(y * 64.0) as usize] += 1;
            bins[2][(s.sample_1d(k, 9) * 64.0) as usize] += 1;
        }
        for b in bins {
            let e = 4000.0 / 64.0;
            let chi2: f64 = b.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
            assert!(chi2 < 103.4, "chi2 {chi2}");
        }
    }

    #[test]
    fn sample_counts_must_fit() {
        let e = LdSampler::new(32, 0).unwrap_err().to_string();
        assert!(e.contains("use 16 or 64"), "{e}");
        assert!(LdSampler::new(8, 0).is_err());
        assert!(LdSampler::new(1, 0).is_ok());
    }
}
