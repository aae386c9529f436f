//! The `sobol_burley` crate (Vegdahl, after Burley 2020, "Practical Hash-based Owen
//! Scrambling", JCGT 9(4)): Owen-scrambled Sobol with a shuffled index, 256 Joe–Kuo
//! dimensions grouped in 4D sets, at most 2^16 samples, f32 output.
//!
//! Per-pixel decorrelation is the crate's own: its `seed` shuffles the index and keys the
//! scrambles, and we pass `hash(pixel, seed)`. Beyond dimension 256 we use Burley's padding
//! (Burley 2020 §5, also the crate's documentation): dimension `d` becomes dimension
//! `d mod 4` of a sequence seeded independently for its 4D set `d / 4`, so each padded 4D
//! set is still a stratified Owen-scrambled Sobol set, randomly associated with the others.
//! With [`Padding::Error`] such jobs are refused instead.

use super::hash::{derive32, pixel_hash};
use super::{Padding, SampleKey, Sampler, validate_with_padding};

/// Dimensions the crate structures.
pub const DIMENSIONS: u32 = sobol_burley::NUM_DIMENSIONS;
/// Samples per pixel the crate supports (larger indices panic in debug, are garbage in
/// release — so `validate` refuses them).
pub const MAX_SAMPLES: u64 = 1 << 16;

/// The `burley` sampler.
#[derive(Clone, Debug)]
pub struct Burley {
    seed: u64,
    key: u64,
    padding: Padding,
}

impl Burley {
    pub fn new(seed: u64, padding: Padding) -> Self {
        Burley {
            seed,
            key: super::hash::mix64(seed ^ 0x6275_726c_6579_5f5f),
            padding,
        }
    }
    pub fn describe(&self) -> String {
        format!(
            "burley(padding={}, seed={})",
            self.padding.as_str(),
            self.seed
        )
    }
    #[inline(always)]
    fn pixel_seed(&self, key: SampleKey) -> u64 {
        pixel_hash(key.pixel, self.key)
    }
    #[inline(always)]
    fn index(key: SampleKey) -> u32 {
        debug_assert!(
            (key.index as u64) < MAX_SAMPLES,
            "validate() bounds the index"
        );
        key.index & (MAX_SAMPLES as u32 - 1)
    }
}

impl Sampler for Burley {
    fn name(&self) -> String {
        "burley".into()
    }
    fn max_samples(&self) -> u64 {
        MAX_SAMPLES
    }
    fn max_dimensions(&self) -> u32 {
        DIMENSIONS
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        let ps = self.pixel_seed(key);
        let i = Self::index(key);
        if dim < DIMENSIONS {
            sobol_burley::sample(i, dim, ps as u32)
        } else {
            sobol_burley::sample(i, dim % 4, derive32(ps, (dim / 4) as u64))
        }
    }
    #[inline]
    fn sample_4d(&self, key: SampleKey, dim: u32) -> [f32; 4] {
        if dim.is_multiple_of(4) {
            let ps = self.pixel_seed(key);
            let i = Self::index(key);
            if dim < DIMENSIONS {
                sobol_burley::sample_4d(i, dim / 4, ps as u32)
            } else {
                sobol_burley::sample_4d(i, 0, derive32(ps, (dim / 4) as u64))
            }
        } else {
            std::array::from_fn(|k| self.sample_1d(key, dim + k as u32))
        }
    }
    fn validate(&self, spp: u64, dims: u32) -> crate::Result<()> {
        validate_with_padding(self, self.padding, spp, dims)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::sobol::sobol_u32;
    use sobol_burley::parts::sobol_rev;

    /// The crate's unscrambled core equals the project's own Sobol points for all 256
    /// dimensions (first 4096 points each; the crate uses 16 direction numbers, so that
    /// holds for every index below 2^16 — a sparse check covers the rest).
    #[test]
    fn core_equals_own_sobol() {
        for d in 0..DIMENSIONS {
            for i in (0u32..4096).chain((4096..1 << 16).step_by(997)) {
                let core = sobol_rev(i.reverse_bits(), d).reverse_bits();
                assert_eq!(core, sobol_u32(i, d as usize), "dim {d} index {i}");
            }
        }
    }

    /// Padding keeps 4D structure: a padded 4D set (crate dimensions 0–3 reseeded) has
    /// first 2^m points that are a (0,m,2)-net in its first two dimensions, like set 0;
    /// `sample_4d` equals four `sample_1d` everywhere.
    #[test]
    fn padded_sets_keep_structure() {
        let s = Burley::new(3, Padding::Independent);
        for dim in [8u32, 252, 1001] {
            let k = SampleKey {
                pixel: [5, 9],
                index: 77,
            };
            let q = s.sample_4d(k, dim);
            for (j, &v) in q.iter().enumerate() {
                assert_eq!(v, s.sample_1d(k, dim + j as u32));
            }
        }
        for dim in [0u32, 256, 1000, 4096] {
            let k = SampleKey {
                pixel: [5, 9],
                index: 77,
            };
            let q = s.sample_4d(k, dim);
            for (j, &v) in q.iter().enumerate() {
                assert_eq!(v, s.sample_1d(k, dim + j as u32));
            }
            let m = 8;
            let pts: Vec<[u32; 2]> = (0..1u32 << m)
                .map(|i| {
                    let k = SampleKey {
                        pixel: [5, 9],
                        index: i,
                    };
                    let [a, b, _, _] = s.sample_4d(k, dim);
                    [
                        (a as f64 * 4294967296.0) as u32,
                        (b as f64 * 4294967296.0) as u32,
                    ]
                })
                .collect();
            assert!(
                crate::sampler::sobol::tests::is_0_m_2_net(&pts, m),
                "dim {dim}"
            );
        }
    }

    /// validate: 2^16 samples is the hard limit; 256 dimensions unless padding.
    #[test]
    fn limits() {
        let s = Burley::new(0, Padding::Independent);
        assert!(s.validate(1 << 16, u32::MAX).is_ok());
        assert!(s.validate((1 << 16) + 1, 4).is_err());
        let strict = Burley::new(0, Padding::Error);
        assert!(strict.validate(64, 256).is_ok());
        assert!(strict.validate(64, 257).is_err());
    }
}
