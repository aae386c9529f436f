//! The wide BVH's ray–triangle test: Möller & Trumbore 1997 ("Fast, Minimum Storage
//! Ray/Triangle Intersection") in the precomputed-normal form of madmann91's `bvh` v2
//! (`tri.h`), which is also what obvhs' `RtTriangle::intersect` computes — term for term,
//! in the same order, so `wide` and `cwbvh` report the same distance for the same
//! triangle and differ only in which of two coincident hits their traversal finds first.
//!
//! Scalar f32 without fused multiply-add: the same bits on every CPU and SIMD path.

/// A triangle as the test wants it: `v0`, `e1 = v0 − v1`, `e2 = v2 − v0`,
/// `ng = e1 × e2` (48 bytes, in BVH leaf order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tri {
    pub v0: [f32; 3],
    pub e1: [f32; 3],
    pub e2: [f32; 3],
    pub ng: [f32; 3],
}

#[inline(always)]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `(x·x' + y·y') + z·z'`, glam's summation order.
#[inline(always)]
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]
}

impl Tri {
    pub fn new(v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> Tri {
        let e1 = sub(v0, v1);
        let e2 = sub(v2, v0);
        Tri {
            v0,
            e1,
            e2,
            ng: cross(e1, e2),
        }
    }

    /// The hit distance if the ray `o + t·d` meets the triangle with `0 ≤ t ≤ tmax`.
    ///
    /// Inside means the barycentrics `u`, `v`, `1 − u − v` all have a clear sign bit
    /// (so an edge hit with `−0` is outside, as in obvhs); a ray in the triangle's plane
    /// (`det = 0`) misses.
    #[inline(always)]
    pub fn intersect(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<f32> {
        self.hit(o, d, tmax).map(|(t, _)| t)
    }

    /// [`Tri::intersect`] with the hit's barycentrics `(u, v)`: the weights of `v1` and
    /// `v2` (the hit point is `(1 − u − v)·v0 + u·v1 + v·v2`, Möller–Trumbore's `u`, `v`
    /// and Embree's convention), which the surface reconstruction reuses instead of
    /// intersecting the triangle again. The arithmetic is the test's own, so they come
    /// with no extra cost and in the same bits from every backend that finds the triangle.
    #[inline(always)]
    pub fn hit(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, [f32; 2])> {
        let c = sub(self.v0, o);
        let r = cross(d, c);
        let inv_det = 1.0 / dot(self.ng, d);
        let u = dot(r, self.e2) * inv_det;
        let v = dot(r, self.e1) * inv_det;
        let w = 1.0 - u - v;
        let signs = u.to_bits() | v.to_bits() | w.to_bits();
        if inv_det != 0.0 && signs & 0x8000_0000 == 0 {
            let t = dot(self.ng, c) * inv_det;
            if t >= 0.0 && t <= tmax {
                return Some((t, [u, v]));
            }
        }
        None
    }

    /// The barycentrics `(u, v)` of the ray's crossing of the triangle's plane, as
    /// [`Tri::hit`] computes them (for a backend whose own test does not report them).
    #[inline(always)]
    pub fn barycentrics(&self, o: [f32; 3], d: [f32; 3]) -> [f32; 2] {
        let r = cross(d, sub(self.v0, o));
        let inv_det = 1.0 / dot(self.ng, d);
        [dot(r, self.e2) * inv_det, dot(r, self.e1) * inv_det]
    }
}

/// What [`Tri4::hits`] reports of a packet: the mask of lanes hit and, per lane, the
/// distance and barycentrics `(u, v)` (meaningful only in hit lanes).
#[derive(Clone, Copy, Debug)]
pub struct Lanes {
    pub mask: u32,
    pub t: [f32; 4],
    pub u: [f32; 4],
    pub v: [f32; 4],
}

/// What [`Tri4::hits8`] reports of a leaf's two packets: lanes 0–3 are the first
/// packet's, 4–7 the second's, as in [`Lanes`].
#[derive(Clone, Copy, Debug)]
pub struct Lanes8 {
    pub mask: u32,
    pub t: [f32; 8],
    pub u: [f32; 8],
    pub v: [f32; 8],
}

/// Up to four triangles of one leaf as structure-of-arrays, tested together: one SSE
/// instruction per arithmetic step of [`Tri::intersect`] for four triangles (Embree's
/// `Triangle4` with its Möller–Trumbore intersector, here in obvhs' formulation).
/// Unused lanes are zero and masked off by the leaf's count.
///
/// 144 bytes: `v0`, `e1`, `e2` only. The normal `ng = e1 × e2` is recomputed in the test
/// (six multiplies and three subtractions for four lanes, in [`Tri::new`]'s order, so the
/// same bits) rather than stored: on a large mesh the leaf test waits on memory, and a
/// quarter fewer bytes per leaf is a quarter fewer cache lines to fetch (Embree's
/// `Triangle4v` keeps the vertices and edges and not the normal for the same reason).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct Tri4 {
    /// `[component][lane]` of `v0`, `e1`, `e2`.
    pub v0: [[f32; 4]; 3],
    pub e1: [[f32; 4]; 3],
    pub e2: [[f32; 4]; 3],
}

impl Tri4 {
    pub const EMPTY: Tri4 = Tri4 {
        v0: [[0.0; 4]; 3],
        e1: [[0.0; 4]; 3],
        e2: [[0.0; 4]; 3],
    };

