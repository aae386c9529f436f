//! Small geometric helpers shared by the kernel, BSDFs and emitters.

use glam::Vec3Swizzles;
pub use glam::{Mat3, Mat4, Vec2, Vec3, Vec3A};

/// Linear RGB radiance / reflectance triple (Mitsuba's `*_rgb` variants).
pub type Rgb = Vec3;

pub const PI: f32 = std::f32::consts::PI;
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;
pub const INV_TWO_PI: f32 = 0.5 * std::f32::consts::FRAC_1_PI;
pub const INV_FOUR_PI: f32 = 0.25 * std::f32::consts::FRAC_1_PI;

/// A ray with a parametric range `[0, tmax)`; the origin is already offset off the surface.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
    pub tmax: f32,
}

impl Ray {
    pub fn new(o: Vec3, d: Vec3, tmax: f32) -> Self {
        Ray { o, d, tmax }
    }
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Orthonormal frame whose `n` is the local +Z axis, as Mitsuba's `Frame3f`: BSDFs work in
/// this local frame, where `cos θ = v.z`.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// Builds a frame around a unit normal with Duff et al. 2017, "Building an Orthonormal
    /// Basis, Revisited" (the construction Mitsuba's `coordinate_system` uses).
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(n.x * n.x * a * sign + 1.0, b * sign, -n.x * sign);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// `a × b` in 16-byte lanes with exactly `Vec3::cross`'s products and differences (so the
/// same bits: a product's operands commute exactly), one SSE op per step instead of three
/// scalar ones. Written out rather than glam's `Vec3A::cross`, which fuses the difference
/// into an FMA where the target has one, while `Vec3::cross` never does.
#[inline(always)]
pub fn cross_a(a: Vec3A, b: Vec3A) -> Vec3A {
    (a.zxy() * b - b.zxy() * a).zxy()
}

/// `Vec3::normalize`'s arithmetic on `Vec3A`: `v · (1 / √(v·v))`, the dot product summed
/// `(x² + y²) + z²` as glam's `Vec3::dot`. (glam's `Vec3A::normalize` divides by the
/// length instead, which rounds differently.)
#[inline(always)]
pub fn normalize_a(v: Vec3A) -> Vec3A {
    v * (1.0 / v.dot(v).sqrt())
}

/// `Vec3::try_normalize` on `Vec3A`, the same arithmetic as [`normalize_a`]: `None` unless
/// the reciprocal length `r = 1 / √(v·v)` is finite and positive. That holds exactly when
/// `v·v` is positive and finite (the smallest subnormal, 2⁻¹⁴⁹, gives `r ≈ 3·10²²`, the
/// largest float `r ≈ 5·10⁻²⁰`; zero gives ∞, ∞ gives 0, NaN gives NaN), which is one
/// unsigned compare on its bits: LLVM lowers glam's `r.is_finite() && r > 0` (and any
/// float-compare form of it) to a dozen integer bit tests.
#[inline(always)]
pub fn try_normalize_a(v: Vec3A) -> Option<Vec3A> {
    let d = v.dot(v);
    // Bits of the positive finite floats: 1 (2⁻¹⁴⁹) ..= 0x7f7f_ffff (f32::MAX).
    (d.to_bits().wrapping_sub(1) < 0x7f7f_ffff).then(|| v * (1.0 / d.sqrt()))
}

/// [`Frame::from_normal`]'s `(s, t)` on `Vec3A`, rounded exactly as it lane by lane: its
/// three products `x·x·a`, `y·y·a` and `b = x·y·a` in one step, each then finished as the
/// scalar expression; lanes with nothing to add get `−0`, which leaves every value (−0
/// included) unchanged.
#[inline(always)]
pub fn from_normal_a(n: Vec3A) -> (Vec3A, Vec3A) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let q = n.xyx() * n.xyy() * a;
    let m = -n;
    let s = Vec3A::new(q.x, q.z, m.x) * sign + Vec3A::new(1.0, -0.0, -0.0);
    let t = Vec3A::new(q.z, q.y, m.y) + Vec3A::new(-0.0, sign, -0.0);
    (s, t)
}

/// Luminance of linear sRGB / Rec. 709 primaries (Mitsuba's `luminance()`).
pub fn luminance(c: Rgb) -> f32 {
    c.x * 0.212671 + c.y * 0.715160 + c.z * 0.072169
}

/// Power heuristic with β = 2 (Veach 1997, §9.2.4), as Mitsuba's `mis_weight`: non-finite
/// results (both pdfs zero or infinite) give weight 0.
pub fn mis_power(pdf_a: f32, pdf_b: f32) -> f32 {
    let a = pdf_a * pdf_a;
    let w = a / (a + pdf_b * pdf_b);
    if w.is_finite() { w } else { 0.0 }
}

/// Mitsuba's `math::RayEpsilon<float>` = 1500 · 2⁻²⁴ (`include/mitsuba/core/math.h`).
pub const RAY_EPSILON: f32 = 1500.0 / 16_777_216.0;
/// Mitsuba's `math::ShadowEpsilon<float>` = 10 · RayEpsilon: shadow rays stop this
/// fraction short of their target.
pub const SHADOW_EPSILON: f32 = 10.0 * RAY_EPSILON;

