//! Orthogonal array sampling (Jarosz, Enayet, Kensler, Kilpatrick, Sun 2019, "Orthogonal
//! array sampling for Monte Carlo rendering", EGSR), as Mitsuba 3's `orthogonal` sampler
//! (`src/samplers/orthogonal.cpp`): Bose's construction for strength 2, Bush's for higher
//! strengths, each with the correlated multi-jittered flavour.
//!
//! With `p` prime and strength `t`, the `spp = p^t` samples of a pixel are the rows of an
//! orthogonal array: every dimension alone is stratified on all `spp` strata (a Latin
//! hypercube: stratum `permute(a_ij)`, sub-stratum `permute(a_ik)`), and any `t` dimensions
//! whose array columns are distinct are jointly stratified on a `p^t` grid. Bose (t = 2):
//! row `i = (a0, a1)` in base p, column 0 is `a0`, 1 is `a1`, column `j ≥ 2` is
//! `a0 + (j − 1)·a1 mod p` (distinct for `j ≤ p`); Bush (t > 2): column `j` is the
//! polynomial with the base-p digits of `i` as coefficients evaluated at `j mod p`.
//! The sample index is permuted once per pixel (the same for all dimensions: the array's
//! rows stay rows), each column's strata and sub-strata by Kensler permutations keyed by
//! the dimension, as Mitsuba does.
//!
//! Where ptlab differs from Mitsuba, and why: the permutation seeds are hashes of
//! `(pixel, seed)` and the jitter of `(pixel, index, dimension, seed)` instead of Mitsuba's
//! per-wavefront seed and PCG32 stream, so values depend only on `(pixel, index,
//! dimension, seed)`; Mitsuba's dimension counter advances once per 1D value, ptlab's
//! `dim` is the kernel's fixed dimension (a 2D draw is dimensions `d, d+1`, as in Mitsuba's
//! `next_2d` = two `next_1d`). Mitsuba rounds `spp` up to the next prime square (for every
//! strength) and warns; ptlab requires `spp = p^strength` and says which counts fit. Bush's
//! polynomial is evaluated modulo p (Mitsuba evaluates it in wrapping 32-bit integers,
//! which differs only once `j^t` overflows).

use super::hash::{derive32, independent_bits, mix64, pixel_hash};
use super::stratified::{ONE_MINUS_EPSILON, permute};
use super::{SampleKey, Sampler};
use crate::scene::SceneSamplerParams;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

/// The `orthogonal` sampler.
#[derive(Clone, Debug)]
pub struct Orthogonal {
    spp: u32,
    /// The prime base `p` (grid resolution per dimension of the strength-t projections).
    p: u32,
    strength: u32,
    jitter: bool,
    seed: u64,
    key: u64,
}

fn is_prime(x: u32) -> bool {
    x >= 2
        && (2..)
            .take_while(|d| d * d <= x)
            .all(|d| !x.is_multiple_of(d))
}

impl Orthogonal {
    pub fn new(spp: u64, strength: u32, jitter: bool, seed: u64) -> crate::Result<Self> {
        if !(2..=8).contains(&strength) {
            return Err(crate::Error::Invalid(format!(
                "sampler `orthogonal`: strength must be 2 to 8, got {strength}"
            )));
        }
        let root = (spp as f64).powf(1.0 / strength as f64).round() as u64;
        let fits = root >= 2
            && root <= u32::MAX as u64
            && is_prime(root as u32)
            && root.checked_pow(strength) == Some(spp)
            && spp <= u32::MAX as u64;
        if !fits {
            let primes: Vec<String> = (2u64..)
                .filter(|&q| is_prime(q as u32))
                .map(|q| q.pow(strength))
                .take_while(|&n| n <= (spp.max(4) * 16).min(u32::MAX as u64))
                .map(|n| n.to_string())
                .collect();
            return Err(crate::Error::Invalid(format!(
                "sampler `orthogonal` with strength {strength} needs spp = p^{strength} for a prime p \
                 (an orthogonal array of that strength); {spp} is not — use one of {}",
                primes.join(", ")
            )));
        }
        Ok(Orthogonal {
            spp: spp as u32,
            p: root as u32,
            strength,
            jitter,
            seed,
            key: mix64(seed ^ 0x6f72_7468_6f67_6f6e),
        })
    }
    /// The prime base.
    pub fn base(&self) -> u32 {
        self.p
    }
    pub fn describe(&self) -> String {
        format!(
            "orthogonal(spp={}, strength={}, jitter={}, seed={})",
            self.spp, self.strength, self.jitter, self.seed
        )
    }

    /// The (stratum, sub-stratum) column values and the sub-stratum count of row `i`
    /// (already permuted) in dimension `j`.
    #[inline]
    fn columns(&self, i: u32, j: u32) -> (u32, u32, u32) {
        let p = self.p;
        if self.strength == 2 {
            // Bose.
            let (a0, a1) = (i / p, i % p);
            match j {
                0 => (a0, a1, p),
                1 => (a1, a0, p),
                _ => {
                    let k = if j % 2 == 1 { j - 1 } else { j + 1 };
                    let c = |m: u32| ((a0 as u64 + (m as u64 - 1) * a1 as u64) % p as u64) as u32;
                    (c(j), c(k), p)
                }
            }
        } else {
            // Bush: the base-p digits of i, evaluated as a polynomial at j (mod p).
            let x = (j % p) as u64;
            let (mut phi, mut rest, mut digits) = (0u64, i, [0u32; 8]);
            for d in digits.iter_mut().take(self.strength as usize) {
                *d = rest % p;
                rest /= p;
            }
            for &d in digits[..self.strength as usize].iter().rev() {
                phi = (phi * x + d as u64) % p as u64;
            }
            let stm = self.spp / p;
            (phi as u32, (i / p) % stm, stm)
        }
    }
}

