//! Sampling distributions for emitters: a discrete (piecewise-constant 1D) distribution
//! given by a normalised CDF, and a 2D piecewise-**bilinear** distribution on `[0, 1]²`.
//!
//! The bilinear one reproduces the *density* of Mitsuba's `Hierarchical2D` warp used by
//! `envmap` (a function on `[0,1]²` that bilinearly interpolates the input grid, with the
//! grid's vertices on the domain's corners and edges), so that MIS weights and variance
//! match Mitsuba's; the mapping from the unit square is the marginal–conditional inversion
//! of Mitsuba's `Marginal2D` (continuous variant) rather than Hierarchical2D's MIP-map
//! descent, so individual samples differ while the density is the same.

use serde::{Deserialize, Serialize};

/// Samples an index from a normalised cumulative distribution (`cdf.last() == 1`) and
/// returns it with the re-used uniform variate (Mitsuba's
/// `DiscreteDistribution::sample_reuse`): the first `i` with `u < cdf[i]`, then
/// `(u − cdf[i−1]) / (cdf[i] − cdf[i−1])`.
#[inline]
pub fn sample_cdf_reuse(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len();
    let i = cdf.partition_point(|&c| c <= u).min(n - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let width = cdf[i] - lo;
    let r = if width > 0.0 { (u - lo) / width } else { 0.0 };
    (i, r.clamp(0.0, 1.0 - f32::EPSILON / 2.0))
}

/// Piecewise-bilinear density on `[0, 1]²` through `nx × ny` non-negative vertex values.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bilinear2D {
    nx: usize,
    ny: usize,
    /// Vertex values, row-major (`v` rows of `nx` values).
    f: Vec<f32>,
    /// Per row, the running integral of the row's piecewise-linear function at each vertex
    /// (`nx` entries per row, first 0), in units where a cell is `1/(nx−1)` wide.
    row_cdf: Vec<f32>,
    /// Running integral over v of the row totals (`ny` entries, first 0).
    marg_cdf: Vec<f32>,
    /// Integral of the bilinear function over `[0, 1]²` (zero: nothing to sample).
    norm: f32,
}

/// Solves `a t² / 2 + b t = r` for `t ∈ [0, 1]` where `a` is the slope and `b` the start
/// value of a non-negative linear density on the unit interval and `r` its partial
/// integral (numerically stable root).
#[inline]
fn invert_linear(f0: f32, f1: f32, r: f32) -> f32 {
    let a = f1 - f0;
    let disc = (f0 * f0 + 2.0 * a * r).max(0.0);
    let denom = f0 + disc.sqrt();
    let t = if denom > 0.0 { 2.0 * r / denom } else { 0.0 };
    t.clamp(0.0, 1.0)
}

impl Bilinear2D {
    /// Builds from `nx × ny` (both ≥ 2) non-negative vertex values, row-major.
    pub fn new(nx: usize, ny: usize, f: Vec<f32>) -> Bilinear2D {
        assert!(
            nx >= 2 && ny >= 2 && f.len() == nx * ny,
            "Bilinear2D needs a grid of at least 2×2"
        );
        let du = 1.0 / (nx - 1) as f64;
        let dv = 1.0 / (ny - 1) as f64;
        let mut row_cdf = vec![0.0f32; nx * ny];
        let mut totals = vec![0.0f64; ny];
        for y in 0..ny {
            let mut acc = 0.0f64;
            for x in 0..nx - 1 {
                acc += 0.5 * (f[y * nx + x] as f64 + f[y * nx + x + 1] as f64) * du;
                row_cdf[y * nx + x + 1] = acc as f32;
            }
            totals[y] = acc;
        }
        let mut marg_cdf = vec![0.0f32; ny];
        let mut acc = 0.0f64;
        for y in 0..ny - 1 {
            acc += 0.5 * (totals[y] + totals[y + 1]) * dv;
            marg_cdf[y + 1] = acc as f32;
        }
        Bilinear2D {
            nx,
            ny,
            f,
            row_cdf,
            marg_cdf,
            norm: acc as f32,
        }
    }

    #[inline]
    fn row_total(&self, y: usize) -> f32 {
        self.row_cdf[y * self.nx + self.nx - 1]
    }

    /// Normalised density at `p ∈ [0, 1]²`.
    #[inline]
    pub fn eval(&self, p: [f32; 2]) -> f32 {
        if self.norm.is_nan() || self.norm <= 0.0 {
            return 0.0;
        }
        let cx = (self.nx - 1) as f32;
        let cy = (self.ny - 1) as f32;
        let x = (p[0].clamp(0.0, 1.0) * cx).min(cx);
        let y = (p[1].clamp(0.0, 1.0) * cy).min(cy);
        let ix = (x as usize).min(self.nx - 2);
        let iy = (y as usize).min(self.ny - 2);
        let (tx, ty) = (x - ix as f32, y - iy as f32);
        let at = |i: usize, j: usize| self.f[j * self.nx + i];
        let v0 = at(ix, iy) * (1.0 - tx) + at(ix + 1, iy) * tx;
        let v1 = at(ix, iy + 1) * (1.0 - tx) + at(ix + 1, iy + 1) * tx;
        (v0 * (1.0 - ty) + v1 * ty) / self.norm
    }

