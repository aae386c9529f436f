//! Sample warping functions: maps from the unit square to directions and points, as
//! Mitsuba 3's `include/mitsuba/core/warp.h` defines them (same mappings, not just the same
//! densities, so that a sample index lands on the same direction in both renderers up to
//! float rounding), plus the special functions the Beckmann visible-normal sampler needs.

use crate::math::{INV_FOUR_PI, INV_PI, PI, Vec2, Vec3};

/// Mitsuba's `square_to_uniform_disk_concentric` (Shirley–Chiu concentric map, in Dave
/// Cline's low-branching form).
#[inline]
pub fn square_to_uniform_disk_concentric(s: [f32; 2]) -> Vec2 {
    let x = 2.0 * s[0] - 1.0;
    let y = 2.0 * s[1] - 1.0;
    let is_zero = x == 0.0 && y == 0.0;
    let quadrant_1_or_3 = x.abs() < y.abs();
    let r = if quadrant_1_or_3 { y } else { x };
    let rp = if quadrant_1_or_3 { x } else { y };
    // `φ = π/4 · rp / r ∈ [−π/4, π/4]`, and `π/2 − φ` in quadrants 1 and 3: the sine and
    // cosine of the latter are the cosine and sine of the former, so one quarter-range
    // polynomial serves both (no range reduction, no libm call).
    let phi = if is_zero { 0.0 } else { 0.25 * PI * rp / r };
    let (s, c) = sin_cos_quarter(phi);
    let (sin, cos) = if quadrant_1_or_3 { (c, s) } else { (s, c) };
    Vec2::new(r * cos, r * sin)
}

/// `(sin x, cos x)` for `|x| ≤ π/4`: the Taylor polynomials to degree 9 (sine) and 10
/// (cosine), whose truncation error there (< 2·10⁻⁹) is below f32 rounding, so the result
/// is within about one ulp (checked against f64 in the tests). Plain f32 multiplies and
/// adds in a fixed order (no FMA), so every build and SIMD level gives the same bits —
/// unlike libm's `sincosf`, which glibc dispatches on the CPU (`__sincosf_fma`). Dr.Jit,
/// which Mitsuba's warps call, likewise evaluates its own polynomials after a range
/// reduction (Cephes' `sinf`/`cosf`), not libm.
#[inline]
pub fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let s = x + x
        * x2
        * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
    (s, c)
}

/// `(sin x, cos x)` for the angles the warps and emitters produce (`|x|` up to a few
/// multiples of 2π): `x = k π/2 + r` with `r` reduced in f64 (exact enough that the
/// reduction adds no error visible in f32), then [`sin_cos_quarter`] of `r` and the
/// quadrant's swap and signs. Within about one ulp of the true values; deterministic on
/// every CPU (see [`sin_cos_quarter`]).
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    let xd = x as f64;
    let q = xd * std::f64::consts::FRAC_2_PI;
    // Round to nearest (half away from zero) without `round()`, a libm call on baseline
    // x86-64.
    let k = (q + if q >= 0.0 { 0.5 } else { -0.5 }) as i32;
    let r = (xd - k as f64 * std::f64::consts::FRAC_PI_2) as f32;
    let (s, c) = sin_cos_quarter(r);
    // The quadrant `k mod 4` as selects, not a `match` (which compiles to a jump table and
    // keeps a loop over lanes from vectorising): `(s, c), (c, −s), (−s, −c), (−c, s)`.
    let (a, b) = if k & 1 != 0 { (c, s) } else { (s, c) };
    let sin = if k & 2 != 0 { -a } else { a };
    let cos = if k.wrapping_add(1) & 2 != 0 { -b } else { b };
    (sin, cos)
}