/// Offset distance for spawning rays from a surface point: scales with the magnitude of the
/// point so that far-away geometry avoids self-intersection (Mitsuba's `offset_p`:
/// `RayEpsilon · (1 + max|p|)` along the geometric normal). `floor` replaces Mitsuba's
/// absolute `1`: the scene passes `min(1, its extent)`, so scenes a unit or more across
/// get exactly Mitsuba's offset, while in a scene 1e-4 units across the offset no longer
/// spans half the scene (`tests/robustness.rs` measures both).
/// Asks the cache for the line holding `p` (a hint: no effect on results, never faults,
/// a no-op off x86-64). The stream kernel's batched table lookups issue one lane's next
/// read a stage ahead of using it, so that a batch's cache misses overlap instead of
/// forming one dependent chain per lane (memory-level parallelism, as a wavefront
/// renderer's gathers get it).
#[inline(always)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `prefetcht0` is a hint that never faults, even on an invalid address.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>(p as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[inline]
pub fn ray_offset_scale(p: Vec3, floor: f32) -> f32 {
    RAY_EPSILON * (floor + p.abs().max_element())
}

/// Mitsuba's `math::solve_quadratic`: the two real roots in increasing order (the linear
/// case `a = 0` gives one root twice), `None` without a real root. Shared by the analytic
/// sphere and cylinder intersections.
#[inline]
pub fn solve_quadratic(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let x = -c / b;
        return Some((x, x));
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // Numerically stable form (Numerical Recipes §5.6), as Mitsuba's.
    let q = if b < 0.0 {
        -0.5 * (b - sq)
    } else {
        -0.5 * (b + sq)
    };
    let (x0, x1) = (q / a, c / q);
    Some(if x0 <= x1 { (x0, x1) } else { (x1, x0) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    fn bits(v: Vec3) -> [u32; 3] {
        v.to_array().map(f32::to_bits)
    }

    /// The `Vec3A` helpers give `Vec3`'s (and `Frame::from_normal`'s) exact bits (the triangle hit record's
    /// bit-identity rests on it): on random bit patterns (every exponent, subnormals,
    /// infinities, NaNs), on random unit-scale vectors, and on `try_normalize`'s edges
    /// (zero, the smallest subnormal, lengths whose square under- or overflows).
    #[test]
    fn vec3a_helpers_give_vec3_bits() {
        let mut rng = SmallRng::seed_from_u64(15);
        let tiny = f32::from_bits(1);
        let mut cases = vec![
            Vec3::ZERO,
            Vec3::new(-0.0, 0.0, -0.0),
            Vec3::new(tiny, 0.0, 0.0),
            Vec3::splat(tiny),
            Vec3::new(1e-23, 0.0, 0.0),
            Vec3::new(1e-19, 1e-19, 0.0),
            Vec3::splat(f32::MAX),
            Vec3::new(1.8e19, 0.0, 0.0),
            Vec3::new(2e19, 0.0, 0.0),
            Vec3::new(f32::INFINITY, 0.0, 0.0),
            Vec3::new(f32::NAN, 1.0, 0.0),
            Vec3::X,
            Vec3::new(3.0, -4.0, 12.0),
        ];
        for _ in 0..20_000 {
            let b = |rng: &mut SmallRng| f32::from_bits(rng.random::<u32>());
            cases.push(Vec3::new(b(&mut rng), b(&mut rng), b(&mut rng)));
            let u = |rng: &mut SmallRng| rng.random::<f32>() * 2.0 - 1.0;
            cases.push(Vec3::new(u(&mut rng), u(&mut rng), u(&mut rng)));
        }
        // NaN results compare by NaN-ness: the payload is not part of the contract.
        let same = |a: Vec3, b: Vec3| {
            a.to_array()
                .iter()
                .zip(b.to_array())
                .all(|(x, y)| x.to_bits() == y.to_bits() || x.is_nan() && y.is_nan())
        };
        for w in cases.windows(2) {
            let (a, b) = (w[0], w[1]);
            let got = cross_a(a.into(), b.into()).into();
            assert!(same(got, a.cross(b)), "cross {a:?} {b:?}");
            assert!(
                same(normalize_a(a.into()).into(), a * (1.0 / a.length())),
                "{a:?}"
            );
            let (fs, ft) = from_normal_a(a.into());
            let f = Frame::from_normal(a);
            assert!(
                same(fs.into(), f.s) && same(ft.into(), f.t),
                "from_normal {a:?}"
            );
            match (try_normalize_a(a.into()), a.try_normalize()) {
                (Some(x), Some(y)) => assert_eq!(bits(x.into()), bits(y), "{a:?}"),
                (None, None) => {}
                (x, y) => panic!("try_normalize {a:?}: {x:?} vs {y:?}"),
            }
        }
    }
}
