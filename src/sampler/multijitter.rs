//! Correlated multi-jittered sampling (Kensler 2013, "Correlated multi-jittered sampling",
//! Pixar TM 13-01), as Mitsuba 3's `multijitter` sampler (`src/samplers/multijitter.cpp`).
//!
//! 1D draws are Mitsuba's: the `spp` samples of a pixel take the strata of `0..spp` in a
//! random (Kensler-permuted) order, jittered within each. 2D draws place the samples on an
//! `m × n` grid (`m · n = spp`) in the canonical multi-jittered arrangement — sample
//! `s = (x, y)` sits in cell `(x, y)` and in the sub-stratum `(permute(y), permute(x))` of
//! it — so the pair is stratified on the grid *and* each coordinate alone is stratified on
//! all `spp` strata (a Latin hypercube); the column and row permutations are shared
//! ("correlated"), which is Kensler's reduction of clumping. `jitter = false` puts every
//! point at its sub-stratum's centre, as Mitsuba's option does.
//!
//! Where ptlab differs from Mitsuba, and why: Mitsuba seeds one permutation per wavefront
//! and draws the jitter from the sampler's PCG32 stream, so a sample's values depend on the
//! order of `next_*` calls and on how the image was split; here the permutation seeds are
//! hashes of `(pixel, dimension, seed)` and the jitter a hash of `(pixel, index, dimension,
//! seed)`, so the values depend only on `(pixel, index, dimension, seed)` (ptlab's
//! determinism contract). Mitsuba rounds `spp` up to a grid product and warns; ptlab takes
//! any `spp`, factored exactly as `m · n` with `m` the largest divisor not above `√spp`.

use super::hash::{derive32, independent_bits, mix64, pixel_hash};
use super::stratified::{ONE_MINUS_EPSILON, permute};
use super::{SampleKey, Sampler};
use crate::scene::SceneSamplerParams;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

/// The `multijitter` sampler.
#[derive(Clone, Debug)]
pub struct Multijitter {
    spp: u32,
    /// Grid columns `m` and rows `n`, `m · n = spp`, `m ≤ n`.
    m: u32,
    n: u32,
    jitter: bool,
    seed: u64,
    key: u64,
}

/// `(stratum + u) / n` for 24 bits of jitter `u` (0.5 without jitter), below 1.
#[inline(always)]
fn unit(bits: u32, jitter: bool) -> f64 {
    if jitter {
        (bits >> 8) as f64 * (1.0 / (1u32 << 24) as f64)
    } else {
        0.5
    }
}

impl Multijitter {
    pub fn new(spp: u64, jitter: bool, seed: u64) -> crate::Result<Self> {
        if spp == 0 || spp > u32::MAX as u64 {
            return Err(crate::Error::Invalid(format!(
                "sampler `multijitter` needs 1 ≤ spp ≤ {}, got {spp}",
                u32::MAX
            )));
        }
        let spp = spp as u32;
        let m = (1..=(spp as f64).sqrt() as u32)
            .rev()
            .find(|d| spp.is_multiple_of(*d))
            .unwrap_or(1);
        Ok(Multijitter {
            spp,
            m,
            n: spp / m,
            jitter,
            seed,
            key: mix64(seed ^ 0x6d75_6c74_696a_6974),
        })
    }
    /// The 2D grid `(m, n)`.
    pub fn grid(&self) -> (u32, u32) {
        (self.m, self.n)
    }
    pub fn describe(&self) -> String {
        format!(
            "multijitter(spp={}, grid={}x{}, jitter={}, seed={})",
            self.spp, self.m, self.n, self.jitter, self.seed
        )
    }
}

