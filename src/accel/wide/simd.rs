//! Ray versus the eight boxes of a [`Node8`], in four implementations chosen at run time:
//! AVX-512 (eight lanes at once, compares straight into a mask register), AVX2 (eight
//! lanes at once), SSE2 (two halves of four) and scalar (one lane at a time).
//!
//! All four evaluate the same IEEE operations in the same order — subtract, multiply,
//! `max`/`min` with the x86 operand convention (`max(a, b) = a > b ? a : b`), compare —
//! and no fused multiply-add, so they give bit-identical entry distances and hit masks:
//! which path runs on a machine cannot change an image. (The FMA form
//! `lo·inv − o·inv` saves a subtraction but rounds once instead of twice, so an FMA and a
//! non-FMA machine would traverse differently.)
//!
//! The slab test is Williams et al. 2005 ("An Efficient and Robust Ray–Box Intersection
//! Algorithm") with the near plane chosen per axis by the direction's sign, and the exit
//! distance enlarged by `1 + 2γ₃` as pbrt-v4 does (`Bounds3::IntersectP`, after Ize 2013,
//! "Robust BVH Ray Traversal") so rounding never culls a box the ray touches.

use super::node::{Node8, WIDTH};

/// The SIMD implementation of the node test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimdPath {
    /// AVX-512 F + VL at 256 bits (x86-64 with both, detected at run time): the AVX2
    /// path's operations, compiled for AVX-512 (32 vector registers, EVEX encodings) with
    /// the box compare written to a mask register; see `docs/accel.md` for what was
    /// measured against it.
    Avx512,
    /// 256-bit AVX2 (x86-64 with AVX2, detected at run time).
    Avx2,
    /// 128-bit SSE2 (every x86-64).
    Sse2,
    /// One lane at a time (any architecture).
    Scalar,
}

impl SimdPath {
    /// The widest path this CPU supports.
    pub fn detect() -> SimdPath {
        #[cfg(target_arch = "x86_64")]
        {
            if SimdPath::Avx512.is_supported() {
                return SimdPath::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return SimdPath::Avx2;
            }
            SimdPath::Sse2
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            SimdPath::Scalar
        }
    }

    /// Every path this CPU can run, widest first.
    pub fn available() -> Vec<SimdPath> {
        [
            SimdPath::Avx512,
            SimdPath::Avx2,
            SimdPath::Sse2,
            SimdPath::Scalar,
        ]
        .into_iter()
        .filter(|p| p.is_supported())
        .collect()
    }

    pub fn is_supported(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Sse2 => true,
            #[cfg(not(target_arch = "x86_64"))]
            SimdPath::Avx512 | SimdPath::Avx2 | SimdPath::Sse2 => false,
            SimdPath::Scalar => true,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Avx512 => "avx512",
            SimdPath::Avx2 => "avx2",
            SimdPath::Sse2 => "sse2",
            SimdPath::Scalar => "scalar",
        }
    }
}

/// `1 + 2γ₃`, γₙ = nε/(1 − nε), ε = 2⁻²⁴ (pbrt-v4's `gamma`).
pub const EXIT_SCALE: f32 =
    1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Smallest direction component magnitude whose reciprocal is taken as is; smaller ones
/// (zero included) are replaced by this with their sign, as Embree's `rcp_safe`, so the
/// reciprocal is finite and `(plane − o) · inv` is never `0 · ∞ = NaN`.
const MIN_RCP_INPUT: f32 = 1e-18;

/// A ray prepared for box tests.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    pub o: [f32; 3],
    pub inv: [f32; 3],
    /// Per axis, the index into [`Node8::bounds`] of the near plane (`2a` for a
    /// non-negative direction, `2a + 1` for a negative one); the far plane is the other.
    pub near: [usize; 3],
}

impl BoxRay {
    pub fn new(o: [f32; 3], d: [f32; 3]) -> BoxRay {
        let mut inv = [0.0; 3];
        let mut near = [0; 3];
        for a in 0..3 {
            inv[a] = rcp_dir(d[a]);
            near[a] = 2 * a + usize::from(inv[a] < 0.0);
        }
        BoxRay { o, inv, near }
    }
}

/// `1 / d` of one direction component, with `|d|` raised to [`MIN_RCP_INPUT`] (sign kept)
/// so that the reciprocal is finite.
#[inline(always)]
pub(super) fn rcp_dir(d: f32) -> f32 {
    let da = if d.abs() < MIN_RCP_INPUT {
        MIN_RCP_INPUT.copysign(d)
    } else {
        d
    };
    1.0 / da
}

/// One implementation of the eight-box test.
pub(super) trait NodeTest {
    /// Whether leaves of two packets are tested in one eight-lane pass
    /// ([`Tri4::hits8`](super::triangle::Tri4::hits8), AVX2) rather than two four-lane
    /// ones: the same bits either way, so this only picks the faster instructions.
    const LEAF8: bool = false;

