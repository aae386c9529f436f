//! Packet traversal of the 8-wide BVH: up to 16 rays at once, what Mitsuba 3's
//! `llvm_ad_rgb` variant gets from Embree's `rtcIntersect16` / `rtcOccluded16`
//! (mitsuba `src/render/scene_embree.inl`) for its 16-lane wavefronts.
//!
//! Depth-first over the nodes with a stack of `(node, ray mask)` (Wald et al. 2001,
//! "Interactive Rendering with Coherent Ray Tracing"; Embree's `BVHNIntersectorKHybrid`
//! without its single-ray switch): at a node each of the eight child boxes is tested
//! against all active rays in one 16-lane pass (one box vs 16 rays per vector op on
//! AVX-512, two 8-lane halves on AVX2); the children hit by any ray are pushed with the
//! mask of the rays that hit them, nearest first by the entry distance of the first ray
//! that hits them; a popped entry drops the rays whose closest hit so far lies before
//! their own entry distance (kept per lane on the stack). At a leaf each triangle is
//! tested against the entry's rays in one pass. On trees over 1 MiB the hit children's
//! lines are prefetched as in the single-ray traversal (`PREFETCH`), and the rays handed to
//! the single-ray traversal take the same choice.
//!
//! **Bit for bit the single-ray answer.** Per lane the box test is [`NodeTest`]'s slab
//! arithmetic (the near plane picked by the lane's direction sign, then subtract,
//! multiply, the far planes by the reciprocal scaled by [`FAR_SCALE`], x86 `max`/`min`
//! reduced as a tree, an ordered `≤`) and the triangle
//! test is [`Tri::hit`]'s (same operations in the same order, no fused multiply-add), so
//! a lane sees the same candidate triangles with the same distances and barycentrics as
//! [`closest`](super::traverse::closest) does; with the canonical tie-break
//! ([`super::traverse`]: lexicographic minimum of `(t, leaf-order index)`) the visiting
//! order cannot change which one is reported. Occlusion is "some candidate has
//! `0 ≤ t < tmax`", which no order changes either; a ray leaves the packet at its first hit.
//!
//! [`NodeTest`]: super::simd::NodeTest
//! [`Tri::hit`]: super::triangle::Tri::hit

use super::node::{LEAF_BIT, Node8, WIDTH, leaf_range};
use super::simd::{FAR_SCALE, NodeTest, rcp_dir};
use super::traverse::{self, Best, CULL_SCALE, Entry};
use super::triangle::Tri4;
use std::mem::MaybeUninit;

/// Rays per packet: Embree's widest (`rtcIntersect16`), one AVX-512 register of f32.
pub const LANES: usize = 16;

/// Up to [`LANES`] rays in BVH space as structure-of-arrays (`[component][lane]`); which
/// lanes are live is the caller's mask, the others are ignored.
#[derive(Clone, Copy, Debug)]
pub struct Packet {
    pub o: [[f32; LANES]; 3],
    pub d: [[f32; LANES]; 3],
    pub tmax: [f32; LANES],
}

impl Packet {
    pub const EMPTY: Packet = Packet {
        o: [[0.0; LANES]; 3],
        d: [[1.0; LANES]; 3],
        tmax: [0.0; LANES],
    };

    /// Sets lane `i` to the ray `o + t·d`, `0 ≤ t < tmax`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, o: [f32; 3], d: [f32; 3], tmax: f32) {
        for a in 0..3 {
            self.o[a][i] = o[a];
            self.d[a][i] = d[a];
        }
        self.tmax[i] = tmax;
    }
}

/// What [`WideBvh::closest_packet`](super::WideBvh::closest_packet) reports: the mask of
/// lanes with a hit and, per hit lane, what [`WideBvh::closest`](super::WideBvh::closest)
/// reports for that ray (distance, leaf-order index, barycentrics).
#[derive(Clone, Copy, Debug)]
pub struct PacketHits {
    pub mask: u32,
    pub t: [f32; LANES],
    pub id: [u32; LANES],
    pub u: [f32; LANES],
    pub v: [f32; LANES],
}