    pub fn set(&mut self, lane: usize, t: &Tri) {
        for c in 0..3 {
            self.v0[c][lane] = t.v0[c];
            self.e1[c][lane] = t.e1[c];
            self.e2[c][lane] = t.e2[c];
        }
    }

    pub fn get(&self, lane: usize) -> Tri {
        let pick = |a: &[[f32; 4]; 3]| [a[0][lane], a[1][lane], a[2][lane]];
        let (e1, e2) = (pick(&self.e1), pick(&self.e2));
        Tri {
            v0: pick(&self.v0),
            e1,
            e2,
            ng: cross(e1, e2),
        }
    }

    /// [`Tri::intersect`] for the first `count` lanes: the mask of lanes hit with
    /// `0 ≤ t ≤ tmax`, and each lane's `t` — bit-identical to the scalar test.
    #[inline(always)]
    pub fn intersect(&self, o: [f32; 3], d: [f32; 3], tmax: f32, count: u32) -> (u32, [f32; 4]) {
        let l = self.hits(o, d, tmax, count);
        (l.mask, l.t)
    }

    /// [`Tri4::intersect`] with every lane's barycentrics (closest-hit traversal keeps the
    /// nearest hit's, for the surface reconstruction).
    #[inline(always)]
    pub fn hits(&self, o: [f32; 3], d: [f32; 3], tmax: f32, count: u32) -> Lanes {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE2 is part of x86-64.
            unsafe { self.hits_sse2(o, d, tmax, count) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.hits_scalar(o, d, tmax, count)
        }
    }

    /// Lane by lane with [`Tri::intersect`] (the reference and the non-x86 path).
    #[inline(always)]
    pub fn intersect_scalar(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        tmax: f32,
        count: u32,
    ) -> (u32, [f32; 4]) {
        let l = self.hits_scalar(o, d, tmax, count);
        (l.mask, l.t)
    }

    /// [`Tri4::hits`] lane by lane with [`Tri::hit`].
    #[inline(always)]
    pub fn hits_scalar(&self, o: [f32; 3], d: [f32; 3], tmax: f32, count: u32) -> Lanes {
        let mut l = Lanes {
            mask: 0,
            t: [0.0; 4],
            u: [0.0; 4],
            v: [0.0; 4],
        };
        for lane in 0..count as usize {
            if let Some((t, [u, v])) = self.get(lane).hit(o, d, tmax) {
                l.mask |= 1 << lane;
                (l.t[lane], l.u[lane], l.v[lane]) = (t, u, v);
            }
        }
        l
    }

