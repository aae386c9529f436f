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
//! distance enlarged as pbrt-v4 does (`Bounds3::IntersectP`, after Ize 2013, "Robust BVH
//! Ray Traversal") so rounding never culls a box the ray touches. pbrt multiplies each
//! node's exit distance by `1 + 2γ₃`; here the enlargement is folded into the far planes'
//! reciprocal once per ray ([`BoxRay::inv_far`], [`FAR_SCALE`]), which takes a multiply
//! off every node test's dependency chain, and the three axes are reduced as a tree
//! (`max(max(x, y), max(z, 0))`, `min(min(x, y), min(z, tmax))`) rather than a chain.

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

/// `1 + 2γ₄`, γₙ = nu/(1 − nu), u = 2⁻²⁴ (pbrt-v4's `gamma`): what the far planes'
/// reciprocal is scaled by ([`BoxRay::inv_far`]).
///
/// Why γ₄ where pbrt has γ₃: the computed exit distance `fl(fl(P − o) · fl(fl(1/d) · s))`
/// is at least `t_far · s · (1 − u)⁴` (four roundings: the reciprocal, its scaling, the
/// subtraction, the product), and the computed entry distance at most
/// `t_near · (1 + u)³`; a ray that touches the box (`t_near ≤ t_far`) keeps it when
/// `s ≥ (1 + u)³ / (1 − u)⁴ ≈ 1 + 7u`. `1 + 2γ₄` rounds to `1 + 8u` exactly, and
/// `(1 + 8u)(1 − u)⁴ > (1 + u)³`. The test `far_scale_covers_the_roundings` checks the
/// constant against that bound.
pub const FAR_SCALE: f32 =
    1.0 + 2.0 * (4.0 * f32::EPSILON * 0.5) / (1.0 - 4.0 * f32::EPSILON * 0.5);

/// Smallest direction component magnitude whose reciprocal is taken as is; smaller ones
/// (zero included) are replaced by this with their sign, as Embree's `rcp_safe`, so the
/// reciprocal is finite and `(plane − o) · inv` is never `0 · ∞ = NaN`.
const MIN_RCP_INPUT: f32 = 1e-18;

/// A ray prepared for box tests.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    pub o: [f32; 3],
    /// `1 / d` per axis (`rcp_dir`): scales the near planes.
    pub inv: [f32; 3],
    /// `inv · FAR_SCALE` per axis: scales the far planes, so the exit distance comes out
    /// enlarged without a multiply per node.
    pub inv_far: [f32; 3],
    /// Per axis, the index into [`Node8::bounds`] of the near plane (`2a` for a
    /// non-negative direction, `2a + 1` for a negative one); the far plane is the other.
    pub near: [usize; 3],
}

impl BoxRay {
    #[inline(always)]
    pub fn new(o: [f32; 3], d: [f32; 3]) -> BoxRay {
        let mut inv = [0.0; 3];
        let mut near = [0; 3];
        for a in 0..3 {
            inv[a] = rcp_dir(d[a]);
            near[a] = near_row(a, d[a]);
        }
        BoxRay {
            o,
            inv,
            inv_far: inv.map(|i| i * FAR_SCALE),
            near,
        }
    }
}

/// A ray prepared for the AVX node tests: [`BoxRay`]'s values, broadcast once per ray, and
/// the near and far rows addressed by byte offset, as Embree's `TravRay` keeps
/// `nearX`/`farX`, so a node test scales no index.
///
/// Why a type of its own rather than broadcasts of [`BoxRay`]'s fields: read from a
/// `BoxRay`, the compiler kept the struct in memory and re-read its scalars with loads that
/// straddle the stores that wrote them (no store-to-load forwarding) at every ray's start:
/// 5–7 % of the raw rate on cbox, whose rays visit few nodes (`docs/accel.md`, stop 32).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Ray8 {
    o: [std::arch::x86_64::__m256; 3],
    inv: [std::arch::x86_64::__m256; 3],
    inv_far: [std::arch::x86_64::__m256; 3],
    near_off: [usize; 3],
    far_off: [usize; 3],
}