/// Sixteen f32 lanes and the operations the packet tests need, each with the x86
/// semantics the single-ray paths use (so every implementation gives the same bits).
/// Masks are `u32` with bit `i` for lane `i`.
pub(super) trait Lanes: Copy {
    /// Sixteen u32 lanes (the best hit's index).
    type I: Copy;
    unsafe fn splat(x: f32) -> Self;
    unsafe fn load(a: &[f32; LANES]) -> Self;
    unsafe fn store(self, a: &mut [f32; LANES]);
    unsafe fn add(self, b: Self) -> Self;
    unsafe fn sub(self, b: Self) -> Self;
    unsafe fn mul(self, b: Self) -> Self;
    unsafe fn div(self, b: Self) -> Self;
    /// `self > b ? self : b` (`maxps`).
    unsafe fn max(self, b: Self) -> Self;
    /// `self < b ? self : b` (`minps`).
    unsafe fn min(self, b: Self) -> Self;
    /// Ordered `≤`, `<`, `≥`, `==` (false on NaN).
    unsafe fn le(self, b: Self) -> u32;
    unsafe fn lt(self, b: Self) -> u32;
    unsafe fn ge(self, b: Self) -> u32;
    unsafe fn eq(self, b: Self) -> u32;
    /// Unordered `≠ 0` (true on NaN, as the scalar `inv_det != 0.0`).
    unsafe fn ne_zero(self) -> u32;
    /// Lanes where the sign bit of `a | b | c` is set.
    unsafe fn sign3(a: Self, b: Self, c: Self) -> u32;
    /// Lanes whose sign bit is set (−0 included): [`Lanes::sign3`] of the one value.
    #[inline(always)]
    unsafe fn sign(self) -> u32 {
        // SAFETY: the caller's.
        unsafe { Self::sign3(self, self, self) }
    }
    /// `m ? a : b` per lane.
    unsafe fn select(m: u32, a: Self, b: Self) -> Self;
    unsafe fn isplat(x: u32) -> Self::I;
    /// Unsigned `a < b`.
    unsafe fn ilt(a: Self::I, b: Self::I) -> u32;
    unsafe fn iselect(m: u32, a: Self::I, b: Self::I) -> Self::I;
    unsafe fn istore(a: Self::I, out: &mut [u32; LANES]);
    unsafe fn iload(a: &[u32; LANES]) -> Self::I;
}

/// Plain arrays, lane by lane: compiled under AVX2 (two 8-lane halves), SSE2 or for any
/// other architecture; the compiler vectorizes the loops (never contracting to FMA).
#[derive(Clone, Copy)]
pub(super) struct Portable([f32; LANES]);

#[inline(always)]
fn mask_of(f: impl Fn(usize) -> bool) -> u32 {
    let mut m = 0;
    for i in 0..LANES {
        m |= u32::from(f(i)) << i;
    }
    m
}

impl Lanes for Portable {
    type I = [u32; LANES];
    #[inline(always)]
    unsafe fn splat(x: f32) -> Self {
        Portable([x; LANES])
    }
    #[inline(always)]
    unsafe fn load(a: &[f32; LANES]) -> Self {
        Portable(*a)
    }
    #[inline(always)]
    unsafe fn store(self, a: &mut [f32; LANES]) {
        *a = self.0;
    }
    #[inline(always)]
    unsafe fn add(self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] + b.0[i]))
    }
    #[inline(always)]
    unsafe fn sub(self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] - b.0[i]))
    }
    #[inline(always)]
    unsafe fn mul(self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] * b.0[i]))
    }
    #[inline(always)]
    unsafe fn div(self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] / b.0[i]))
    }
    #[inline(always)]
    unsafe fn max(self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| {
            if self.0[i] > b.0[i] {
                self.0[i]
            } else {
                b.0[i]
            }
        }))
    }
    #[inline(always)]
    unsafe fn min(self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| {
            if self.0[i] < b.0[i] {
                self.0[i]
            } else {
                b.0[i]
            }
        }))
    }
    #[inline(always)]
    unsafe fn le(self, b: Self) -> u32 {
        mask_of(|i| self.0[i] <= b.0[i])
    }
    #[inline(always)]
    unsafe fn lt(self, b: Self) -> u32 {
        mask_of(|i| self.0[i] < b.0[i])
    }
    #[inline(always)]
    unsafe fn ge(self, b: Self) -> u32 {
        mask_of(|i| self.0[i] >= b.0[i])
    }
    #[inline(always)]
    unsafe fn eq(self, b: Self) -> u32 {
        mask_of(|i| self.0[i] == b.0[i])
    }
    #[inline(always)]
    unsafe fn ne_zero(self) -> u32 {
        mask_of(|i| self.0[i] != 0.0)
    }
    #[inline(always)]
    unsafe fn sign3(a: Self, b: Self, c: Self) -> u32 {
        mask_of(|i| (a.0[i].to_bits() | b.0[i].to_bits() | c.0[i].to_bits()) >> 31 != 0)
    }
    #[inline(always)]
    unsafe fn select(m: u32, a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| {
            if m >> i & 1 != 0 { a.0[i] } else { b.0[i] }
        }))
    }
    #[inline(always)]
    unsafe fn isplat(x: u32) -> Self::I {
        [x; LANES]
    }
    #[inline(always)]
    unsafe fn ilt(a: Self::I, b: Self::I) -> u32 {
        mask_of(|i| a[i] < b[i])
    }
    #[inline(always)]
    unsafe fn iselect(m: u32, a: Self::I, b: Self::I) -> Self::I {
        std::array::from_fn(|i| if m >> i & 1 != 0 { a[i] } else { b[i] })
    }
    #[inline(always)]
    unsafe fn istore(a: Self::I, out: &mut [u32; LANES]) {
        *out = a;
    }
    #[inline(always)]
    unsafe fn iload(a: &[u32; LANES]) -> Self::I {
        *a
    }
}