    /// [`Tri4::hits`] of a leaf's two packets `self` and `next` (`5 ≤ count ≤ 8`
    /// triangles) in one 256-bit pass: each row is the two packets' rows side by side
    /// (one `vinsertf128` per row), then every step of [`Tri4::hits`] once for eight
    /// lanes — the same IEEE operations in the same order per lane, so the same bits as
    /// two four-lane passes and as the scalar test (Embree's `Triangle8` intersector on
    /// AVX machines, here over the four-lane storage so SSE2 and scalar paths read the
    /// same leaves). A leaf of two packets costs one pass instead of two.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn hits8(
        &self,
        next: &Tri4,
        o: [f32; 3],
        d: [f32; 3],
        tmax: f32,
        count: u32,
    ) -> Lanes8 {
        use std::arch::x86_64::*;
        // SAFETY: aligned 4-float rows of `self` and `next`; the caller checked AVX2.
        unsafe {
            let ld = |a: &[f32; 4], b: &[f32; 4]| {
                _mm256_set_m128(_mm_load_ps(b.as_ptr()), _mm_load_ps(a.as_ptr()))
            };
            let (dx, dy, dz) = (
                _mm256_set1_ps(d[0]),
                _mm256_set1_ps(d[1]),
                _mm256_set1_ps(d[2]),
            );
            let cx = _mm256_sub_ps(ld(&self.v0[0], &next.v0[0]), _mm256_set1_ps(o[0]));
            let cy = _mm256_sub_ps(ld(&self.v0[1], &next.v0[1]), _mm256_set1_ps(o[1]));
            let cz = _mm256_sub_ps(ld(&self.v0[2], &next.v0[2]), _mm256_set1_ps(o[2]));
            // r = d × c
            let rx = _mm256_sub_ps(_mm256_mul_ps(dy, cz), _mm256_mul_ps(dz, cy));
            let ry = _mm256_sub_ps(_mm256_mul_ps(dz, cx), _mm256_mul_ps(dx, cz));
            let rz = _mm256_sub_ps(_mm256_mul_ps(dx, cy), _mm256_mul_ps(dy, cx));
            let (e1x, e1y, e1z) = (
                ld(&self.e1[0], &next.e1[0]),
                ld(&self.e1[1], &next.e1[1]),
                ld(&self.e1[2], &next.e1[2]),
            );
            let (e2x, e2y, e2z) = (
                ld(&self.e2[0], &next.e2[0]),
                ld(&self.e2[1], &next.e2[1]),
                ld(&self.e2[2], &next.e2[2]),
            );
            let dot = |ax: __m256, ay: __m256, az: __m256, bx: __m256, by: __m256, bz: __m256| {
                _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(ax, bx), _mm256_mul_ps(ay, by)),
                    _mm256_mul_ps(az, bz),
                )
            };
            // ng = e1 × e2 as `Tri::new` computes it; ng · d with ng first.
            let nx = _mm256_sub_ps(_mm256_mul_ps(e1y, e2z), _mm256_mul_ps(e1z, e2y));
            let ny = _mm256_sub_ps(_mm256_mul_ps(e1z, e2x), _mm256_mul_ps(e1x, e2z));
            let nz = _mm256_sub_ps(_mm256_mul_ps(e1x, e2y), _mm256_mul_ps(e1y, e2x));
            let det = dot(nx, ny, nz, dx, dy, dz);
            let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
            let u = _mm256_mul_ps(dot(rx, ry, rz, e2x, e2y, e2z), inv_det);
            let v = _mm256_mul_ps(dot(rx, ry, rz, e1x, e1y, e1z), inv_det);
            let w = _mm256_sub_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), u), v);
            let t = _mm256_mul_ps(dot(nx, ny, nz, cx, cy, cz), inv_det);
            let signs = _mm256_movemask_ps(_mm256_or_ps(_mm256_or_ps(u, v), w)) as u32;
            // The SSE2 test's predicates: `cmpneq` is unordered (NaN ≠ 0), `cmpge` and
            // `cmple` ordered.
            let nonzero =
                _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NEQ_UQ>(inv_det, _mm256_setzero_ps()))
                    as u32;
            let in_range = _mm256_movemask_ps(_mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(t, _mm256_setzero_ps()),
                _mm256_cmp_ps::<_CMP_LE_OQ>(t, _mm256_set1_ps(tmax)),
            )) as u32;
            let mut l = Lanes8 {
                mask: nonzero & !signs & in_range & ((1u32 << count) - 1),
                t: [0.0; 8],
                u: [0.0; 8],
                v: [0.0; 8],
            };
            _mm256_storeu_ps(l.t.as_mut_ptr(), t);
            _mm256_storeu_ps(l.u.as_mut_ptr(), u);
            _mm256_storeu_ps(l.v.as_mut_ptr(), v);
            l
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn hits_sse2(&self, o: [f32; 3], d: [f32; 3], tmax: f32, count: u32) -> Lanes {
        use std::arch::x86_64::*;
        // SAFETY: aligned 4-float rows of `self`; SSE2 is baseline on x86-64.
        unsafe {
            let ld = |a: &[f32; 4]| _mm_load_ps(a.as_ptr());
            let (dx, dy, dz) = (_mm_set1_ps(d[0]), _mm_set1_ps(d[1]), _mm_set1_ps(d[2]));
            let cx = _mm_sub_ps(ld(&self.v0[0]), _mm_set1_ps(o[0]));
            let cy = _mm_sub_ps(ld(&self.v0[1]), _mm_set1_ps(o[1]));
            let cz = _mm_sub_ps(ld(&self.v0[2]), _mm_set1_ps(o[2]));
            // r = d × c
            let rx = _mm_sub_ps(_mm_mul_ps(dy, cz), _mm_mul_ps(dz, cy));
            let ry = _mm_sub_ps(_mm_mul_ps(dz, cx), _mm_mul_ps(dx, cz));
            let rz = _mm_sub_ps(_mm_mul_ps(dx, cy), _mm_mul_ps(dy, cx));
            let dot = |ax: __m128, ay: __m128, az: __m128, b: &[[f32; 4]; 3]| {
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(ax, ld(&b[0])), _mm_mul_ps(ay, ld(&b[1]))),
                    _mm_mul_ps(az, ld(&b[2])),
                )
            };
            // ng = e1 × e2 as `Tri::new` computes it, then ng · d in the scalar test's
            // operand order (ng first).
            let (e1x, e1y, e1z) = (ld(&self.e1[0]), ld(&self.e1[1]), ld(&self.e1[2]));
            let (e2x, e2y, e2z) = (ld(&self.e2[0]), ld(&self.e2[1]), ld(&self.e2[2]));
            let nx = _mm_sub_ps(_mm_mul_ps(e1y, e2z), _mm_mul_ps(e1z, e2y));
            let ny = _mm_sub_ps(_mm_mul_ps(e1z, e2x), _mm_mul_ps(e1x, e2z));
            let nz = _mm_sub_ps(_mm_mul_ps(e1x, e2y), _mm_mul_ps(e1y, e2x));
            let det = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(nx, dx), _mm_mul_ps(ny, dy)),
                _mm_mul_ps(nz, dz),
            );
            let inv_det = _mm_div_ps(_mm_set1_ps(1.0), det);
            let u = _mm_mul_ps(dot(rx, ry, rz, &self.e2), inv_det);
            let v = _mm_mul_ps(dot(rx, ry, rz, &self.e1), inv_det);
            let w = _mm_sub_ps(_mm_sub_ps(_mm_set1_ps(1.0), u), v);
            let t = _mm_mul_ps(
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(nx, cx), _mm_mul_ps(ny, cy)),
                    _mm_mul_ps(nz, cz),
                ),
                inv_det,
            );
            let signs = _mm_movemask_ps(_mm_or_ps(_mm_or_ps(u, v), w)) as u32;
            let nonzero = _mm_movemask_ps(_mm_cmpneq_ps(inv_det, _mm_setzero_ps())) as u32;
            let in_range = _mm_movemask_ps(_mm_and_ps(
                _mm_cmpge_ps(t, _mm_setzero_ps()),
                _mm_cmple_ps(t, _mm_set1_ps(tmax)),
            )) as u32;
            let mut l = Lanes {
                mask: nonzero & !signs & in_range & ((1u32 << count) - 1),
                t: [0.0; 4],
                u: [0.0; 4],
                v: [0.0; 4],
            };
            _mm_storeu_ps(l.t.as_mut_ptr(), t);
            _mm_storeu_ps(l.u.as_mut_ptr(), u);
            _mm_storeu_ps(l.v.as_mut_ptr(), v);
            l
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    fn v(rng: &mut SmallRng) -> [f32; 3] {
        [0, 1, 2].map(|_| rng.random_range(-1.0f32..1.0))
    }

    /// Bit-identical to obvhs' `RtTriangle::intersect` on random rays and triangles, so
    /// the two backends agree on every distance they both find.
    #[test]
    fn matches_obvhs_rt_triangle_bit_for_bit() {
        let mut rng = SmallRng::seed_from_u64(11);
        let mut hits = 0;
        for _ in 0..100_000 {
            let (a, b, c) = (v(&mut rng), v(&mut rng), v(&mut rng));
            let (o, d) = (v(&mut rng), v(&mut rng));
            let tmax = rng.random_range(0.0f32..3.0);
            let ours = Tri::new(a, b, c).intersect(o, d, tmax);
            let theirs =
                obvhs::rt_triangle::RtTriangle::new(a.into(), b.into(), c.into()).intersect(
                    &obvhs::ray::Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, tmax),
                );
            let theirs = theirs.is_finite().then_some(theirs);
            assert_eq!(ours.map(f32::to_bits), theirs.map(f32::to_bits));
            hits += usize::from(ours.is_some());
        }
        assert!(hits > 1_000, "{hits} hits");
    }

    /// Against the definition: a ray aimed at a random interior point (barycentrics well
    /// inside, at least 0.2 off grazing) hits at the distance to that point, and not with
    /// `tmax` short of it; aimed at a point of the plane well outside, it misses.
    #[test]
    fn hits_interior_points_at_their_distance() {
        let mut rng = SmallRng::seed_from_u64(5);
        for _ in 0..20_000 {
            let (a, b, c) = (v(&mut rng), v(&mut rng), v(&mut rng));
            let n = cross(sub(b, a), sub(c, a));
            if dot(n, n) < 1e-3 {
                continue;
            }
            let (mut b1, mut b2) = (
                rng.random_range(0.05f32..0.9),
                rng.random_range(0.05f32..0.9),
            );
            if b1 + b2 > 0.95 {
                (b1, b2) = (0.95 - b2, 0.95 - b1);
            }
            let inside = b1 + b2 < 0.95 && b1 > 0.05 && b2 > 0.05;
            let outside_p: [f32; 3] =
                [0, 1, 2].map(|i| a[i] + 1.3 * (b[i] - a[i]) + 1.3 * (c[i] - a[i]));
            let p: [f32; 3] = [0, 1, 2].map(|i| a[i] * (1.0 - b1 - b2) + b[i] * b1 + c[i] * b2);
            let o = [0, 1, 2].map(|i| p[i] + 2.0 * v(&mut rng)[i]);
            let to = sub(p, o);
            let len = dot(to, to).sqrt();
            let d = to.map(|x| x / len);
            let tri = Tri::new(a, b, c);
            // Grazing rays amplify rounding in t; the distance check wants a clear angle.
            let grazing = dot(n, d).abs() < 0.2 * dot(n, n).sqrt();
            if inside && !grazing {
                let t = tri.intersect(o, d, 10.0).expect("interior point is hit");
                assert!((t - len).abs() <= 1e-4 * len.max(1.0), "{t} vs {len}");
                // The barycentrics are the weights of `b` and `c` the point was made with.
                let (_, [u, w]) = tri.hit(o, d, 10.0).unwrap();
                assert!(
                    (u - b1).abs() <= 1e-3 && (w - b2).abs() <= 1e-3,
                    "({u}, {w}) vs ({b1}, {b2})"
                );
                assert!(
                    tri.intersect(o, d, len * 0.99).is_none(),
                    "tmax bounds the hit"
                );
            }
            let to = sub(outside_p, o);
            let l2 = dot(to, to).sqrt();
            assert!(tri.intersect(o, to.map(|x| x / l2), 10.0).is_none());
        }
    }

    /// The four-lane test equals the scalar test lane by lane (mask and distance bits),
    /// with every lane count, on random triangles and rays.
    #[test]
    fn tri4_matches_scalar_lane_by_lane() {
        let mut rng = SmallRng::seed_from_u64(13);
        let mut hits = 0;
        for _ in 0..50_000 {
            let mut p = Tri4::EMPTY;
            let count = rng.random_range(1u32..=4);
            for lane in 0..count as usize {
                p.set(lane, &Tri::new(v(&mut rng), v(&mut rng), v(&mut rng)));
            }
            let (o, d) = (v(&mut rng), v(&mut rng));
            let tmax = rng.random_range(0.0f32..3.0);
            let (m, ts) = p.intersect(o, d, tmax, count);
            let (m0, ts0) = p.intersect_scalar(o, d, tmax, count);
            let (l, l0) = (p.hits(o, d, tmax, count), p.hits_scalar(o, d, tmax, count));
            assert_eq!(m, m0);
            assert_eq!((l.mask, l0.mask), (m0, m0));
            for lane in 0..4 {
                if m0 & (1 << lane) != 0 {
                    assert_eq!(ts[lane].to_bits(), ts0[lane].to_bits());
                    let bits = |l: &Lanes| [l.t[lane], l.u[lane], l.v[lane]].map(f32::to_bits);
                    assert_eq!(bits(&l), bits(&l0), "lane {lane}: t, u, v");
                    let uv = p.get(lane).barycentrics(o, d);
                    assert_eq!(
                        uv.map(f32::to_bits),
                        [l.u[lane], l.v[lane]].map(f32::to_bits)
                    );
                }
            }
            hits += m0.count_ones();
        }
        assert!(hits > 1_000, "{hits}");
    }

    /// [`Tri4::hits8`] compiled inside an AVX-512 function, as the AVX-512 traversal
    /// inlines it (EVEX encodings, and features that include FMA: any contraction of a
    /// multiply and an add would show as different bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn hits8_in_avx512(
        p: &Tri4,
        q: &Tri4,
        o: [f32; 3],
        d: [f32; 3],
        tmax: f32,
        count: u32,
    ) -> Lanes8 {
        // SAFETY: the caller checked AVX-512 F + VL (which include AVX2).
        unsafe { p.hits8(q, o, d, tmax, count) }
    }

    /// The eight-lane test of two packets equals the scalar test of each packet lane by
    /// lane (mask, t, u, v bits), for every count 5..=8, on random triangles and rays —
    /// including degenerate triangles and rays in a triangle's plane (det = 0) — and so
    /// does its instantiation in the AVX-512 path where the CPU has AVX-512 F + VL.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn hits8_matches_scalar_lane_by_lane() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let avx512 = super::super::SimdPath::Avx512.is_supported();
        let mut rng = SmallRng::seed_from_u64(17);
        let mut hits = 0;
        for _ in 0..50_000 {
            let (mut p, mut q) = (Tri4::EMPTY, Tri4::EMPTY);
            let count = rng.random_range(5u32..=8);
            for lane in 0..count as usize {
                let a = v(&mut rng);
                let (b, c) = if rng.random::<f32>() < 0.05 {
                    (a, v(&mut rng))
                } else {
                    (v(&mut rng), v(&mut rng))
                };
                let t = Tri::new(a, b, c);
                if lane < 4 { &mut p } else { &mut q }.set(lane % 4, &t);
            }
            let (o, d) = (v(&mut rng), v(&mut rng));
            let tmax = rng.random_range(0.0f32..3.0);
            // SAFETY: AVX2 checked above.
            let l = unsafe { p.hits8(&q, o, d, tmax, count) };
            if avx512 {
                // SAFETY: AVX-512 F + VL checked above.
                let m = unsafe { hits8_in_avx512(&p, &q, o, d, tmax, count) };
                assert_eq!(m.mask, l.mask, "AVX-512 instantiation: mask");
                for lane in 0..8 {
                    if l.mask & (1 << lane) != 0 {
                        assert_eq!(
                            [m.t[lane], m.u[lane], m.v[lane]].map(f32::to_bits),
                            [l.t[lane], l.u[lane], l.v[lane]].map(f32::to_bits),
                            "AVX-512 instantiation: lane {lane}"
                        );
                    }
                }
            }
            let (l0, l1) = (
                p.hits_scalar(o, d, tmax, 4),
                q.hits_scalar(o, d, tmax, count - 4),
            );
            assert_eq!(l.mask, l0.mask | (l1.mask << 4));
            for lane in 0..8 {
                if l.mask & (1 << lane) != 0 {
                    let s = if lane < 4 { &l0 } else { &l1 };
                    let k = lane % 4;
                    assert_eq!(
                        [l.t[lane], l.u[lane], l.v[lane]].map(f32::to_bits),
                        [s.t[k], s.u[k], s.v[k]].map(f32::to_bits),
                        "lane {lane}: t, u, v"
                    );
                }
            }
            hits += l.mask.count_ones();
        }
        assert!(hits > 1_000, "{hits}");
    }
}