#[cfg(target_arch = "x86_64")]
impl Ray8 {
    /// The same reciprocals and products as [`BoxRay::new`], bit for bit.
    ///
    /// # Safety
    /// The CPU must support AVX; inlined into AVX code only.
    #[inline(always)]
    unsafe fn new(o: [f32; 3], d: [f32; 3]) -> Ray8 {
        use std::arch::x86_64::*;
        let row = std::mem::size_of::<[f32; WIDTH]>();
        let (i0, i1, i2) = (rcp_dir(d[0]), rcp_dir(d[1]), rcp_dir(d[2]));
        let (n0, n1, n2) = (near_row(0, d[0]), near_row(1, d[1]), near_row(2, d[2]));
        // SAFETY: the caller's AVX contract.
        unsafe {
            let s = _mm256_set1_ps(FAR_SCALE);
            let inv = [_mm256_set1_ps(i0), _mm256_set1_ps(i1), _mm256_set1_ps(i2)];
            Ray8 {
                o: [
                    _mm256_set1_ps(o[0]),
                    _mm256_set1_ps(o[1]),
                    _mm256_set1_ps(o[2]),
                ],
                inv_far: [
                    _mm256_mul_ps(inv[0], s),
                    _mm256_mul_ps(inv[1], s),
                    _mm256_mul_ps(inv[2], s),
                ],
                inv,
                near_off: [n0 * row, n1 * row, n2 * row],
                far_off: [(n0 ^ 1) * row, (n1 ^ 1) * row, (n2 ^ 1) * row],
            }
        }
    }
}