/// One AVX-512 register per 16 lanes, compares straight into mask registers. The
/// operations are the portable ones' (`vmaxps`/`vminps` are `maxps`/`minps`), so the
/// same bits; only AVX-512 F instructions.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Avx512(std::arch::x86_64::__m512);

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Avx512, LANES, Lanes};
    use std::arch::x86_64::*;

    // SAFETY (every method): the caller runs with AVX-512 F (the `Lanes` contract of this
    // type: only the AVX-512 instantiation uses it); loads and stores are unaligned ones
    // of whole 16-lane arrays.
    impl Lanes for Avx512 {
        type I = __m512i;
        #[inline(always)]
        unsafe fn splat(x: f32) -> Self {
            unsafe { Avx512(_mm512_set1_ps(x)) }
        }
        #[inline(always)]
        unsafe fn load(a: &[f32; LANES]) -> Self {
            unsafe { Avx512(_mm512_loadu_ps(a.as_ptr())) }
        }
        #[inline(always)]
        unsafe fn store(self, a: &mut [f32; LANES]) {
            unsafe { _mm512_storeu_ps(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        unsafe fn add(self, b: Self) -> Self {
            unsafe { Avx512(_mm512_add_ps(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn sub(self, b: Self) -> Self {
            unsafe { Avx512(_mm512_sub_ps(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn mul(self, b: Self) -> Self {
            unsafe { Avx512(_mm512_mul_ps(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn div(self, b: Self) -> Self {
            unsafe { Avx512(_mm512_div_ps(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn max(self, b: Self) -> Self {
            unsafe { Avx512(_mm512_max_ps(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn min(self, b: Self) -> Self {
            unsafe { Avx512(_mm512_min_ps(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn le(self, b: Self) -> u32 {
            unsafe { u32::from(_mm512_cmp_ps_mask::<_CMP_LE_OQ>(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn lt(self, b: Self) -> u32 {
            unsafe { u32::from(_mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn ge(self, b: Self) -> u32 {
            unsafe { u32::from(_mm512_cmp_ps_mask::<_CMP_GE_OQ>(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn eq(self, b: Self) -> u32 {
            unsafe { u32::from(_mm512_cmp_ps_mask::<_CMP_EQ_OQ>(self.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn ne_zero(self) -> u32 {
            unsafe {
                u32::from(_mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(
                    self.0,
                    _mm512_setzero_ps(),
                ))
            }
        }
        #[inline(always)]
        unsafe fn sign3(a: Self, b: Self, c: Self) -> u32 {
            unsafe {
                let bits = _mm512_or_si512(
                    _mm512_or_si512(_mm512_castps_si512(a.0), _mm512_castps_si512(b.0)),
                    _mm512_castps_si512(c.0),
                );
                u32::from(_mm512_cmplt_epi32_mask(bits, _mm512_setzero_si512()))
            }
        }
        #[inline(always)]
        unsafe fn select(m: u32, a: Self, b: Self) -> Self {
            unsafe { Avx512(_mm512_mask_blend_ps(m as u16, b.0, a.0)) }
        }
        #[inline(always)]
        unsafe fn isplat(x: u32) -> Self::I {
            unsafe { _mm512_set1_epi32(x as i32) }
        }
        #[inline(always)]
        unsafe fn ilt(a: Self::I, b: Self::I) -> u32 {
            unsafe { u32::from(_mm512_cmplt_epu32_mask(a, b)) }
        }
        #[inline(always)]
        unsafe fn iselect(m: u32, a: Self::I, b: Self::I) -> Self::I {
            unsafe { _mm512_mask_blend_epi32(m as u16, b, a) }
        }
        #[inline(always)]
        unsafe fn istore(a: Self::I, out: &mut [u32; LANES]) {
            unsafe { _mm512_storeu_epi32(out.as_mut_ptr() as *mut i32, a) }
        }
        #[inline(always)]
        unsafe fn iload(a: &[u32; LANES]) -> Self::I {
            unsafe { _mm512_loadu_epi32(a.as_ptr() as *const i32) }
        }
    }
}

/// Two AVX2 registers per 16 lanes (lanes 0–7 and 8–15): the portable lanes' operations
/// spelled as intrinsics, since the compiler turns the portable `u32` masks into lane-by-lane
/// code (`vmovmskpd` of single lanes, shuffles). `maxps`/`minps` and the ordered compares are
/// the portable ones' semantics, so the same bits; no FMA.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Avx2(std::arch::x86_64::__m256, std::arch::x86_64::__m256);

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Avx2, LANES, Lanes};
    use std::arch::x86_64::*;

    /// `m`'s low and high eight bits as all-ones / all-zero 32-bit lanes.
    #[inline(always)]
    unsafe fn expand(m: u32) -> (__m256, __m256) {
        unsafe {
            let v = _mm256_set1_epi32(m as i32);
            let lo = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
            let hi = _mm256_setr_epi32(256, 512, 1024, 2048, 4096, 8192, 16384, 32768);
            (
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(v, lo), lo)),
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(v, hi), hi)),
            )
        }
    }

    /// The sign bits of two halves as one 16-bit mask.
    #[inline(always)]
    unsafe fn bits(lo: __m256, hi: __m256) -> u32 {
        unsafe { (_mm256_movemask_ps(lo) as u32) | (_mm256_movemask_ps(hi) as u32) << 8 }
    }

    /// Compare `P` of both halves as a 16-bit mask.
    #[inline(always)]
    unsafe fn cmp<const P: i32>(a: Avx2, b: Avx2) -> u32 {
        unsafe { bits(_mm256_cmp_ps::<P>(a.0, b.0), _mm256_cmp_ps::<P>(a.1, b.1)) }
    }

    macro_rules! both {
        ($f:ident, $a:expr, $b:expr) => {
            Avx2($f($a.0, $b.0), $f($a.1, $b.1))
        };
    }

    // SAFETY (every method): the caller runs with AVX2 (the `Lanes` contract of this type:
    // only the AVX2 instantiation uses it); loads and stores are unaligned ones of whole
    // 16-lane arrays.
    impl Lanes for Avx2 {
        type I = (__m256i, __m256i);
        #[inline(always)]
        unsafe fn splat(x: f32) -> Self {
            unsafe { Avx2(_mm256_set1_ps(x), _mm256_set1_ps(x)) }
        }
        #[inline(always)]
        unsafe fn load(a: &[f32; LANES]) -> Self {
            unsafe {
                Avx2(
                    _mm256_loadu_ps(a.as_ptr()),
                    _mm256_loadu_ps(a.as_ptr().add(8)),
                )
            }
        }
        #[inline(always)]
        unsafe fn store(self, a: &mut [f32; LANES]) {
            unsafe {
                _mm256_storeu_ps(a.as_mut_ptr(), self.0);
                _mm256_storeu_ps(a.as_mut_ptr().add(8), self.1);
            }
        }
        #[inline(always)]
        unsafe fn add(self, b: Self) -> Self {
            unsafe { both!(_mm256_add_ps, self, b) }
        }
        #[inline(always)]
        unsafe fn sub(self, b: Self) -> Self {
            unsafe { both!(_mm256_sub_ps, self, b) }
        }
        #[inline(always)]
        unsafe fn mul(self, b: Self) -> Self {
            unsafe { both!(_mm256_mul_ps, self, b) }
        }
        #[inline(always)]
        unsafe fn div(self, b: Self) -> Self {
            unsafe { both!(_mm256_div_ps, self, b) }
        }
        #[inline(always)]
        unsafe fn max(self, b: Self) -> Self {
            unsafe { both!(_mm256_max_ps, self, b) }
        }
        #[inline(always)]
        unsafe fn min(self, b: Self) -> Self {
            unsafe { both!(_mm256_min_ps, self, b) }
        }
        #[inline(always)]
        unsafe fn le(self, b: Self) -> u32 {
            unsafe { cmp::<_CMP_LE_OQ>(self, b) }
        }
        #[inline(always)]
        unsafe fn lt(self, b: Self) -> u32 {
            unsafe { cmp::<_CMP_LT_OQ>(self, b) }
        }
        #[inline(always)]
        unsafe fn ge(self, b: Self) -> u32 {
            unsafe { cmp::<_CMP_GE_OQ>(self, b) }
        }
        #[inline(always)]
        unsafe fn eq(self, b: Self) -> u32 {
            unsafe { cmp::<_CMP_EQ_OQ>(self, b) }
        }
        #[inline(always)]
        unsafe fn ne_zero(self) -> u32 {
            unsafe { cmp::<_CMP_NEQ_UQ>(self, Self::splat(0.0)) }
        }
        #[inline(always)]
        unsafe fn sign3(a: Self, b: Self, c: Self) -> u32 {
            unsafe {
                bits(
                    _mm256_or_ps(_mm256_or_ps(a.0, b.0), c.0),
                    _mm256_or_ps(_mm256_or_ps(a.1, b.1), c.1),
                )
            }
        }
        #[inline(always)]
        unsafe fn select(m: u32, a: Self, b: Self) -> Self {
            unsafe {
                let (lo, hi) = expand(m);
                Avx2(
                    _mm256_blendv_ps(b.0, a.0, lo),
                    _mm256_blendv_ps(b.1, a.1, hi),
                )
            }
        }
        #[inline(always)]
        unsafe fn isplat(x: u32) -> Self::I {
            unsafe { (_mm256_set1_epi32(x as i32), _mm256_set1_epi32(x as i32)) }
        }
        #[inline(always)]
        unsafe fn ilt(a: Self::I, b: Self::I) -> u32 {
            unsafe {
                // Unsigned `<` as signed `>` with the sign bits flipped.
                let s = _mm256_set1_epi32(i32::MIN);
                let lt = |x: __m256i, y: __m256i| {
                    _mm256_castsi256_ps(_mm256_cmpgt_epi32(
                        _mm256_xor_si256(y, s),
                        _mm256_xor_si256(x, s),
                    ))
                };
                bits(lt(a.0, b.0), lt(a.1, b.1))
            }
        }
        #[inline(always)]
        unsafe fn iselect(m: u32, a: Self::I, b: Self::I) -> Self::I {
            unsafe {
                let (lo, hi) = expand(m);
                let sel = |x: __m256i, y: __m256i, k: __m256| {
                    _mm256_castps_si256(_mm256_blendv_ps(
                        _mm256_castsi256_ps(y),
                        _mm256_castsi256_ps(x),
                        k,
                    ))
                };
                (sel(a.0, b.0, lo), sel(a.1, b.1, hi))
            }
        }
        #[inline(always)]
        unsafe fn istore(a: Self::I, out: &mut [u32; LANES]) {
            unsafe {
                _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, a.0);
                _mm256_storeu_si256(out.as_mut_ptr().add(8) as *mut __m256i, a.1);
            }
        }
        #[inline(always)]
        unsafe fn iload(a: &[u32; LANES]) -> Self::I {
            unsafe {
                (
                    _mm256_loadu_si256(a.as_ptr() as *const __m256i),
                    _mm256_loadu_si256(a.as_ptr().add(8) as *const __m256i),
                )
            }
        }
    }
}

/// `a·b[0] + a·b[1] + a·b[2]` per lane, summed left to right (the single-ray test's order).
#[inline(always)]
unsafe fn dot3<L: Lanes>(ax: L, ay: L, az: L, b: [f32; 3]) -> L {
    // SAFETY: the caller's `Lanes` contract.
    unsafe {
        ax.mul(L::splat(b[0]))
            .add(ay.mul(L::splat(b[1])))
            .add(az.mul(L::splat(b[2])))
    }
}

/// The rays of a packet prepared for the box and triangle tests.
struct Rays<L: Lanes> {
    o: [L; 3],
    d: [L; 3],
    inv: [L; 3],
    /// `inv · FAR_SCALE`, as [`BoxRay::inv_far`](super::simd::BoxRay::inv_far).
    inv_far: [L; 3],
    /// Per axis, the lanes whose direction has its sign bit set (near plane = upper
    /// bound): the single-ray rule ([`BoxRay::near`](super::simd::BoxRay::near)), read
    /// from the direction rather than its reciprocal, so it waits on no division.
    neg: [u32; 3],
}

impl<L: Lanes> Rays<L> {
    /// Each lane's [`BoxRay`](super::simd::BoxRay): the reciprocal directions in one loop over the lanes (the
    /// compiler vectorizes it in the instantiation: the same IEEE division per lane as
    /// [`rcp_dir`]), the near-plane masks from the directions' sign bits.
    #[inline(always)]
    unsafe fn new(p: &Packet) -> Self {
        let mut inv = [[0.0f32; LANES]; 3];
        for (ia, da) in inv.iter_mut().zip(&p.d) {
            for (i, d) in ia.iter_mut().zip(da) {
                *i = rcp_dir(*d);
            }
        }
        // SAFETY: the caller's `Lanes` contract.
        unsafe {
            let inv = [L::load(&inv[0]), L::load(&inv[1]), L::load(&inv[2])];
            let s = L::splat(FAR_SCALE);
            // Spelled out: `array::map` with these closures stays an out-of-line call.
            let d = [L::load(&p.d[0]), L::load(&p.d[1]), L::load(&p.d[2])];
            Rays {
                o: [L::load(&p.o[0]), L::load(&p.o[1]), L::load(&p.o[2])],
                neg: [d[0].sign(), d[1].sign(), d[2].sign()],
                d,
                inv_far: [inv[0].mul(s), inv[1].mul(s), inv[2].mul(s)],
                inv,
            }
        }
    }

    /// Child `j`'s box against the rays of `mask`: the lanes that hit it within
    /// `[0, tmax]` and every lane's entry distance — per lane the single-ray slab test.
    #[inline(always)]
    unsafe fn test_box(&self, node: &Node8, j: usize, tmax: L, mask: u32) -> (u32, L) {
        // SAFETY: the caller's `Lanes` contract.
        unsafe {
            let mut n = [L::splat(0.0); 3];
            let mut f = [L::splat(0.0); 3];
            for a in 0..3 {
                let lo = L::splat(node.bounds[2 * a][j]);
                let hi = L::splat(node.bounds[2 * a + 1][j]);
                let near = L::select(self.neg[a], hi, lo);
                let far = L::select(self.neg[a], lo, hi);
                n[a] = near.sub(self.o[a]).mul(self.inv[a]);
                f[a] = far.sub(self.o[a]).mul(self.inv_far[a]);
            }
            let tn = n[0].max(n[1]).max(n[2].max(L::splat(0.0)));
            let tf = f[0].min(f[1]).min(f[2].min(tmax));
            (tn.le(tf) & mask, tn)
        }
    }

    /// Triangle `k` of packet `p` against every lane: `[`Tri::hit`]`'s operations per
    /// lane; returns the lanes hit with `0 ≤ t` and `t ≤ tmax` (or `t < tmax` if
    /// `STRICT`) and `(t, u, v)`.
    ///
    /// [`Tri::hit`]: super::triangle::Tri::hit
    #[inline(always)]
    unsafe fn test_tri<const STRICT: bool>(&self, p: &Tri4, k: usize, tmax: L) -> (u32, L, L, L) {
        let tri = p.get(k);
        // SAFETY: the caller's `Lanes` contract. No closures here: a closure does not
        // inherit the caller's target features, so the AVX instantiations would call it
        // (and the intrinsics in it) out of line.
        unsafe {
            let [dx, dy, dz] = self.d;
            let cx = L::splat(tri.v0[0]).sub(self.o[0]);
            let cy = L::splat(tri.v0[1]).sub(self.o[1]);
            let cz = L::splat(tri.v0[2]).sub(self.o[2]);
            // r = d × c
            let rx = dy.mul(cz).sub(dz.mul(cy));
            let ry = dz.mul(cx).sub(dx.mul(cz));
            let rz = dx.mul(cy).sub(dy.mul(cx));
            let ng = tri.ng;
            let det = dot3(dx, dy, dz, ng);
            let inv_det = L::splat(1.0).div(det);
            let u = dot3(rx, ry, rz, tri.e2).mul(inv_det);
            let v = dot3(rx, ry, rz, tri.e1).mul(inv_det);
            let w = L::splat(1.0).sub(u).sub(v);
            let t = dot3(cx, cy, cz, ng).mul(inv_det);
            let range = if STRICT { t.lt(tmax) } else { t.le(tmax) };
            let m = inv_det.ne_zero() & !L::sign3(u, v, w) & t.ge(L::splat(0.0));
            let m = m & range;
            (m, t, u, v)
        }
    }
}

/// Closest hits of the rays in `active` (see the module docs).
///
/// # Safety
/// `L`'s and `T`'s instructions must be supported; the stacks hold `stack_len(depth)`
/// entries; `nodes` and `tris` come from one build.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) unsafe fn closest<L: Lanes, T: NodeTest, const PREFETCH: bool>(
    nodes: &[Node8],
    tris: &[Tri4],
    p: &Packet,
    active: u32,
    switch: u32,
    tn_stack: &mut [MaybeUninit<[f32; LANES]>],
    cm_stack: &mut [MaybeUninit<(u32, u32)>],
    single: &mut [MaybeUninit<Entry>],
) -> PacketHits {
    // SAFETY: the caller's contract; stack indices stay below `stack_len` (at most
    // `WIDTH − 1` pushes per level, as in the single-ray traversal).
    unsafe {
        let rays = Rays::<L>::new(p);
        let mut tbest = L::load(&p.tmax);
        // Boxes are entered up to `tbest · CULL_SCALE`, as in `traverse::closest`.
        let cull = L::splat(CULL_SCALE);
        let mut tcull = tbest.mul(cull);
        // The canonical tie-break as in `traverse::closest`: `best` starts at 0 so that no
        // hit at exactly a ray's own `tmax` is taken.
        let mut best = L::isplat(0);
        let (mut bu, mut bv) = (L::splat(0.0), L::splat(0.0));
        let mut found = 0u32;
        let mut sp = 0usize;
        let (mut cur, mut cmask) = (0u32, active);
        let mut tns = [[0.0f32; LANES]; WIDTH];
        'walk: while cmask != 0 {
            if cmask.count_ones() <= switch {
                // Few rays left in this subtree: each goes on alone from here, with its
                // closest hit so far (Embree's hybrid switch).
                let (mut ta, mut ia, mut ua, mut va) =
                    ([0.0; LANES], [0; LANES], [0.0; LANES], [0.0; LANES]);
                tbest.store(&mut ta);
                L::istore(best, &mut ia);
                bu.store(&mut ua);
                bv.store(&mut va);
                let mut m = cmask;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let b = traverse::closest_from::<T, PREFETCH>(
                        nodes,
                        tris,
                        cur,
                        [p.o[0][i], p.o[1][i], p.o[2][i]],
                        [p.d[0][i], p.d[1][i], p.d[2][i]],
                        Best {
                            t: ta[i],
                            id: ia[i],
                            found: found >> i & 1 != 0,
                            uv: [ua[i], va[i]],
                        },
                        single,
                    );
                    (ta[i], ia[i], ua[i], va[i]) = (b.t, b.id, b.uv[0], b.uv[1]);
                    found |= u32::from(b.found) << i;
                }
                tbest = L::load(&ta);
                best = L::iload(&ia);
                bu = L::load(&ua);
                bv = L::load(&va);
                tcull = tbest.mul(cull);
            } else if cur & LEAF_BIT == 0 {
                let node = nodes.get_unchecked(cur as usize);
                let lead = cmask.trailing_zeros() as usize;
                let mut masks = [0u32; WIDTH];
                let mut keys = [0.0f32; WIDTH];
                let mut order = [0usize; WIDTH];
                let mut n = 0;
                let mut hit = 0u32;
                for j in 0..WIDTH {
                    // Empty lanes (lower +∞, upper −∞) never hit: skip their test.
                    if node.bounds[0][j] > node.bounds[1][j] {
                        continue;
                    }
                    let (m, tn) = rays.test_box(node, j, tcull, cmask);
                    if m == 0 {
                        continue;
                    }
                    tn.store(&mut tns[j]);
                    masks[j] = m;
                    hit |= 1 << j;
                    // Near to far by the first active ray's entry distance (the lowest
                    // lane hitting the box where that ray misses it).
                    let k = if m >> lead & 1 != 0 {
                        lead
                    } else {
                        m.trailing_zeros() as usize
                    };
                    keys[j] = tns[j][k];
                    // Insertion by key (stable).
                    let mut q = n;
                    while q > 0 && keys[order[q - 1]] > keys[j] {
                        order[q] = order[q - 1];
                        q -= 1;
                    }
                    order[q] = j;
                    n += 1;
                }
                if PREFETCH {
                    traverse::prefetch_children(nodes, tris, node, hit);
                }
                if n == 0 {
                    // Fall through to the pop.
                } else {
                    for &j in order[1..n].iter().rev() {
                        tn_stack.get_unchecked_mut(sp).write(tns[j]);
                        cm_stack
                            .get_unchecked_mut(sp)
                            .write((node.child[j], masks[j]));
                        sp += 1;
                    }
                    (cur, cmask) = (node.child[order[0]], masks[order[0]]);
                    continue 'walk;
                }
            } else {
                let (first, count) = leaf_range(cur);
                for k in 0..count {
                    let pk = tris.get_unchecked((first + k / 4) as usize);
                    let (m, t, u, v) = rays.test_tri::<false>(pk, (k % 4) as usize, tbest);
                    let m = m & cmask;
                    if m == 0 {
                        continue;
                    }
                    let id = L::isplat(4 * first + k);
                    let take = m & (t.lt(tbest) | (t.eq(tbest) & L::ilt(id, best)));
                    if take != 0 {
                        tbest = L::select(take, t, tbest);
                        best = L::iselect(take, id, best);
                        bu = L::select(take, u, bu);
                        bv = L::select(take, v, bv);
                        found |= take;
                    }
                }
                tcull = tbest.mul(cull);
            }
            // Pop the next entry with a ray that can still find a closer hit in it.
            loop {
                if sp == 0 {
                    break 'walk;
                }
                sp -= 1;
                let tn = L::load(tn_stack.get_unchecked(sp).assume_init_ref());
                let (c, m) = cm_stack.get_unchecked(sp).assume_init();
                let m = m & tn.le(tcull);
                if m != 0 {
                    (cur, cmask) = (c, m);
                    break;
                }
            }
        }
        let mut h = PacketHits {
            mask: found,
            t: [0.0; LANES],
            id: [0; LANES],
            u: [0.0; LANES],
            v: [0.0; LANES],
        };
        tbest.store(&mut h.t);
        L::istore(best, &mut h.id);
        bu.store(&mut h.u);
        bv.store(&mut h.v);
        h
    }
}

/// The lanes of `active` that hit some triangle with `0 ≤ t < tmax`.
///
/// # Safety
/// As [`closest`] (one stack of `(node, mask)`).
#[inline(always)]
pub(super) unsafe fn occluded<L: Lanes, T: NodeTest, const PREFETCH: bool>(
    nodes: &[Node8],
    tris: &[Tri4],
    p: &Packet,
    active: u32,
    switch: u32,
    cm_stack: &mut [MaybeUninit<(u32, u32)>],
    single: &mut [MaybeUninit<u32>],
) -> u32 {
    // SAFETY: as in `closest`.
    unsafe {
        let rays = Rays::<L>::new(p);
        let tmax = L::load(&p.tmax);
        let mut live = active;
        let mut sp = 0usize;
        let (mut cur, mut cmask) = (0u32, active);
        'walk: while live != 0 {
            if cmask.count_ones() <= switch {
                let mut m = cmask;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if traverse::occluded_from::<T, PREFETCH>(
                        nodes,
                        tris,
                        cur,
                        [p.o[0][i], p.o[1][i], p.o[2][i]],
                        [p.d[0][i], p.d[1][i], p.d[2][i]],
                        p.tmax[i],
                        single,
                    ) {
                        live &= !(1 << i);
                    }
                }
            } else if cur & LEAF_BIT == 0 {
                let node = nodes.get_unchecked(cur as usize);
                let mut next = None;
                let mut hit = 0u32;
                for j in 0..WIDTH {
                    if node.bounds[0][j] > node.bounds[1][j] {
                        continue;
                    }
                    let (m, _) = rays.test_box(node, j, tmax, cmask);
                    if m == 0 {
                        continue;
                    }
                    hit |= 1 << j;
                    // Any order finds the same answer; lane order, as single-ray.
                    if next.is_none() {
                        next = Some((node.child[j], m));
                    } else {
                        cm_stack.get_unchecked_mut(sp).write((node.child[j], m));
                        sp += 1;
                    }
                }
                if PREFETCH {
                    traverse::prefetch_children(nodes, tris, node, hit);
                }
                if let Some(n) = next {
                    (cur, cmask) = n;
                    continue 'walk;
                }
            } else {
                let (first, count) = leaf_range(cur);
                for k in 0..count {
                    let pk = tris.get_unchecked((first + k / 4) as usize);
                    let (m, ..) = rays.test_tri::<true>(pk, (k % 4) as usize, tmax);
                    let m = m & cmask;
                    live &= !m;
                    cmask &= !m;
                    if cmask == 0 {
                        break;
                    }
                }
            }
            loop {
                if sp == 0 || live == 0 {
                    break 'walk;
                }
                sp -= 1;
                let (c, m) = cm_stack.get_unchecked(sp).assume_init();
                let m = m & live;
                if m != 0 {
                    (cur, cmask) = (c, m);
                    break;
                }
            }
        }
        active & !live
    }
}
