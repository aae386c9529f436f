//! Reconstruction filters (Mitsuba 3's `src/rfilters/{box,tent,gaussian}.cpp`) and their
//! use by **filter importance sampling** (Ernst, Stamminger & Greiner, "Filter Importance
//! Sampling", RT 2006; pbrt-v4's `FilterSampler`).
//!
//! Mitsuba splats every sample into all pixels within the filter radius and divides by the
//! summed weights (`ImageBlock::put`, `HDRFilm::develop`). ptlab instead draws the sample's
//! film offset from the pixel centre with density ∝ the separable filter `f(x)·f(y)` and
//! gives it weight 1, so each pixel owns its samples and the determinism contract (a pixel
//! sums its own samples in index order) is untouched. Both estimate
//! `∫ f(p − c) L(p) dp / ∫ f(p − c) dp` over the film, so the **mean image converges to
//! Mitsuba's**; per-pixel variance and the correlation between neighbouring pixels differ
//! (splatting shares samples between pixels, FIS does not).
//!
//! Mitsuba's film does not sample outside the image (`sample_border` false) and discards
//! splats that land outside it, so a pixel near the border averages only film points. The
//! sampler reproduces this by drawing each axis from the filter profile **truncated to the
//! film** (inverse CDF restricted to the film interval: exact, and it still consumes exactly
//! the two film dimensions).
//!
//! Only non-negative filters can be importance-sampled with weight 1; Mitsuba's `mitchell`,
//! `catmullrom` and `lanczos` have negative lobes and are rejected by the loader.

use crate::math::Vec2;
use crate::scene::plugins::Builder;
use crate::scene::plugins::registry::{Ctor, Registry};
use crate::scene::props::Props;
use serde::{Deserialize, Serialize};

/// A film's reconstruction filter, separable, as Mitsuba's `ReconstructionFilter::eval`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Filter {
    /// `box` (radius 0.5 px): a sample counts for the pixel it falls in.
    Box,
    /// `tent` (`radius`, Mitsuba default 1): `max(0, 1 − |x|/radius)`.
    Tent { radius: f32 },
    /// `gaussian` (`stddev`, Mitsuba default 0.5), truncated at `radius = 4·stddev` with the
    /// tail value subtracted so the profile reaches 0 there. On CPUs Mitsuba 3 evaluates
    /// `exp(−x²/2σ²)` by a degree-9 Remez polynomial in `x²/σ²` (see [`GAUSSIAN_REMEZ`]),
    /// minus its value at the radius; ptlab uses the same function.
    Gaussian { stddev: f32 },
}

/// Mitsuba 3's minimax fit of `exp(−t/2)` on `t ∈ [0, 16]` (`src/rfilters/gaussian.cpp`,
/// non-CUDA branch), coefficients of `t⁰ … t⁹`; max error about 7e-4.
pub const GAUSSIAN_REMEZ: [f64; 10] = [
    9.992604880e-1,
    -4.977025247e-1,
    1.222248550e-1,
    -1.932406282e-2,
    2.136713061e-3,
    -1.679873860e-4,
    9.202145248e-6,
    -3.329417433e-7,
    7.128382794e-9,
    -6.821193280e-11,
];

fn gaussian_poly(t: f64) -> f64 {
    GAUSSIAN_REMEZ.iter().rev().fold(0.0, |acc, &c| acc * t + c)
}

impl Filter {
    /// Mitsuba's default filter of `hdrfilm` (`src/render/film.cpp`: a `gaussian` with its
    /// defaults when no `<rfilter>` is nested).
    pub const MITSUBA_DEFAULT: Filter = Filter::Gaussian { stddev: 0.5 };

    /// Support radius in pixels.
    pub fn radius(&self) -> f64 {
        match *self {
            Filter::Box => 0.5,
            Filter::Tent { radius } => radius as f64,
            Filter::Gaussian { stddev } => 4.0 * stddev as f64,
        }
    }

