//! Jittered stratified sampling with per-dimension padding, as Mitsuba 3's `stratified`
//! sampler: every dimension (1D draw) or dimension pair (2D draw) of every pixel gets its
//! own random permutation of the strata, so the `spp` samples of a pixel are stratified in
//! each draw separately while different draws are randomly associated (the "padding" of
//! Kollig & Keller 2002, "Efficient multidimensional sampling"). 1D draws use `spp` strata,
//! 2D draws a `√spp × √spp` grid — so `spp` must be a perfect square: Mitsuba rounds it and
//! warns, we refuse it (a silently changed sample count would corrupt convergence plots).
//!
//! The permutation is Kensler's hash-based `permute` (Kensler 2013, "Correlated
//! multi-jittered sampling", Pixar TM 13-01), which Mitsuba's `permute_kensler` also uses:
//! a bijection of `0..n` for any `n`, evaluated per sample, no tables.
//!
//! `sample_2d(d)` is the 2D-jittered pair and is *not* `(sample_1d(d), sample_1d(d+1))`:
//! the kernel's fixed draw order decides which dimensions are drawn as pairs.

use super::hash::{derive32, independent_bits, mix64, pixel_hash};
use super::{SampleKey, Sampler};
use crate::scene::SceneSamplerParams;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

/// Kensler's permutation: element `i` of a random permutation of `0..n` selected by `seed`.
/// `n ≥ 1`, `i < n`.
#[inline]
pub fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    let p = seed;
    let mut w = n.wrapping_sub(1);
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    ((i as u64 + p as u64) % n as u64) as u32
}

/// The largest `f32` below 1.
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// `(stratum + u) / n` in `[0, 1)` for a 24-bit jitter `u`.
#[inline(always)]
fn jitter(stratum: u32, bits: u32, n: u32) -> f32 {
    let u = (bits >> 8) as f64 * (1.0 / (1u32 << 24) as f64);
    let v = ((stratum as f64 + u) / n as f64) as f32;
    v.min(ONE_MINUS_EPSILON)
}

/// The `stratified` sampler.
#[derive(Clone, Debug)]
pub struct Stratified {
    spp: u32,
    res: u32,
    seed: u64,
    key: u64,
    /// Mitsuba's `jitter` (default true): false puts every value at its stratum's centre.
    jitter: bool,
}

const TAG_2D: u64 = 1 << 40;
const TAG_JITTER: u32 = 0x4a49_5454;

impl Stratified {
    /// `spp` must be a perfect square (and ≥ 1).
    pub fn new(spp: u64, seed: u64) -> crate::Result<Self> {
        let res = (spp as f64).sqrt().round() as u64;
        if spp == 0 || res * res != spp || spp > u32::MAX as u64 {
            let lo = ((spp as f64).sqrt().floor() as u64).max(1);
            return Err(crate::Error::Invalid(format!(
                "sampler `stratified` needs a perfect-square spp (it draws 2D samples on a √spp × √spp grid); \
                 {spp} is not — use {} or {}",
                lo * lo,
                (lo + 1) * (lo + 1)
            )));
        }
        Ok(Stratified {
            spp: spp as u32,
            res: res as u32,
            seed,
            key: mix64(seed ^ 0x7374_7261_7469_6669),
            jitter: true,
        })
    }
    /// Mitsuba's `jitter` parameter.
    pub fn with_jitter(mut self, jitter: bool) -> Self {
        self.jitter = jitter;
        self
    }
    pub fn describe(&self) -> String {
        if self.jitter {
            format!("stratified(spp={}, seed={})", self.spp, self.seed)
        } else {
            format!(
                "stratified(spp={}, jitter=false, seed={})",
                self.spp, self.seed
            )
        }
    }
    /// 0.5 in the jitter's 24-bit fixed point when jitter is off.
    #[inline(always)]
    fn bits(&self, b: u32) -> u32 {
        if self.jitter { b } else { 1 << 31 }
    }
}

