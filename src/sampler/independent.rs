//! Independent uniform random numbers, counter-based: the value of `(pixel, index, dim)`
//! is a hash of that tuple and the seed, so no generator state is shared between threads
//! and any sample can be recomputed in isolation (Salmon et al. 2011, "Parallel random
//! numbers: as easy as 1, 2, 3"). The seed itself is expanded with `rand`'s `SmallRng`, so
//! nearby seeds give unrelated streams.

use super::hash::{mix64, pixel_hash};
use super::{SampleKey, Sampler, u32_to_unit_f32};
use crate::scene::SceneSamplerParams;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use rand::{RngExt, SeedableRng, rngs::SmallRng};

/// Mitsuba's `independent` sampler, reproducible per `(pixel, index, dim, seed)`.
#[derive(Clone, Debug)]
pub struct Independent {
    key: u64,
    seed: u64,
}

impl Independent {
    pub fn new(seed: u64) -> Self {
        let key = SmallRng::seed_from_u64(seed).random::<u64>();
        Independent { key, seed }
    }
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// The per-pixel half of the hash, shared by every dimension of a sample: batched
    /// draws (`sample_2d`, `sample_4d`) compute it once instead of per dimension, with the
    /// same values as `sample_1d`.
    #[inline]
    fn pixel_key(&self, key: SampleKey) -> u64 {
        pixel_hash(key.pixel, self.key)
    }
    #[inline]
    fn bits_with(h: u64, index: u32, dim: u32) -> u32 {
        let c =
            mix64(h ^ (((index as u64) << 32) | dim as u64).wrapping_mul(0xd6e8_feb8_6659_fd93));
        (c >> 32) as u32
    }
    #[inline]
    fn bits(&self, key: SampleKey, dim: u32) -> u32 {
        Self::bits_with(self.pixel_key(key), key.index, dim)
    }
}

impl Sampler for Independent {
    fn name(&self) -> String {
        "independent".into()
    }
    fn max_samples(&self) -> u64 {
        1 << 32
    }
    fn max_dimensions(&self) -> u32 {
        u32::MAX
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        u32_to_unit_f32(self.bits(key, dim))
    }
    #[inline]
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        let h = self.pixel_key(key);
        [0, 1].map(|k| u32_to_unit_f32(Self::bits_with(h, key.index, dim + k)))
    }
    #[inline]
    fn sample_4d(&self, key: SampleKey, dim: u32) -> [f32; 4] {
        let h = self.pixel_key(key);
        [0, 1, 2, 3].map(|k| u32_to_unit_f32(Self::bits_with(h, key.index, dim + k)))
    }
}

// ---------------------------------------------------------------- parameters

/// `independent.cpp`'s parameters: those of Mitsuba's `Sampler` base only (`sample_count`,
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

    /// Reproducibility: the same tuple gives the same value; different seeds differ.
    #[test]
    fn pure_function_of_tuple_and_seed() {
        let a = Independent::new(1);
        let b = Independent::new(1);
        let c = Independent::new(2);
        let k = SampleKey {
            pixel: [3, 4],
            index: 5,
        };
        assert_eq!(a.sample_1d(k, 7).to_bits(), b.sample_1d(k, 7).to_bits());
        assert_ne!(a.sample_1d(k, 7).to_bits(), c.sample_1d(k, 7).to_bits());
    }

    /// The batched draws are the 1D draws, bit for bit (the kernel mixes both, and images
    /// must not depend on which one a code path uses).
    #[test]
    fn batched_draws_equal_1d() {
        let s = Independent::new(9);
        for (px, index, dim) in [([0, 0], 0, 0), ([17, 3], 5, 4), ([255, 255], 1023, 60)] {
            let k = SampleKey { pixel: px, index };
            let one: Vec<u32> = (0..4).map(|d| s.sample_1d(k, dim + d).to_bits()).collect();
            let two = s.sample_2d(k, dim).map(f32::to_bits);
            let four = s.sample_4d(k, dim).map(f32::to_bits);
            assert_eq!(&one[..2], &two[..]);
            assert_eq!(&one[..], &four[..]);
        }
    }

    /// Uniformity: a χ² test over 64 bins of 64k values, each dimension of a few pixels
    /// (critical value for 63 dof at p = 0.001 is 103.4).
    #[test]
    fn uniform_chi_square() {
        let s = Independent::new(42);
        for dim in [0u32, 1, 17] {
            let mut bins = [0u32; 64];
            let n = 1 << 16;
            for i in 0..n {
                let k = SampleKey {
                    pixel: [i % 7, i / 7 % 5],
                    index: i,
                };
                let u = s.sample_1d(k, dim);
                assert!((0.0..1.0).contains(&u));
                bins[(u * 64.0) as usize] += 1;
            }
            let e = n as f64 / 64.0;
            let chi2: f64 = bins.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
            assert!(chi2 < 103.4, "dim {dim}: chi2 = {chi2}");
        }
    }
}