    /// The 1D profile (unnormalised), as Mitsuba's `eval(x)`.
    pub fn eval(&self, x: f64) -> f64 {
        let r = self.radius();
        match *self {
            Filter::Box => {
                if x.abs() <= 0.5 {
                    1.0
                } else {
                    0.0
                }
            }
            Filter::Tent { .. } => (1.0 - x.abs() / r).max(0.0),
            Filter::Gaussian { stddev } => {
                if x.abs() >= r {
                    return 0.0;
                }
                let s2 = stddev as f64 * stddev as f64;
                (gaussian_poly(x * x / s2) - gaussian_poly(r * r / s2)).max(0.0)
            }
        }
    }

    /// Mitsuba's name for the filter.
    pub fn name(&self) -> &'static str {
        match self {
            Filter::Box => "box",
            Filter::Tent { .. } => "tent",
            Filter::Gaussian { .. } => "gaussian",
        }
    }
}

/// The largest f32 below `size ≥ 1` (`f32::next_down`, which needs Rust 1.86; MSRV is 1.85).
#[inline]
fn below(size: u32) -> f32 {
    f32::from_bits((size as f32).to_bits() - 1)
}

/// Bins of the tabulated profile over `[−r, r]`. The density is piecewise linear between
/// the nodes (exact for `tent`, whose kink at 0 is a node; for the default gaussian the
/// interpolation error is below 1e-4 of the peak).
const BINS: usize = 512;

/// Maps the two film dimensions of a sample to a film position, drawing the offset from the
/// pixel centre from the filter (see the module documentation).
#[derive(Clone, Debug)]
pub struct FilmSampler {
    filter: Filter,
    radius: f64,
    /// Node spacing `2r / BINS`.
    h: f64,
    /// Profile at the `BINS + 1` nodes.
    f: Vec<f64>,
    /// Cumulative integral at the nodes, normalised so that `cdf[BINS] == 1`.
    cdf: Vec<f64>,
}

impl FilmSampler {
    pub fn new(filter: Filter) -> FilmSampler {
        let radius = filter.radius();
        if filter == Filter::Box {
            return FilmSampler {
                filter,
                radius,
                h: 0.0,
                f: Vec::new(),
                cdf: Vec::new(),
            };
        }
        let h = 2.0 * radius / BINS as f64;
        let mut f: Vec<f64> = (0..=BINS)
            .map(|i| filter.eval(-radius + h * i as f64))
            .collect();
        let mut cdf = Vec::with_capacity(BINS + 1);
        cdf.push(0.0);
        for i in 0..BINS {
            cdf.push(cdf[i] + 0.5 * h * (f[i] + f[i + 1]));
        }
        let total = cdf[BINS];
        for (c, v) in cdf.iter_mut().zip(f.iter_mut()) {
            *c /= total;
            *v /= total;
        }
        FilmSampler {
            filter,
            radius,
            h,
            f,
            cdf,
        }
    }

    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Film position (pixels, x right, y down) of a sample with film dimensions `u` in
    /// pixel `pixel` of a `width × height` film. `box` keeps Mitsuba's uniform position in
    /// the pixel (`pixel + u`, bit for bit what ptlab always did).
    #[inline]
    pub fn position(&self, pixel: [u32; 2], u: [f32; 2], width: u32, height: u32) -> Vec2 {
        if self.filter == Filter::Box {
            return Vec2::new(pixel[0] as f32 + u[0], pixel[1] as f32 + u[1]);
        }
        let cx = pixel[0] as f64 + 0.5;
        let cy = pixel[1] as f64 + 0.5;
        let dx = self.sample_truncated(u[0] as f64, -cx, width as f64 - cx);
        let dy = self.sample_truncated(u[1] as f64, -cy, height as f64 - cy);
        // Rounding to f32 may reach the far film edge; keep positions in [0, size) as the
        // box filter's `pixel + u` does.
        Vec2::new(
            ((cx + dx) as f32).min(below(width)),
            ((cy + dy) as f32).min(below(height)),
        )
    }

