//! Randomised Halton sequence (Halton 1960), pbrt-v4 style: dimension `j` is the radical
//! inverse of the sample index in the `j`-th prime base, randomised by
//!
//! * `permute-digits` — a random permutation of the digits per digit position and dimension
//!   (Faure 1992; pbrt-v4's `DigitPermutation`, here evaluated per sample with Kensler's
//!   `permute` instead of a table), or
//! * `owen` — nested uniform scrambling in base `b` (Owen 1995; pbrt-v4's
//!   `OwenScrambledRadicalInverse`): the permutation of each digit is keyed by the digits
//!   above it, or
//! * `none` — the plain sequence.
//!
//! The first `b_1^{k_1} · b_2^{k_2}` points of dimensions (1,2) stratify the unit square into
//! `b_1^{-k_1} × b_2^{-k_2}` cells, under every randomisation (tested).
//!
//! Per-pixel decorrelation: the randomisation is keyed by `hash(pixel, seed)`. (pbrt-v4
//! instead maps pixels onto Halton indices so that dimensions 1–2 cover the film; that
//! needs the resolution and couples film position to the sequence, which this test bed keeps
//! separate.) Dimensions beyond the 1000 prime bases are padded with independent values
//! (or refused, with padding `error`).

use super::hash::{derive32, independent_bits, mix64, pixel_hash};
use super::stratified::{ONE_MINUS_EPSILON, permute};
use super::{Padding, SampleKey, Sampler, validate_with_padding};

/// Number of prime bases (pbrt-v4's `PrimeTableSize`).
pub const DIMENSIONS: usize = 1000;

const fn first_primes() -> [u32; DIMENSIONS] {
    let mut p = [0u32; DIMENSIONS];
    let mut n = 0;
    let mut c = 2u32;
    while n < DIMENSIONS {
        let mut k = 0;
        let mut prime = true;
        while k < n && p[k] * p[k] <= c {
            if c.is_multiple_of(p[k]) {
                prime = false;
                break;
            }
            k += 1;
        }
        if prime {
            p[n] = c;
            n += 1;
        }
        c += 1;
    }
    p
}

/// The first 1000 primes (2 … 7919).
pub static PRIMES: [u32; DIMENSIONS] = first_primes();

/// Halton randomisations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HaltonRandomize {
    None,
    PermuteDigits,
    Owen,
}

impl HaltonRandomize {
    pub fn as_str(self) -> &'static str {
        match self {
            HaltonRandomize::None => "none",
            HaltonRandomize::PermuteDigits => "permute-digits",
            HaltonRandomize::Owen => "owen",
        }
    }
}

impl std::str::FromStr for HaltonRandomize {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "none" => Ok(HaltonRandomize::None),
            "permute-digits" => Ok(HaltonRandomize::PermuteDigits),
            "owen" => Ok(HaltonRandomize::Owen),
            _ => Err(crate::Error::Invalid(format!(
                "unknown Halton randomisation `{s}`; expected none, permute-digits or owen"
            ))),
        }
    }
}

/// The radical inverse of `a` in `base`, randomised by `r` with key `key`. Digits are
/// produced until they fall below f32 precision (and `a` is exhausted), as pbrt does.
pub fn radical_inverse(base: u32, mut a: u32, r: HaltonRandomize, key: u32) -> f32 {
    let inv = 1.0 / base as f64;
    let mut scale = 1.0f64;
    let mut value = 0.0f64;
    let mut prefix = 0u64; // the permuted digits so far, most significant first
    let mut k = 0u64;
    let precise = 1.0 / (1u64 << 26) as f64;
    while a != 0 || (r != HaltonRandomize::None && scale > precise) {
        let next = a / base;
        let mut digit = a - next * base;
        digit = match r {
            HaltonRandomize::None => digit,
            HaltonRandomize::PermuteDigits => permute(digit, base, derive32(key as u64, k)),
            HaltonRandomize::Owen => {
                let h =
                    (mix64(((key as u64) << 32 | k) ^ prefix.wrapping_mul(0x9e37_79b9_7f4a_7c15))
                        >> 32) as u32;
                permute(digit, base, h)
            }
        };
        prefix = prefix.wrapping_mul(base as u64).wrapping_add(digit as u64);
        scale *= inv;
        value += digit as f64 * scale;
        a = next;
        k += 1;
    }
    (value as f32).min(ONE_MINUS_EPSILON)
}

