//! The report's comparison statistics: every "A beats B" it states comes with an interval,
//! and a difference whose interval contains "no difference" is reported as within the
//! noise instead of as a winner.
//!
//! * Error ratios (sampler A's MSE over sampler B's) are ratios of **geometric means over
//!   replicates**: the difference of the mean log-MSEs with a Welch t-interval (unequal
//!   variances, Welch–Satterthwaite degrees of freedom), exponentiated. Log-MSE is close to
//!   normal across independent seeds, while a ratio of arithmetic means has no simple
//!   interval.
//! * Slope differences: Welch t-interval of the per-replicate fitted slopes.
//! * Medians of frame latencies: the distribution-free order-statistic interval (the ranks
//!   `⌊n/2 − 1.96·√n/2⌋` and `⌈1 + n/2 + 1.96·√n/2⌉`, the normal approximation of the
//!   binomial).
//! * Timings with few repeats (scaling, peers, rays): min–max over repeats or runs; two
//!   quantities differ when their ranges do not overlap.

use crate::common::t975;

/// A point estimate with a 95 % interval (or a min–max range, as the caller says).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    /// Whether `x` lies inside `[lo, hi]`.
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// Whether two intervals share a point.
    pub fn overlaps(&self, o: &Interval) -> bool {
        self.lo <= o.hi && o.lo <= self.hi
    }

    /// `value [lo, hi]` with `digits` significant digits.
    pub fn show(&self, digits: usize) -> String {
        format!(
            "{} [{}, {}]",
            crate::num(Some(self.value), digits),
            crate::num(Some(self.lo), digits),
            crate::num(Some(self.hi), digits)
        )
    }
}

fn mean_var(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, var)
}

/// Welch's t-interval of `mean(a) − mean(b)`; `None` with fewer than two values on a side
/// or a non-finite value.
pub fn diff_ci(a: &[f64], b: &[f64]) -> Option<Interval> {
    if a.len() < 2 || b.len() < 2 || a.iter().chain(b).any(|x| !x.is_finite()) {
        return None;
    }
    let (ma, va) = mean_var(a);
    let (mb, vb) = mean_var(b);
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let se2 = va / na + vb / nb;
    let d = ma - mb;
    if se2 == 0.0 {
        return Some(Interval {
            value: d,
            lo: d,
            hi: d,
        });
    }
    // Welch–Satterthwaite degrees of freedom, rounded down (conservative).
    let df = se2 * se2 / ((va / na).powi(2) / (na - 1.0) + (vb / nb).powi(2) / (nb - 1.0));
    let h = t975((df.floor() as usize).max(1)) * se2.sqrt();
    Some(Interval {
        value: d,
        lo: d - h,
        hi: d + h,
    })
}

/// Ratio of the geometric means of `a` and `b` (positive values, e.g. MSE per replicate)
/// with the 95 % interval of [`diff_ci`] on their logs.
pub fn ratio_ci(a: &[f64], b: &[f64]) -> Option<Interval> {
    if a.iter().chain(b).any(|&x| x.is_nan() || x <= 0.0) {
        return None;
    }
    let la: Vec<f64> = a.iter().map(|x| x.ln()).collect();
    let lb: Vec<f64> = b.iter().map(|x| x.ln()).collect();
    let d = diff_ci(&la, &lb)?;
    Some(Interval {
        value: d.value.exp(),
        lo: d.lo.exp(),
        hi: d.hi.exp(),
    })
}

/// Median of `v` with its distribution-free 95 % interval (order statistics); the
/// interval is the sample range when `v` is too short for one.
pub fn median_ci(v: &[f64]) -> Option<Interval> {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    let h = 1.96 * (n as f64).sqrt() / 2.0;
    let lo = ((n as f64 / 2.0 - h).floor().max(1.0) as usize).min(n) - 1;
    let hi = ((1.0 + n as f64 / 2.0 + h).ceil() as usize).clamp(1, n) - 1;
    Some(Interval {
        value: med,
        lo: v[lo],
        hi: v[hi],
    })
}

/// The words for a ratio's interval against 1: `lower`/`higher` only when the interval
/// excludes 1.
pub fn ratio_verdict(i: &Interval, lower: &str, higher: &str) -> String {
    if i.hi < 1.0 {
        lower.to_string()
    } else if i.lo > 1.0 {
        higher.to_string()
    } else {
        "within the noise (the interval contains 1)".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Identical samples give ratio 1 inside its interval; a 4× shift with small spread
    /// gives an interval around 4 that excludes 1.
    #[test]
    fn ratio_interval_covers_the_truth_and_separates_real_differences() {
        let a = [1.0, 1.1, 0.9, 1.05, 0.95];
        let r = ratio_ci(&a, &a).unwrap();
        assert!((r.value - 1.0).abs() < 1e-12 && r.contains(1.0));
        let b: Vec<f64> = a.iter().map(|x| 4.0 * x).collect();
        let r = ratio_ci(&b, &a).unwrap();
        assert!((r.value - 4.0).abs() < 1e-9 && r.lo > 1.0 && r.contains(4.0));
        assert_eq!(ratio_verdict(&r, "lower", "higher"), "higher");
    }

    /// Welch's interval for two samples of means 0 and 1 (sd 1, n 5 each): half-width
    /// t·√(2/5) with the Welch df = 8 → t = 2.306.
    #[test]
    fn welch_interval_matches_the_textbook_value() {
        let a = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let b: Vec<f64> = a.iter().map(|x| x + 1.0).collect();
        let d = diff_ci(&b, &a).unwrap();
        let sd2 = a.iter().map(|x| x * x).sum::<f64>() / 4.0;
        let h = 2.306 * (2.0 * sd2 / 5.0_f64).sqrt();
        assert!((d.value - 1.0).abs() < 1e-12);
        assert!((d.hi - d.value - h).abs() < 1e-9, "{d:?} vs {h}");
    }

    /// The median interval of 1…100 brackets 50.5 with ranks 40 and 61 (⌊50 − 9.8⌋,
    /// ⌈51 + 9.8⌉).
    #[test]
    fn median_interval_uses_the_order_statistics() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let m = median_ci(&v).unwrap();
        assert_eq!(m.value, 50.5);
        assert_eq!((m.lo, m.hi), (40.0, 61.0));
    }
}