    /// Normalised density of the tabulated 1D profile at offset `x`.
    pub fn pdf_1d(&self, x: f64) -> f64 {
        if self.filter == Filter::Box {
            return if x.abs() <= 0.5 { 1.0 } else { 0.0 };
        }
        if x.abs() >= self.radius {
            return 0.0;
        }
        let (i, t) = self.bin(x);
        self.f[i] + (self.f[i + 1] - self.f[i]) * t
    }

    /// Bin index and fractional position of offset `x ∈ [−r, r]`.
    #[inline]
    fn bin(&self, x: f64) -> (usize, f64) {
        let s = ((x + self.radius) / self.h).clamp(0.0, BINS as f64);
        let i = (s as usize).min(BINS - 1);
        (i, s - i as f64)
    }

    /// Cumulative distribution of the tabulated profile at `x`.
    #[inline]
    fn cdf_at(&self, x: f64) -> f64 {
        if x <= -self.radius {
            return 0.0;
        }
        if x >= self.radius {
            return 1.0;
        }
        let (i, t) = self.bin(x);
        let (a, b) = (self.f[i], self.f[i + 1]);
        self.cdf[i] + self.h * t * (a + 0.5 * (b - a) * t)
    }

    /// Inverse CDF of the profile restricted to `[lo, hi]` (which contains 0, the pixel
    /// centre, so its mass is positive).
    #[inline]
    fn sample_truncated(&self, u: f64, lo: f64, hi: f64) -> f64 {
        let lo = lo.max(-self.radius);
        let hi = hi.min(self.radius);
        let (c_lo, c_hi) = (self.cdf_at(lo), self.cdf_at(hi));
        let target = c_lo + u * (c_hi - c_lo);
        // Last node with cdf ≤ target.
        let i = (self.cdf.partition_point(|&c| c <= target).max(1) - 1).min(BINS - 1);
        let (a, b) = (self.f[i], self.f[i + 1]);
        let m = (target - self.cdf[i]) / self.h;
        // Solve a·t + (b − a)·t²/2 = m for t ∈ [0, 1] in the cancellation-free form.
        let disc = (a * a + 2.0 * (b - a) * m).max(0.0);
        let denom = a + disc.sqrt();
        let t = if denom > 0.0 {
            (2.0 * m / denom).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (-self.radius + self.h * (i as f64 + t)).clamp(lo, hi)
    }
}

// ---------------------------------------------------------------- parameters

/// Mitsuba's reconstruction filters that filter importance sampling reproduces, by name
/// (the unsupported-plugin error's list).
pub(crate) static PLUGINS: Registry<Ctor<Filter>> = Registry {
    kind: "rfilter",
    plugins: &[
        ("box", box_from_props),
        ("tent", tent_from_props),
        ("gaussian", gaussian_from_props),
    ],
    first: &[],
    also: &[],
};

/// Mitsuba's filters with negative lobes: they cannot be sampled with weight 1, so they
/// are an error of their own rather than an unknown plugin.
pub(crate) fn refuse_negative_lobes(p: &Props<'_>) -> crate::Result<()> {
    let ty = p.obj.ty.as_str();
    if matches!(ty, "mitchell" | "catmullrom" | "lanczos") {
        return Err(p.obj.loc.err(format!(
            "rfilter \"{ty}\" has negative lobes, which filter importance sampling (ptlab's \
             film) cannot reproduce; use box, tent or gaussian"
        )));
    }
    Ok(())
}

/// A filter width parameter: positive and at most 64 pixels.
fn positive(p: &Props<'_>, name: &'static str, default: f64) -> crate::Result<f32> {
    let v = p.float_or(name, default)?;
    if !(v.is_finite() && v > 0.0 && v <= 64.0) {
        return Err(p.err(format!(
            "rfilter \"{}\": {name} = {v} must be positive and at most 64 pixels",
            p.obj.ty
        )));
    }
    Ok(v as f32)
}

/// `box.cpp`: no parameters of its own.
fn box_from_props(_: &mut Builder<'_>, _: &Props<'_>) -> crate::Result<Filter> {
    Ok(Filter::Box)
}

/// `tent.cpp`: `radius` 1.
fn tent_from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Filter> {
    Ok(Filter::Tent {
        radius: positive(p, "radius", 1.0)?,
    })
}

/// `gaussian.cpp`: `stddev` 0.5 (truncated at 4·stddev).
fn gaussian_from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Filter> {
    Ok(Filter::Gaussian {
        stddev: positive(p, "stddev", 0.5)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_match_mitsuba_definitions() {
        let g = Filter::Gaussian { stddev: 0.5 };
        assert_eq!(g.radius(), 2.0);
        // Values printed by Mitsuba 3.9.1 (`mi.load_dict({'type': 'gaussian'}).eval(x)`,
        // scalar_rgb) at x = 0, 0.5, 1, 1.5.
        for (x, want) in [
            (0.0, 0.999_247_1),
            (0.5, 0.606_423_0),
            (1.0, 0.134_960_5),
            (1.5, 0.010_758_2),
        ] {
            // Mitsuba evaluates the scaled polynomial in f32 (Estrin), whose rounding at the
            // radius (terms up to ~200 cancelling) shifts it by about 1.3e-5; ptlab's f64.
            assert!(
                (g.eval(x) - want).abs() < 2e-5,
                "{x}: {} vs {want}",
                g.eval(x)
            );
        }
        // Within the fit's error of the exact truncated Gaussian.
        assert!((g.eval(0.5) - ((-0.5f64).exp() - (-8.0f64).exp())).abs() < 1e-3);
        assert_eq!(g.eval(2.0), 0.0);
        let t = Filter::Tent { radius: 1.0 };
        assert_eq!(t.eval(0.25), 0.75);
        assert_eq!(t.eval(-1.5), 0.0);
    }

    #[test]
    fn box_keeps_uniform_pixel_positions() {
        let s = FilmSampler::new(Filter::Box);
        let p = s.position([3, 4], [0.25, 0.75], 8, 8);
        assert_eq!(p, Vec2::new(3.25, 4.75));
    }

    #[test]
    fn tabulated_density_integrates_to_one_and_matches_profile() {
        for f in [
            Filter::Tent { radius: 1.0 },
            Filter::Gaussian { stddev: 0.5 },
        ] {
            let s = FilmSampler::new(f);
            let r = f.radius();
            // Independent normalisation: Simpson's rule on the analytic profile.
            let n = 20_000;
            let hh = 2.0 * r / n as f64;
            let mut z = 0.0;
            for i in 0..=n {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                z += w * f.eval(-r + hh * i as f64);
            }
            z *= hh / 3.0;
            for k in 0..100 {
                let x = -r + 2.0 * r * (k as f64 + 0.37) / 100.0;
                let err = (s.pdf_1d(x) - f.eval(x) / z).abs();
                assert!(err < 1e-4, "{f:?} at {x}: {err}");
            }
        }
    }

    #[test]
    fn truncated_samples_stay_on_the_film() {
        let s = FilmSampler::new(Filter::Gaussian { stddev: 0.5 });
        for u in [0.0, 1e-7, 0.3, 0.5, 0.999_999, 1.0] {
            let p = s.position([0, 7], [u as f32, u as f32], 8, 8);
            assert!(
                (0.0..8.0).contains(&p.x) && (0.0..8.0).contains(&p.y),
                "{p:?}"
            );
        }
        // Monotone in u: the inverse CDF preserves stratification.
        let mut last = f32::NEG_INFINITY;
        for k in 0..=1000 {
            let p = s.position([4, 4], [k as f32 / 1000.0, 0.5], 8, 8);
            assert!(p.x >= last);
            last = p.x;
        }
    }
}