/// The `halton` sampler.
#[derive(Clone, Debug)]
pub struct Halton {
    randomize: HaltonRandomize,
    padding: Padding,
    seed: u64,
    key: u64,
}

impl Halton {
    pub fn new(randomize: HaltonRandomize, padding: Padding, seed: u64) -> Self {
        Halton {
            randomize,
            padding,
            seed,
            key: mix64(seed ^ 0x6861_6c74_6f6e_5f5f),
        }
    }
    pub fn describe(&self) -> String {
        format!(
            "halton(randomize={}, padding={}, seed={})",
            self.randomize.as_str(),
            self.padding.as_str(),
            self.seed
        )
    }
}

impl Sampler for Halton {
    fn name(&self) -> String {
        "halton".into()
    }
    fn max_samples(&self) -> u64 {
        1 << 32
    }
    fn max_dimensions(&self) -> u32 {
        DIMENSIONS as u32
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        let pk = pixel_hash(key.pixel, self.key);
        match PRIMES.get(dim as usize) {
            Some(&b) => radical_inverse(b, key.index, self.randomize, derive32(pk, dim as u64)),
            None => super::u32_to_unit_f32(independent_bits(pk ^ 0x50, key.index, dim)),
        }
    }
    fn validate(&self, spp: u64, dims: u32) -> crate::Result<()> {
        validate_with_padding(self, self.padding, spp, dims)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain sequence: known radical inverses in bases 2 and 3; the prime table.
    #[test]
    fn known_values() {
        let h = Halton::new(HaltonRandomize::None, Padding::Error, 0);
        let k = |i| SampleKey {
            pixel: [0, 0],
            index: i,
        };
        let b2: Vec<f32> = (0..4).map(|i| h.sample_1d(k(i), 0)).collect();
        assert_eq!(b2, [0.0, 0.5, 0.25, 0.75]);
        assert!((h.sample_1d(k(4), 1) - 4.0 / 9.0).abs() < 1e-7);
        assert_eq!(PRIMES[999], 7919);
        assert_eq!(&PRIMES[..5], &[2, 3, 5, 7, 11]);
    }

    /// Halton stratification survives every randomisation: the first 2^3·3^2 = 72 points put
    /// one point in each 1/8 × 1/9 cell of dimensions (1,2).
    #[test]
    fn stratifies_under_randomisations() {
        for r in [
            HaltonRandomize::None,
            HaltonRandomize::PermuteDigits,
            HaltonRandomize::Owen,
        ] {
            let h = Halton::new(r, Padding::Independent, 9);
            let mut c = [0u8; 72];
            for i in 0..72 {
                let k = SampleKey {
                    pixel: [3, 4],
                    index: i,
                };
                let (x, y) = (h.sample_1d(k, 0), h.sample_1d(k, 1));
                c[(x * 8.0) as usize * 9 + (y * 9.0) as usize] += 1;
            }
            assert!(c.iter().all(|&n| n == 1), "{r:?}");
        }
    }

    /// Owen-scrambled and digit-permuted Halton is uniform over pixels (KS, p = 0.01) and in
    /// [0, 1).
    #[test]
    fn randomised_is_uniform() {
        for r in [HaltonRandomize::PermuteDigits, HaltonRandomize::Owen] {
            let h = Halton::new(r, Padding::Independent, 1);
            for dim in [0u32, 1, 5, 500, 999] {
                let u: Vec<f64> = (0..3000)
                    .map(|p| {
                        h.sample_1d(
                            SampleKey {
                                pixel: [p % 50, p / 50],
                                index: 3,
                            },
                            dim,
                        ) as f64
                    })
                    .collect();
                assert!(u.iter().all(|&x| (0.0..1.0).contains(&x)));
                let d = crate::sampler::sobol::tests::ks(u);
                assert!(d < 1.63 / 3000f64.sqrt(), "{r:?} dim {dim}: D = {d}");
            }
        }
        let h = Halton::new(HaltonRandomize::Owen, Padding::Error, 1);
        assert!(h.validate(1 << 20, 1000).is_ok());
        assert!(h.validate(1 << 20, 1001).is_err());
    }
}