impl Sampler for Orthogonal {
    fn name(&self) -> String {
        "orthogonal".into()
    }
    fn max_samples(&self) -> u64 {
        self.spp as u64
    }
    /// Every dimension is a Latin hypercube; joint strength-t stratification holds among
    /// dimensions with distinct array columns (documented above), so no hard limit.
    fn max_dimensions(&self) -> u32 {
        u32::MAX
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        let pk = pixel_hash(key.pixel, self.key);
        let seed = derive32(pk, 0);
        let i = permute(key.index % self.spp, self.spp, seed);
        let (a, b, sub) = self.columns(i, dim);
        let ks = derive32(pk, dim as u64 + 1);
        let stratum = permute(a, self.p, ks.wrapping_mul(0x5163_3e2d));
        let sub_stratum = permute(b, sub, ks.wrapping_mul(0x68bc_21eb));
        let j = if self.jitter {
            (independent_bits(pk, key.index, dim) >> 8) as f64 * (1.0 / (1u32 << 24) as f64)
        } else {
            0.5
        };
        let v = (stratum as f64 + (sub_stratum as f64 + j) / sub as f64) / self.p as f64;
        (v as f32).min(ONE_MINUS_EPSILON)
    }
}

// ---------------------------------------------------------------- parameters

/// `orthogonal.cpp`'s parameters: `sample_count` and `seed` ([`super::base_params`]),
/// `jitter` (default true), `strength` (default 2, 2 to 8).
pub(crate) fn from_props(
    _: &mut Builder<'_>,
    p: &Props<'_>,
) -> crate::Result<(u32, SceneSamplerParams)> {
    let (spp, mut params) = super::base_params(p)?;
    params.jitter = Some(p.bool_or("jitter", true)?);
    let s = p.int_or("strength", 2)?;
    if !(2..=8).contains(&s) {
        return Err(p.err(format!("strength = {s} is out of range (expected 2 to 8)")));
    }
    params.strength = Some(s as u32);
    Ok((spp, params))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(px: [u32; 2], index: u32) -> SampleKey {
        SampleKey { pixel: px, index }
    }

    /// Strength 2 (Bose, spp = p²): every dimension is a Latin hypercube on p² strata and
    /// every pair of the first p + 1 dimensions is stratified on the p × p grid.
    #[test]
    fn bose_strength_two() {
        for p in [2u32, 3, 5, 7] {
            let spp = p * p;
            let s = Orthogonal::new(spp as u64, 2, true, 3).unwrap();
            for px in [[0u32, 0], [4, 9]] {
                let v: Vec<Vec<f32>> = (0..=p)
                    .map(|d| (0..spp).map(|i| s.sample_1d(key(px, i), d)).collect())
                    .collect();
                for col in &v {
                    let mut h = vec![0; spp as usize];
                    col.iter().for_each(|x| h[(x * spp as f32) as usize] += 1);
                    assert!(h.iter().all(|&c| c == 1), "p {p}: {h:?}");
                }
                for a in 0..v.len() {
                    for b in a + 1..v.len() {
                        let mut h = vec![0; spp as usize];
                        for (va, vb) in v[a].iter().zip(&v[b]) {
                            let (x, y) = ((va * p as f32) as usize, (vb * p as f32) as usize);
                            h[x + p as usize * y] += 1;
                        }
                        assert!(h.iter().all(|&c| c == 1), "p {p} dims {a},{b}: {h:?}");
                    }
                }
            }
        }
    }

    /// Strength 3 (Bush, spp = p³): Latin hypercubes, and any 3 of the first p dimensions
    /// are stratified on the p × p × p grid.
    #[test]
    fn bush_strength_three() {
        let p = 3u32;
        let spp = 27;
        let s = Orthogonal::new(spp as u64, 3, false, 9).unwrap();
        let v: Vec<Vec<f32>> = (0..p)
            .map(|d| (0..spp).map(|i| s.sample_1d(key([2, 2], i), d)).collect())
            .collect();
        for col in &v {
            let mut h = [0; 27];
            col.iter().for_each(|x| h[(x * 27.0) as usize] += 1);
            assert!(h.iter().all(|&c| c == 1), "{h:?}");
        }
        let mut h = [0; 27];
        for ((x, y), z) in v[0].iter().zip(&v[1]).zip(&v[2]) {
            let c = |t: f32| (t * 3.0) as usize;
            h[c(*x) + 3 * c(*y) + 9 * c(*z)] += 1;
        }
        assert!(h.iter().all(|&c| c == 1), "{h:?}");
    }

    /// Pooled over pixels (one sample per pixel) values are uniform: χ², 64 bins, 63 dof,
    /// p = 0.001 critical value 103.4.
    #[test]
    fn uniform_chi_square() {
        let s = Orthogonal::new(25, 2, true, 1).unwrap();
        for dim in [0u32, 1, 6] {
            let mut b = [0u32; 64];
            for q in 0..4000u32 {
                b[(s.sample_1d(key([q % 71, q / 71], q % 25), dim) * 64.0) as usize] += 1;
            }
            let e = 4000.0 / 64.0;
            let chi2: f64 = b.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
            assert!(chi2 < 103.4, "dim {dim} chi2 {chi2}");
        }
    }

    #[test]
    fn sample_counts_must_fit() {
        let e = Orthogonal::new(16, 2, true, 0).unwrap_err().to_string();
        assert!(e.contains("4, 9, 25, 49"), "{e}");
        assert!(Orthogonal::new(27, 3, true, 0).is_ok());
        assert!(Orthogonal::new(25, 1, true, 0).is_err());
        assert_eq!(Orthogonal::new(49, 2, true, 0).unwrap().base(), 7);
    }
}