impl Sampler for Stratified {
    fn name(&self) -> String {
        "stratified".into()
    }
    fn max_samples(&self) -> u64 {
        self.spp as u64
    }
    /// Every dimension is stratified (independently permuted), so there is no limit.
    fn max_dimensions(&self) -> u32 {
        u32::MAX
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        let pk = pixel_hash(key.pixel, self.key);
        let s = permute(key.index % self.spp, self.spp, derive32(pk, dim as u64));
        jitter(
            s,
            self.bits(independent_bits(pk, key.index, dim ^ TAG_JITTER)),
            self.spp,
        )
    }
    #[inline]
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        let pk = pixel_hash(key.pixel, self.key);
        let s = permute(
            key.index % self.spp,
            self.spp,
            derive32(pk, dim as u64 | TAG_2D),
        );
        let j = mix64(pk ^ ((key.index as u64) << 32 | dim as u64) ^ 0x2d2d_2d2d);
        [
            jitter(s % self.res, self.bits(j as u32), self.res),
            jitter(s / self.res, self.bits((j >> 32) as u32), self.res),
        ]
    }
}

// ---------------------------------------------------------------- parameters

/// `stratified.cpp`'s parameters: `sample_count` and `seed` ([`super::base_params`]), `jitter`
/// (default true).
pub(crate) fn from_props(
    _: &mut Builder<'_>,
    p: &Props<'_>,
) -> crate::Result<(u32, SceneSamplerParams)> {
    let (spp, mut params) = super::base_params(p)?;
    params.jitter = Some(p.bool_or("jitter", true)?);
    Ok((spp, params))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kensler's permute is a bijection of 0..n for many n and seeds.
    #[test]
    fn permute_is_bijection() {
        for n in [1u32, 2, 3, 7, 16, 17, 100, 1000] {
            for seed in [0u32, 1, 0xdead_beef] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permute(i, n, seed);
                    assert!(p < n && !seen[p as usize]);
                    seen[p as usize] = true;
                }
            }
        }
    }

    /// Stratification: the spp samples of a pixel hit every 1D stratum and every 2D cell
    /// exactly once, in every dimension.
    #[test]
    fn strata_hit_once() {
        let s = Stratified::new(16, 3).unwrap();
        for px in [[0u32, 0], [7, 9]] {
            for dim in [0u32, 1, 5, 100] {
                let mut h1 = [0; 16];
                let mut h2 = [0; 16];
                for i in 0..16 {
                    let k = SampleKey {
                        pixel: px,
                        index: i,
                    };
                    h1[(s.sample_1d(k, dim) * 16.0) as usize] += 1;
                    let [x, y] = s.sample_2d(k, dim);
                    h2[(x * 4.0) as usize + 4 * (y * 4.0) as usize] += 1;
                }
                assert!(h1.iter().all(|&c| c == 1) && h2.iter().all(|&c| c == 1));
            }
        }
    }

    /// Uniformity: pooled over pixels, values are uniform (χ² over 64 bins, 63 dof,
    /// p = 0.001 critical value 103.4), in 1D and both coordinates of 2D draws.
    #[test]
    fn uniform_chi_square() {
        let s = Stratified::new(9, 42).unwrap();
        let mut bins = [[0u32; 64]; 3];
        let mut n = 0;
        for p in 0..3000u32 {
            for i in 0..9 {
                let k = SampleKey {
                    pixel: [p % 61, p / 61],
                    index: i,
                };
                // Stratified counts are *too* even within one pixel; bin one sample per
                // pixel so the χ² null distribution applies.
                if i == p % 9 {
                    let [x, y] = s.sample_2d(k, 4);
                    bins[0][(s.sample_1d(k, 3) * 64.0) as usize] += 1;
                    bins[1][(x * 64.0) as usize] += 1;
                    bins[2][(y * 64.0) as usize] += 1;
                    n += 1;
                }
            }
        }
        let e = n as f64 / 64.0;
        for b in bins {
            let chi2: f64 = b.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
            assert!(chi2 < 103.4, "chi2 {chi2}");
        }
    }

    /// Non-square spp is a clear error; indices ≥ spp fail validate.
    #[test]
    fn limits() {
        let e = Stratified::new(10, 0).unwrap_err().to_string();
        assert!(e.contains("use 9 or 16"), "{e}");
        assert!(Stratified::new(0, 0).is_err());
        let s = Stratified::new(64, 0).unwrap();
        assert!(s.validate(64, u32::MAX).is_ok());
        assert!(s.validate(65, 10).is_err());
    }
}