/// `atan2(y, x)` with libm's conventions for signed zeros and the quadrants: the octant
/// reduction `a = min / max ∈ [0, 1]`, Cephes' `atanf` reduction of `a > tan(π/8)` by
/// `(a − 1) / (a + 1)` and its minimax polynomial, then `π/2 − ·`, `π − ·` and the sign of
/// `y`. Within two ulps of the true angle (tests); deterministic on every CPU, and about
/// a third of glibc's `atan2f` in instructions (issue #15: `atan2f`/`acosf` were a
/// quarter of an environment-map lookup).
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    const TAN_PI_8: f32 = 0.414_213_56;
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ay > ax { (ax, ay) } else { (ay, ax) };
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let (z, base) = if a > TAN_PI_8 {
        ((a - 1.0) / (a + 1.0), 0.25 * PI)
    } else {
        (a, 0.0)
    };
    let z2 = z * z;
    let p = ((8.053_744_5e-2 * z2 - 1.387_768_6e-1) * z2 + 1.997_771_1e-1) * z2 - 3.333_295e-1;
    let mut t = base + (z + z * z2 * p);
    if ay > ax {
        t = 0.5 * PI - t;
    }
    if x.is_sign_negative() {
        t = PI - t;
    }
    t.copysign(y)
}

/// Mitsuba's `square_to_cosine_hemisphere`: concentric disk lifted to the hemisphere
/// (Malley's method), density `cos θ / π`.
#[inline]
pub fn square_to_cosine_hemisphere(s: [f32; 2]) -> Vec3 {
    let p = square_to_uniform_disk_concentric(s);
    let z = safe_sqrt(1.0 - p.length_squared());
    Vec3::new(p.x, p.y, z)
}

/// Density of [`square_to_cosine_hemisphere`] in solid angle.
#[inline]
pub fn square_to_cosine_hemisphere_pdf(v: Vec3) -> f32 {
    INV_PI * v.z
}

/// Mitsuba's `square_to_uniform_sphere`: `z = 1 − 2 s.y`, `φ = 2π s.x`.
#[inline]
pub fn square_to_uniform_sphere(s: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * s[1];
    let r = safe_sqrt(1.0 - z * z);
    let (sin, cos) = sin_cos(2.0 * PI * s[0]);
    Vec3::new(r * cos, r * sin, z)
}

/// Density of [`square_to_uniform_sphere`]: `1 / 4π`.
#[inline]
pub fn square_to_uniform_sphere_pdf() -> f32 {
    INV_FOUR_PI
}

/// Mitsuba's `square_to_uniform_triangle`: barycentrics `(1 − t, t · s.y)` with
/// `t = √(1 − s.x)`; the point is `p0 + b.x (p1 − p0) + b.y (p2 − p0)`.
#[inline]
pub fn square_to_uniform_triangle(s: [f32; 2]) -> Vec2 {
    let t = safe_sqrt(1.0 - s[0]);
    Vec2::new(1.0 - t, t * s[1])
}

/// Mitsuba's `square_to_uniform_cone_pdf`: `1 / (2π (1 − cos θmax))`.
#[inline]
pub fn square_to_uniform_cone_pdf(cos_cutoff: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_cutoff))
}

/// `sqrt(max(x, 0))` (Dr.Jit's `safe_sqrt`).
#[inline]
pub fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// `acos(clamp(x, −1, 1))` (Dr.Jit's `safe_acos`).
#[inline]
pub fn safe_acos(x: f32) -> f32 {
    x.clamp(-1.0, 1.0).acos()
}

/// Error function. Computed in f64 with the Chebyshev-fitted `erfc` of Numerical Recipes
/// (fractional error < 1.2·10⁻⁷), i.e. at least as accurate as Dr.Jit's f32 `erf`.
pub fn erf(x: f32) -> f32 {
    let x = x as f64;
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let ans = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    let erfc = if x >= 0.0 { ans } else { 2.0 - ans };
    (1.0 - erfc) as f32
}