impl Sampler for Multijitter {
    fn name(&self) -> String {
        "multijitter".into()
    }
    fn max_samples(&self) -> u64 {
        self.spp as u64
    }
    /// Every dimension is stratified (its own permutation), so there is no limit.
    fn max_dimensions(&self) -> u32 {
        u32::MAX
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        let pk = pixel_hash(key.pixel, self.key);
        let p = derive32(pk, dim as u64);
        let s = permute(key.index % self.spp, self.spp, p.wrapping_mul(0x45fb_e943));
        let j = unit(independent_bits(pk, key.index, dim), self.jitter);
        (((s as f64 + j) / self.spp as f64) as f32).min(ONE_MINUS_EPSILON)
    }
    #[inline]
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        let pk = pixel_hash(key.pixel, self.key);
        let p = derive32(pk, dim as u64 | 1 << 40);
        let s = permute(key.index % self.spp, self.spp, p.wrapping_mul(0x5163_3e2d));
        let (m, n) = (self.m, self.n);
        let (x, y) = (s % m, s / m);
        let sx = permute(x, m, p.wrapping_mul(0x68bc_21eb));
        let sy = permute(y, n, p.wrapping_mul(0x02e5_be93));
        let bits = mix64(pk ^ ((key.index as u64) << 32 | dim as u64) ^ 0x6d6a_3264);
        let (jx, jy) = (
            unit(bits as u32, self.jitter),
            unit((bits >> 32) as u32, self.jitter),
        );
        let u = (x as f64 + (sy as f64 + jx) / n as f64) / m as f64;
        let v = (y as f64 + (sx as f64 + jy) / m as f64) / n as f64;
        [
            (u as f32).min(ONE_MINUS_EPSILON),
            (v as f32).min(ONE_MINUS_EPSILON),
        ]
    }
}

// ---------------------------------------------------------------- parameters

/// `multijitter.cpp`'s parameters: `sample_count` and `seed` ([`super::base_params`]), `jitter`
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

    fn key(px: [u32; 2], index: u32) -> SampleKey {
        SampleKey { pixel: px, index }
    }

    /// Kensler's construction: in every 2D draw the spp samples of a pixel fill each cell of
    /// the m × n grid once and each coordinate alone fills each of the spp strata once
    /// (Latin hypercube); 1D draws fill the spp strata once. For square, oblong and prime
    /// sample counts, with and without jitter.
    #[test]
    fn grid_and_latin_hypercube() {
        for (spp, grid) in [(16u64, (4, 4)), (12, (3, 4)), (7, (1, 7)), (64, (8, 8))] {
            for jitter in [true, false] {
                let s = Multijitter::new(spp, jitter, 11).unwrap();
                assert_eq!(s.grid(), grid);
                let n = spp as usize;
                for px in [[0u32, 0], [5, 3]] {
                    for dim in [0u32, 2, 9] {
                        let (mut hx, mut hy, mut h1, mut cell) =
                            (vec![0; n], vec![0; n], vec![0; n], vec![0; n]);
                        for i in 0..spp as u32 {
                            let [u, v] = s.sample_2d(key(px, i), dim);
                            hx[(u * n as f32) as usize] += 1;
                            hy[(v * n as f32) as usize] += 1;
                            let (gx, gy) =
                                ((u * grid.0 as f32) as usize, (v * grid.1 as f32) as usize);
                            cell[gx + grid.0 as usize * gy] += 1;
                            h1[(s.sample_1d(key(px, i), dim) * n as f32) as usize] += 1;
                        }
                        for h in [&hx, &hy, &h1, &cell] {
                            assert!(h.iter().all(|&c| c == 1), "spp {spp} dim {dim}: {h:?}");
                        }
                    }
                }
            }
        }
    }

    /// Pooled over pixels (one sample per pixel, so the multinomial null applies) both
    /// coordinates are uniform: χ² over 64 bins, 63 dof, p = 0.001 critical value 103.4.
    #[test]
    fn uniform_chi_square() {
        let s = Multijitter::new(16, true, 5).unwrap();
        let mut bins = [[0u32; 64]; 3];
        let mut total = 0;
        for p in 0..4000u32 {
            let k = key([p % 67, p / 67], p % 16);
            let [x, y] = s.sample_2d(k, 4);
            bins[0][(x * 64.0) as usize] += 1;
            bins[1][(y * 64.0) as usize] += 1;
            bins[2][(s.sample_1d(k, 3) * 64.0) as usize] += 1;
            total += 1;
        }
        let e = total as f64 / 64.0;
        for b in bins {
            let chi2: f64 = b.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
            assert!(chi2 < 103.4, "chi2 {chi2}");
        }
    }

    /// Without jitter every coordinate is a sub-stratum centre; limits are enforced.
    #[test]
    fn no_jitter_and_limits() {
        let s = Multijitter::new(16, false, 0).unwrap();
        let [u, _] = s.sample_2d(key([1, 1], 3), 0);
        let f = u * 16.0 - 0.5;
        assert!((f - f.round()).abs() < 1e-4, "{u}");
        assert!(Multijitter::new(0, true, 0).is_err());
        assert!(s.validate(17, 8).is_err());
        assert!(s.validate(16, u32::MAX).is_ok());
    }
}