    /// Writes each lane's entry distance `max(t_near, 0)` to `tnear` and returns the
    /// mask of lanes whose box the ray overlaps within `[0, tmax]`.
    ///
    /// # Safety
    /// The CPU must support the implementation's instructions ([`SimdPath::is_supported`]).
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32;
}

/// x86 `maxps` semantics.
#[inline(always)]
fn max_x86(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// x86 `minps` semantics.
#[inline(always)]
fn min_x86(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

pub(super) struct Scalar;

impl NodeTest for Scalar {
    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        let mut mask = 0;
        for (i, out) in tnear.iter_mut().enumerate() {
            let mut tn = 0.0f32;
            let mut tf = f32::INFINITY;
            for a in 0..3 {
                let n = (node.bounds[ray.near[a]][i] - ray.o[a]) * ray.inv[a];
                let f = (node.bounds[ray.near[a] ^ 1][i] - ray.o[a]) * ray.inv[a];
                tn = max_x86(n, tn);
                tf = min_x86(f, tf);
            }
            let tf = min_x86(tf * EXIT_SCALE, tmax);
            *out = tn;
            mask |= u32::from(tn <= tf) << i;
        }
        mask
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) struct Sse2;

#[cfg(target_arch = "x86_64")]
impl NodeTest for Sse2 {
    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64; loads are unaligned-tolerant; lanes in bounds.
        unsafe {
            let mut mask = 0u32;
            for half in 0..2 {
                let off = half * 4;
                let mut tn = _mm_setzero_ps();
                let mut tf = _mm_set1_ps(f32::INFINITY);
                for a in 0..3 {
                    let o = _mm_set1_ps(ray.o[a]);
                    let inv = _mm_set1_ps(ray.inv[a]);
                    let np = _mm_loadu_ps(node.bounds[ray.near[a]].as_ptr().add(off));
                    let fp = _mm_loadu_ps(node.bounds[ray.near[a] ^ 1].as_ptr().add(off));
                    let n = _mm_mul_ps(_mm_sub_ps(np, o), inv);
                    let f = _mm_mul_ps(_mm_sub_ps(fp, o), inv);
                    tn = _mm_max_ps(n, tn);
                    tf = _mm_min_ps(f, tf);
                }
                let tf = _mm_min_ps(_mm_mul_ps(tf, _mm_set1_ps(EXIT_SCALE)), _mm_set1_ps(tmax));
                _mm_storeu_ps(tnear.as_mut_ptr().add(off), tn);
                mask |= (_mm_movemask_ps(_mm_cmple_ps(tn, tf)) as u32) << off;
            }
            mask
        }
    }
}

/// The eight-lane slab test of the AVX2 and AVX-512 paths up to the final compare, which is
/// each path's own: writes the entry distances to `tnear` and returns `(t_near, t_far)` with
/// `t_far` enlarged and clipped to `tmax`. Inlined into each caller, so its instructions are
/// compiled with the caller's target features.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn slabs8(
    node: &Node8,
    ray: &BoxRay,
    tmax: f32,
    tnear: &mut [f32; WIDTH],
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    // SAFETY: the caller checked AVX; `Node8` rows are 32-byte aligned arrays of 8.
    unsafe {
        let mut tn = _mm256_setzero_ps();
        let mut tf = _mm256_set1_ps(f32::INFINITY);
        for a in 0..3 {
            let o = _mm256_set1_ps(ray.o[a]);
            let inv = _mm256_set1_ps(ray.inv[a]);
            let np = _mm256_load_ps(node.bounds[ray.near[a]].as_ptr());
            let fp = _mm256_load_ps(node.bounds[ray.near[a] ^ 1].as_ptr());
            let n = _mm256_mul_ps(_mm256_sub_ps(np, o), inv);
            let f = _mm256_mul_ps(_mm256_sub_ps(fp, o), inv);
            tn = _mm256_max_ps(n, tn);
            tf = _mm256_min_ps(f, tf);
        }
        let tf = _mm256_min_ps(
            _mm256_mul_ps(tf, _mm256_set1_ps(EXIT_SCALE)),
            _mm256_set1_ps(tmax),
        );
        _mm256_storeu_ps(tnear.as_mut_ptr(), tn);
        (tn, tf)
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn test_avx2(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: the caller checked AVX2.
        unsafe {
            let (tn, tf) = slabs8(node, ray, tmax, tnear);
            _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl NodeTest for Avx2 {
    const LEAF8: bool = true;

    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        // SAFETY: forwarded contract (AVX2 present).
        unsafe { Avx2::test_avx2(node, ray, tmax, tnear) }
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) struct Avx512;

#[cfg(target_arch = "x86_64")]
impl Avx512 {
    /// The AVX2 test's operations, with the final compare written straight into a mask
    /// register (`vcmpps k`) instead of a vector and a `movemask`.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and VL.
    #[target_feature(enable = "avx512f,avx512vl")]
    #[inline]
    unsafe fn test_avx512(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: the caller checked AVX-512 F + VL.
        unsafe {
            let (tn, tf) = slabs8(node, ray, tmax, tnear);
            u32::from(_mm256_cmp_ps_mask::<_CMP_LE_OQ>(tn, tf))
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl NodeTest for Avx512 {
    /// [`Tri4::hits8`](super::triangle::Tri4::hits8) inlined into the AVX-512 loop (the
    /// features include AVX2).
    const LEAF8: bool = true;

    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        // SAFETY: forwarded contract (AVX-512 F + VL present).
        unsafe { Avx512::test_avx512(node, ray, tmax, tnear) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    /// Every available path gives the scalar path's entry distances and masks bit for bit,
    /// on random boxes (some empty, some degenerate, some containing the origin) and rays
    /// (some with zero direction components).
    #[test]
    fn simd_paths_match_scalar_bit_for_bit() {
        let mut rng = SmallRng::seed_from_u64(7);
        let mut hits = 0;
        for _ in 0..20_000 {
            let mut node = Node8::EMPTY;
            for lane in 0..WIDTH {
                if rng.random::<f32>() < 0.15 {
                    continue;
                }
                let mut lo = [0.0; 3];
                let mut hi = [0.0; 3];
                for a in 0..3 {
                    let c = rng.random_range(-2.0f32..2.0);
                    let h = if rng.random::<f32>() < 0.1 {
                        0.0
                    } else {
                        rng.random_range(0.0f32..1.0)
                    };
                    (lo[a], hi[a]) = (c - h, c + h);
                }
                node.set_box(lane, lo, hi);
                node.child[lane] = lane as u32;
            }
            let mut d = [0.0f32; 3];
            for v in &mut d {
                *v = if rng.random::<f32>() < 0.1 {
                    0.0
                } else {
                    rng.random_range(-1.0f32..1.0)
                };
            }
            let o = [0, 1, 2].map(|_| rng.random_range(-3.0f32..3.0));
            let ray = BoxRay::new(o, d);
            let tmax = if rng.random::<f32>() < 0.5 {
                f32::INFINITY
            } else {
                rng.random_range(0.0f32..4.0)
            };
            let mut want = [0.0; WIDTH];
            // SAFETY: scalar runs anywhere.
            let m0 = unsafe { Scalar::test(&node, &ray, tmax, &mut want) };
            hits += m0.count_ones();
            for path in SimdPath::available() {
                let mut got = [0.0; WIDTH];
                // SAFETY: `available` lists only supported paths.
                let m = unsafe {
                    match path {
                        #[cfg(target_arch = "x86_64")]
                        SimdPath::Avx512 => Avx512::test(&node, &ray, tmax, &mut got),
                        #[cfg(target_arch = "x86_64")]
                        SimdPath::Avx2 => Avx2::test(&node, &ray, tmax, &mut got),
                        #[cfg(target_arch = "x86_64")]
                        SimdPath::Sse2 => Sse2::test(&node, &ray, tmax, &mut got),
                        _ => Scalar::test(&node, &ray, tmax, &mut got),
                    }
                };
                assert_eq!(m, m0, "{path:?}");
                for i in 0..WIDTH {
                    if m0 & (1 << i) != 0 {
                        assert_eq!(got[i].to_bits(), want[i].to_bits(), "{path:?} lane {i}");
                    }
                }
            }
        }
        assert!(hits > 1_000, "too few box hits ({hits}) to mean anything");
    }

    /// The slab test against a direct computation: a box is reported iff the ray's
    /// parametric interval inside it meets `[0, tmax]` (boxes well clear of the boundary).
    #[test]
    fn slab_test_matches_interval_definition() {
        let mut rng = SmallRng::seed_from_u64(3);
        for _ in 0..20_000 {
            let mut node = Node8::EMPTY;
            let lo = [0, 1, 2].map(|_| rng.random_range(-1.0f32..0.0));
            let hi = [0, 1, 2].map(|_| rng.random_range(0.1f32..1.0));
            node.set_box(0, lo, hi);
            let o = [0, 1, 2].map(|_| rng.random_range(-3.0f32..3.0));
            let d = [0, 1, 2].map(|_| rng.random_range(-1.0f32..1.0));
            let tmax = rng.random_range(0.0f32..6.0);
            let (mut t0, mut t1) = (0.0f64, tmax as f64);
            for a in 0..3 {
                let (p, q) = (
                    (lo[a] - o[a]) as f64 / d[a] as f64,
                    (hi[a] - o[a]) as f64 / d[a] as f64,
                );
                t0 = t0.max(p.min(q));
                t1 = t1.min(p.max(q));
            }
            if (t1 - t0).abs() < 1e-4 {
                continue;
            }
            let mut tn = [0.0; WIDTH];
            // SAFETY: scalar runs anywhere.
            let m = unsafe { Scalar::test(&node, &BoxRay::new(o, d), tmax, &mut tn) };
            assert_eq!(m & 1 != 0, t0 <= t1, "o {o:?} d {d:?} tmax {tmax}");
            assert_eq!(m & !1, 0, "empty lanes never hit");
        }
    }
}