/// The index into [`Node8::bounds`] of axis `a`'s near plane for direction component `d`:
/// the upper plane (`2a + 1`) where `d`'s sign bit is set, else the lower (`2a`). The
/// reciprocal's sign is the direction's sign bit (`rcp_dir` keeps it, −0 included), and
/// read from `d` the row choice, and so the first node's loads, do not wait for the
/// divisions (`docs/accel.md`, stop 32).
#[inline(always)]
fn near_row(a: usize, d: f32) -> usize {
    2 * a + usize::from(d.is_sign_negative())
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
    /// The ray as this implementation's test reads it.
    type Ray: Copy;

    /// Prepares a ray (origin, direction) for [`NodeTest::test`].
    ///
    /// # Safety
    /// As [`NodeTest::test`].
    unsafe fn prepare(o: [f32; 3], d: [f32; 3]) -> Self::Ray;

    /// Whether leaves of two packets are tested in one eight-lane pass
    /// ([`Tri4::hits8`](super::triangle::Tri4::hits8), AVX2) rather than two four-lane
    /// ones: the same bits either way, so this only picks the faster instructions.
    const LEAF8: bool = false;

    /// Writes each lane's entry distance `max(t_near, 0)` to `tnear` and returns the
    /// mask of lanes whose box the ray overlaps within `[0, tmax]`.
    ///
    /// # Safety
    /// The CPU must support the implementation's instructions ([`SimdPath::is_supported`]).
    unsafe fn test(node: &Node8, ray: &Self::Ray, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32;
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
    type Ray = BoxRay;
    #[inline(always)]
    unsafe fn prepare(o: [f32; 3], d: [f32; 3]) -> BoxRay {
        BoxRay::new(o, d)
    }
    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        let mut mask = 0;
        for (i, out) in tnear.iter_mut().enumerate() {
            let mut n = [0.0f32; 3];
            let mut f = [0.0f32; 3];
            for a in 0..3 {
                n[a] = (node.bounds[ray.near[a]][i] - ray.o[a]) * ray.inv[a];
                f[a] = (node.bounds[ray.near[a] ^ 1][i] - ray.o[a]) * ray.inv_far[a];
            }
            let tn = max_x86(max_x86(n[0], n[1]), max_x86(n[2], 0.0));
            let tf = min_x86(min_x86(f[0], f[1]), min_x86(f[2], tmax));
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
    type Ray = BoxRay;
    #[inline(always)]
    unsafe fn prepare(o: [f32; 3], d: [f32; 3]) -> BoxRay {
        BoxRay::new(o, d)
    }
    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &BoxRay, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64; loads are unaligned-tolerant; lanes in bounds.
        unsafe {
            let mut mask = 0u32;
            for half in 0..2 {
                let off = half * 4;
                let mut n = [_mm_setzero_ps(); 3];
                let mut f = [_mm_setzero_ps(); 3];
                for a in 0..3 {
                    let o = _mm_set1_ps(ray.o[a]);
                    let np = _mm_loadu_ps(node.bounds[ray.near[a]].as_ptr().add(off));
                    let fp = _mm_loadu_ps(node.bounds[ray.near[a] ^ 1].as_ptr().add(off));
                    n[a] = _mm_mul_ps(_mm_sub_ps(np, o), _mm_set1_ps(ray.inv[a]));
                    f[a] = _mm_mul_ps(_mm_sub_ps(fp, o), _mm_set1_ps(ray.inv_far[a]));
                }
                let tn = _mm_max_ps(_mm_max_ps(n[0], n[1]), _mm_max_ps(n[2], _mm_setzero_ps()));
                let tf = _mm_min_ps(_mm_min_ps(f[0], f[1]), _mm_min_ps(f[2], _mm_set1_ps(tmax)));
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
    ray: &Ray8,
    tmax: f32,
    tnear: &mut [f32; WIDTH],
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    // SAFETY: the caller checked AVX; `Node8` rows are 32-byte aligned arrays of 8, and
    // `near_off`/`far_off` are offsets of rows (`Ray8::new`).
    unsafe {
        let mut n = [_mm256_setzero_ps(); 3];
        let mut f = [_mm256_setzero_ps(); 3];
        let base = (node as *const Node8).cast::<u8>();
        for a in 0..3 {
            let np = _mm256_load_ps(base.add(ray.near_off[a]).cast::<f32>());
            let fp = _mm256_load_ps(base.add(ray.far_off[a]).cast::<f32>());
            n[a] = _mm256_mul_ps(_mm256_sub_ps(np, ray.o[a]), ray.inv[a]);
            f[a] = _mm256_mul_ps(_mm256_sub_ps(fp, ray.o[a]), ray.inv_far[a]);
        }
        let tn = _mm256_max_ps(
            _mm256_max_ps(n[0], n[1]),
            _mm256_max_ps(n[2], _mm256_setzero_ps()),
        );
        let tf = _mm256_min_ps(
            _mm256_min_ps(f[0], f[1]),
            _mm256_min_ps(f[2], _mm256_set1_ps(tmax)),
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
    unsafe fn test_avx2(node: &Node8, ray: &Ray8, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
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
    type Ray = Ray8;
    const LEAF8: bool = true;

    #[inline(always)]
    unsafe fn prepare(o: [f32; 3], d: [f32; 3]) -> Ray8 {
        // SAFETY: forwarded contract (AVX2 present).
        unsafe { Ray8::new(o, d) }
    }

    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &Ray8, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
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
    unsafe fn test_avx512(node: &Node8, ray: &Ray8, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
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
    type Ray = Ray8;

    #[inline(always)]
    unsafe fn prepare(o: [f32; 3], d: [f32; 3]) -> Ray8 {
        // SAFETY: forwarded contract (AVX-512 F + VL present).
        unsafe { Ray8::new(o, d) }
    }

    #[inline(always)]
    unsafe fn test(node: &Node8, ray: &Ray8, tmax: f32, tnear: &mut [f32; WIDTH]) -> u32 {
        // SAFETY: forwarded contract (AVX-512 F + VL present).
        unsafe { Avx512::test_avx512(node, ray, tmax, tnear) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    /// Node test of `path` on the ray `(o, d)`, prepared by that path.
    fn test_path(
        path: SimdPath,
        node: &Node8,
        o: [f32; 3],
        d: [f32; 3],
        tmax: f32,
        tn: &mut [f32; WIDTH],
    ) -> u32 {
        assert!(path.is_supported());
        // SAFETY: `path` is supported (asserted).
        unsafe {
            match path {
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => Avx512::test(node, &Avx512::prepare(o, d), tmax, tn),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => Avx2::test(node, &Avx2::prepare(o, d), tmax, tn),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Sse2 => Sse2::test(node, &Sse2::prepare(o, d), tmax, tn),
                _ => Scalar::test(node, &BoxRay::new(o, d), tmax, tn),
            }
        }
    }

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
            let tmax = if rng.random::<f32>() < 0.5 {
                f32::INFINITY
            } else {
                rng.random_range(0.0f32..4.0)
            };
            let mut want = [0.0; WIDTH];
            let m0 = test_path(SimdPath::Scalar, &node, o, d, tmax, &mut want);
            hits += m0.count_ones();
            for path in SimdPath::available() {
                let mut got = [0.0; WIDTH];
                let m = test_path(path, &node, o, d, tmax, &mut got);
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

    /// `FAR_SCALE` covers the roundings named in its doc: `s · (1 − u)⁴ ≥ (1 + u)³`, in
    /// f64 (exact enough: the terms differ at u², far above f64's rounding), and it is the
    /// f32 `1 + 8u` the derivation uses.
    #[test]
    fn far_scale_covers_the_roundings() {
        let u = f64::from(f32::EPSILON) * 0.5;
        let s = f64::from(FAR_SCALE);
        assert_eq!(s, 1.0 + 8.0 * u);
        assert!(s * (1.0 - u).powi(4) > (1.0 + u).powi(3));
        // pbrt's γ₃ factor, with its rounding counted, would not be enough here.
        let pbrt = 1.0 + 2.0 * (3.0 * u) / (1.0 - 3.0 * u);
        assert!(f64::from(pbrt as f32) * (1.0 - u).powi(4) < (1.0 + u).powi(3));
    }

    /// Boxes that a ray only grazes (entry equal to exit: the ray runs along a face or
    /// through an edge or corner, or the box is flat) are kept on every path: the
    /// enlargement of the exit distance covers the roundings of both distances.
    #[test]
    fn grazing_boxes_are_kept() {
        let mut rng = SmallRng::seed_from_u64(11);
        let mut kept = 0;
        for _ in 0..50_000 {
            // A box, a point on its boundary, and a ray through that point from outside.
            let lo = [0, 1, 2].map(|_| rng.random_range(-100.0f32..100.0));
            let ext = [0, 1, 2].map(|_| {
                if rng.random::<f32>() < 0.3 {
                    0.0
                } else {
                    rng.random_range(0.0f32..10.0)
                }
            });
            let hi = [0, 1, 2].map(|a| lo[a] + ext[a]);
            // A corner: the ray touches the box at one point (entry = exit exactly).
            let corner = [0, 1, 2].map(|a| if rng.random::<bool>() { lo[a] } else { hi[a] });
            let d = [0, 1, 2].map(|_| rng.random_range(-1.0f32..1.0));
            let back = rng.random_range(0.01f32..50.0);
            let o = [0, 1, 2].map(|a| corner[a] - back * d[a]);
            let mut node = Node8::EMPTY;
            node.set_box(0, lo, hi);
            for path in SimdPath::available() {
                let mut tn = [0.0; WIDTH];
                let m = test_path(path, &node, o, d, f32::INFINITY, &mut tn);
                // The origin was rounded when formed, so the exact ray may miss the corner
                // by that rounding; count only rays whose exact (f64) interval is
                // non-empty.
                let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
                for a in 0..3 {
                    let (p, q) = (
                        (f64::from(lo[a]) - f64::from(o[a])) / f64::from(d[a]),
                        (f64::from(hi[a]) - f64::from(o[a])) / f64::from(d[a]),
                    );
                    t0 = t0.max(p.min(q));
                    t1 = t1.min(p.max(q));
                }
                if t0 <= t1 {
                    assert_eq!(m & 1, 1, "{path:?}: grazing box culled, o {o:?} d {d:?}");
                    kept += 1;
                }
            }
        }
        assert!(
            kept > 5_000,
            "too few grazing rays ({kept}) to mean anything"
        );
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