/// Inverse error function: M. Giles, "Approximating the erfinv function" (GPU Computing
/// Gems Jade, 2011), single-precision branch — the approximation Dr.Jit's `erfinv` uses.
#[allow(clippy::excessive_precision)] // Giles' published constants, kept verbatim
pub fn erfinv(x: f32) -> f32 {
    let mut w = -((1.0 - x) * (1.0 + x)).ln();
    let p = if w < 5.0 {
        w -= 2.5;
        let mut p = 2.810_226_4e-8_f32;
        p = 3.432_739_4e-7 + p * w;
        p = -3.523_387_7e-6 + p * w;
        p = -4.391_506_5e-6 + p * w;
        p = 0.000_218_580_87 + p * w;
        p = -0.001_253_725 + p * w;
        p = -0.004_177_681_6 + p * w;
        p = 0.246_640_73 + p * w;
        1.501_409_4 + p * w
    } else {
        w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_26_f32;
        p = 0.000_100_950_56 + p * w;
        p = 0.001_349_343_2 + p * w;
        p = -0.003_673_428_4 + p * w;
        p = 0.005_739_507_7 + p * w;
        p = -0.007_622_461 + p * w;
        p = 0.009_438_870_5 + p * w;
        p = 1.001_674_06 + p * w;
        2.832_976_8 + p * w
    };
    p * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_and_erfinv_invert_each_other() {
        // erf(0.5) = 0.520499877813047 (tables).
        assert!((erf(0.5) - 0.520_499_9).abs() < 1e-6);
        for i in -19..=19 {
            let y = i as f32 * 0.05;
            assert!((erf(erfinv(y)) - y).abs() < 2e-6, "y = {y}");
        }
    }

    /// `sin_cos` and `atan2` are within two ulps (relative, or absolute near zero) of the
    /// f64 functions over several periods and all four quadrants, and keep libm's
    /// signed-zero and axis conventions.
    #[test]
    fn own_trigonometry_matches_f64() {
        let eps = f32::EPSILON as f64;
        for i in 0..=200_000 {
            let x = (i as f64 / 200_000.0 * 5.0 - 1.0) * std::f64::consts::PI;
            let x = x as f32;
            let (s, c) = sin_cos(x);
            let (es, ec) = (x as f64).sin_cos();
            assert!(
                (s as f64 - es).abs() <= 2.0 * eps * es.abs().max(1e-3),
                "sin {x}"
            );
            assert!(
                (c as f64 - ec).abs() <= 2.0 * eps * ec.abs().max(1e-3),
                "cos {x}"
            );
        }
        for i in 0..=400 {
            for j in 0..=400 {
                let y = (i as f32 / 200.0 - 1.0) * if i % 7 == 0 { 1e-4 } else { 1.0 };
                let x = j as f32 / 200.0 - 1.0;
                let e = (y as f64).atan2(x as f64);
                let t = atan2(y, x) as f64;
                assert!(
                    (t - e).abs() <= 2.0 * eps * e.abs().max(1e-30),
                    "atan2({y}, {x})"
                );
            }
        }
        for (y, x) in [
            (0.0f32, 0.0f32),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (1.0, 0.0),
        ] {
            assert_eq!(
                atan2(y, x).to_bits(),
                y.atan2(x).to_bits(),
                "atan2({y}, {x})"
            );
        }
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }

    #[test]
    fn warps_land_in_their_domains() {
        for i in 0..17 {
            for j in 0..17 {
                let s = [i as f32 / 16.0, j as f32 / 16.0];
                let d = square_to_uniform_disk_concentric(s);
                assert!(d.length() <= 1.0 + 1e-6);
                let h = square_to_cosine_hemisphere(s);
                assert!((h.length() - 1.0).abs() < 1e-5 && h.z >= 0.0);
                let u = square_to_uniform_sphere(s);
                assert!((u.length() - 1.0).abs() < 1e-5);
                let b = square_to_uniform_triangle(s);
                assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
            }
        }
    }
}
