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
                return Some(t);
            }
        }
        None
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
        assert!(hits > 5_000, "{hits} hits");
    }

    /// Against the definition: a ray aimed at a random interior point (barycentrics well
    /// inside) hits at the distance to that point; aimed well outside, it misses.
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
            if inside {
                let t = tri.intersect(o, d, 10.0).expect("interior point is hit");
                assert!((t - len).abs() <= 1e-4 * len.max(1.0), "{t} vs {len}");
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
}