    /// Maps a uniform `u ∈ [0,1)²` to a point with density [`Self::eval`]; returns the point
    /// and its density, or `None` for an all-zero function.
    pub fn sample(&self, u: [f32; 2]) -> Option<([f32; 2], f32)> {
        if self.norm.is_nan() || self.norm <= 0.0 {
            return None;
        }
        let du = 1.0 / (self.nx - 1) as f32;
        let dv = 1.0 / (self.ny - 1) as f32;
        // Marginal in v: piecewise linear through the row totals.
        let target = u[1] * self.norm;
        let j = (self.marg_cdf.partition_point(|&c| c <= target).max(1) - 1).min(self.ny - 2);
        let (r0, r1) = (self.row_total(j), self.row_total(j + 1));
        let t = invert_linear(r0, r1, (target - self.marg_cdf[j]) / dv);
        // Conditional in u: the row functions blended linearly with weight t.
        let blend = |x: usize| {
            let c0 = self.row_cdf[j * self.nx + x];
            let c1 = self.row_cdf[(j + 1) * self.nx + x];
            c0 + (c1 - c0) * t
        };
        let total = blend(self.nx - 1);
        let target = u[0] * total;
        // First vertex whose blended cdf exceeds the target (binary search, no allocation).
        let (mut lo, mut hi) = (0usize, self.nx - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if blend(mid) <= target {
                lo = mid + 1
            } else {
                hi = mid
            }
        }
        let i = (lo.max(1) - 1).min(self.nx - 2);
        let at = |x: usize, y: usize| self.f[y * self.nx + x];
        let h0 = at(i, j) + (at(i, j + 1) - at(i, j)) * t;
        let h1 = at(i + 1, j) + (at(i + 1, j + 1) - at(i + 1, j)) * t;
        let s = invert_linear(h0, h1, (target - blend(i)) / du);
        let p = [
            ((i as f32 + s) * du).min(1.0),
            ((j as f32 + t) * dv).min(1.0),
        ];
        let pdf = self.eval(p);
        if pdf > 0.0 { Some((p, pdf)) } else { None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdf_reuse_picks_intervals_and_rescales() {
        let cdf = [0.25, 0.25, 1.0];
        assert_eq!(sample_cdf_reuse(&cdf, 0.0), (0, 0.0));
        let (i, r) = sample_cdf_reuse(&cdf, 0.125);
        assert_eq!(i, 0);
        assert!((r - 0.5).abs() < 1e-6);
        // The empty middle interval is never chosen.
        let (i, r) = sample_cdf_reuse(&cdf, 0.25);
        assert_eq!(i, 2);
        assert!(r.abs() < 1e-6);
        assert_eq!(sample_cdf_reuse(&cdf, 0.999_999).0, 2);
    }

    /// The density integrates to one, and the sampler's CDF matches the integral of the
    /// density (checked by the mass below v = ½ and left of u = ½ over a grid of samples).
    #[test]
    fn bilinear_density_is_normalised_and_sampled() {
        let f = vec![0.0, 1.0, 4.0, 2.0, 0.5, 3.0, 1.0, 0.0, 2.0];
        let d = Bilinear2D::new(3, 3, f);
        let n = 400;
        let mut integral = 0.0f64;
        for a in 0..n {
            for b in 0..n {
                let p = [(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32];
                integral += d.eval(p) as f64;
            }
        }
        integral /= (n * n) as f64;
        assert!((integral - 1.0).abs() < 1e-3, "{integral}");
        let mut inside = 0usize;
        for a in 0..n {
            for b in 0..n {
                let u = [(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32];
                let (p, pdf) = d.sample(u).unwrap();
                assert!((pdf - d.eval(p)).abs() <= 1e-6 * pdf.max(1.0));
                if p[0] < 0.5 && p[1] < 0.5 {
                    inside += 1;
                }
            }
        }
        // Mass of the lower-left quarter by quadrature.
        let mut q = 0.0f64;
        for a in 0..n / 2 {
            for b in 0..n / 2 {
                q += d.eval([(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32]) as f64;
            }
        }
        q /= (n * n) as f64;
        let frac = inside as f64 / (n * n) as f64;
        assert!((frac - q).abs() < 5e-3, "sampled {frac} vs integrated {q}");
    }
}
