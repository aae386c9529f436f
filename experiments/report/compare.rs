//! Sampler-against-baseline comparisons for the error experiments (`convergence`,
//! `property-a`): the MSE ratio at a common sample count and the difference of fitted
//! slopes, each with its 95 % interval over replicate seeds ([`crate::stats`]).
//!
//! The ratio is taken at the compared sampler's largest sample count. Mitsuba's
//! fixed-count samplers stop below `max_spp` and at counts that need not be powers of two
//! (orthogonal: 4, 9, 25, …); there the baseline's MSE is interpolated log-log between the
//! two powers of two that bracket the count, seed by seed (the baseline is a progressive
//! sampler whose every seed has every power of two, and its log MSE is linear in log spp
//! to within its noise).

use crate::common::read_rows;
use crate::stats::{Interval, diff_ci, ratio_ci};
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// (scene, sampler) → seed → spp → MSE, from an experiment's `<profile>.csv`.
pub struct Curves(BTreeMap<(String, String), BTreeMap<String, BTreeMap<u32, f64>>>);

/// One sampler against the baseline on one scene.
pub struct Comparison {
    /// The sample count the ratio is taken at.
    pub spp: u32,
    /// Geometric-mean MSE ratio sampler ÷ baseline, 95 % interval.
    pub ratio: Option<Interval>,
    /// Mean fitted slope sampler − baseline, 95 % interval.
    pub slope_diff: Option<Interval>,
    /// Replicates on each side.
    pub n: (usize, usize),
}

impl Curves {
    pub fn read(path: &Path) -> Result<Curves> {
        let mut m: BTreeMap<_, BTreeMap<String, BTreeMap<u32, f64>>> = BTreeMap::new();
        for r in read_rows(path)? {
            let spp: u32 = r["spp"]
                .parse()
                .with_context(|| format!("{}: spp `{}`", path.display(), r["spp"]))?;
            let mse: f64 = r["mse"].parse().unwrap_or(f64::NAN);
            m.entry((r["scene"].clone(), r["sampler"].clone()))
                .or_default()
                .entry(r["seed"].clone())
                .or_default()
                .insert(spp, mse);
        }
        // A seed with fewer levels than its sampler's others is a combo still being
        // rendered (or dropped by the next resume): leave it out.
        for seeds in m.values_mut() {
            let full = seeds.values().map(|c| c.len()).max().unwrap_or(0);
            seeds.retain(|_, c| c.len() == full);
        }
        Ok(Curves(m))
    }

    /// The largest sample count every seed of (scene, sampler) reached.
    pub fn largest_common(&self, scene: &str, sampler: &str) -> Option<u32> {
        let seeds = self.0.get(&(scene.to_string(), sampler.to_string()))?;
        seeds
            .values()
            .map(|c| c.keys().copied().max().unwrap_or(0))
            .min()
    }

    /// Per seed, the MSE of (scene, sampler) at `spp`: exact where measured, else
    /// interpolated log-log between the bracketing measured counts; `None` when some seed
    /// has no bracket.
    pub fn mse_at(&self, scene: &str, sampler: &str, spp: u32) -> Option<Vec<f64>> {
        let seeds = self.0.get(&(scene.to_string(), sampler.to_string()))?;
        seeds
            .values()
            .map(|c| {
                if let Some(&v) = c.get(&spp) {
                    return Some(v);
                }
                let (&a, &ya) = c.range(..spp).next_back()?;
                let (&b, &yb) = c.range(spp..).next()?;
                if ya <= 0.0 || yb <= 0.0 {
                    return None;
                }
                let t = (spp as f64 / a as f64).ln() / (b as f64 / a as f64).ln();
                Some((ya.ln() + t * (yb.ln() - ya.ln())).exp())
            })
            .collect()
    }

    /// Mean over seeds of MSE × spp at each sample count every seed reached. For an
    /// unbiased estimator of finite variance MSE = σ²/N, so the product is flat; it rises
    /// at low spp and then settles when rare high-contribution paths are missed by small
    /// sample counts (a heavy-tailed integrand), and keeps doubling per octave when a bias
    /// (or the reference's noise floor) dominates, since MSE → bias² + σ²/N.
    pub fn variance_per_sample(&self, scene: &str, sampler: &str) -> Vec<(u32, f64)> {
        let Some(seeds) = self.0.get(&(scene.to_string(), sampler.to_string())) else {
            return Vec::new();
        };
        let Some(first) = seeds.values().next() else {
            return Vec::new();
        };
        first
            .keys()
            .filter_map(|&spp| {
                let v: Vec<f64> = seeds
                    .values()
                    .filter_map(|c| c.get(&spp).copied())
                    .collect();
                (v.len() == seeds.len())
                    .then(|| spp as f64 * v.iter().sum::<f64>() / v.len() as f64)
                    .map(|m| (spp, m))
            })
            .collect()
    }

    /// `sampler` against `baseline` on `scene`; `slopes` are the rows of
    /// `<profile>_slopes.csv` (per-seed rows have a numeric `seed`).
    pub fn compare(
        &self,
        slopes: &[BTreeMap<String, String>],
        scene: &str,
        sampler: &str,
        baseline: &str,
    ) -> Option<Comparison> {
        let spp = self.largest_common(scene, sampler)?;
        let a = self.mse_at(scene, sampler, spp)?;
        let b = self.mse_at(scene, baseline, spp)?;
        let per_seed = |s: &str| -> Vec<f64> {
            slopes
                .iter()
                .filter(|r| r["scene"] == scene && r["sampler"] == s && r["seed"] != "mean")
                .filter_map(|r| r["slope"].parse().ok())
                .collect()
        };
        Some(Comparison {
            spp,
            ratio: ratio_ci(&a, &b),
            slope_diff: diff_ci(&per_seed(sampler), &per_seed(baseline)),
            n: (a.len(), b.len()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A baseline with MSE = 1/spp exactly is interpolated exactly at a non-power of two
    /// (log-log linear), and a sampler with MSE = 0.5/spp is found at ratio 0.5.
    #[test]
    fn interpolated_baseline_is_exact_on_a_power_law() {
        let mut m = BTreeMap::new();
        let mut base = BTreeMap::new();
        let mut samp = BTreeMap::new();
        for seed in ["0", "1", "2"] {
            let k: f64 = seed.parse::<f64>().unwrap() * 0.01 + 1.0;
            base.insert(
                seed.to_string(),
                (0..6)
                    .map(|i| (1u32 << i, k / (1u32 << i) as f64))
                    .collect(),
            );
            samp.insert(
                seed.to_string(),
                [4u32, 9, 25]
                    .iter()
                    .map(|&n| (n, 0.5 * k / n as f64))
                    .collect(),
            );
        }
        m.insert(("s".to_string(), "indep".to_string()), base);
        m.insert(("s".to_string(), "orth".to_string()), samp);
        let c = Curves(m);
        assert_eq!(c.largest_common("s", "orth"), Some(25));
        let b = c.mse_at("s", "indep", 25).unwrap();
        assert!((b[0] - 1.0 / 25.0).abs() < 1e-12, "{b:?}");
        let cmp = c.compare(&[], "s", "orth", "indep").unwrap();
        let r = cmp.ratio.unwrap();
        assert!((r.value - 0.5).abs() < 1e-9 && r.hi < 1.0, "{r:?}");
    }
}
