//! Ray–scene intersection behind a small API: closest hit ([`Accel::intersect`]) and
//! occlusion ([`Accel::occluded`]).
//!
//! Triangles go into obvhs' compressed 8-wide BVH (Ylitie et al. 2017, "Efficient
//! Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs"), with the triangles
//! reordered into BVH leaf order so traversal reads them sequentially and no index lookup
//! sits in the inner loop. Analytic spheres are tested before the triangles, so the
//! triangle BVH's ray starts with the nearest sphere's t as `tmax`: up to
//! [`SPHERE_BVH_FROM`] spheres linearly (the data scenes have a handful), more through a
//! second CWBVH over their bounding boxes, so that a scene of 100 000 spheres costs
//! O(log N) per ray instead of O(N) (issue 19).

pub mod sphere;

use crate::math::{Ray, Vec3};
use glam::Vec3A;
use obvhs::{
    BvhBuildParams, aabb::Aabb, cwbvh::CwBvh, ray::RayHit, rt_triangle::RtTriangle,
    triangle::Triangle,
};
use std::time::{Duration, Instant};

/// Scenes with more analytic spheres than this get a BVH over them; up to it, a linear test
/// is as fast and keeps the hit order of the data scenes unchanged.
pub const SPHERE_BVH_FROM: usize = 16;

/// Spheres behind a CWBVH over their bounding boxes.
struct SphereBvh {
    bvh: CwBvh,
    /// Spheres in BVH leaf order.
    spheres: Vec<sphere::SphereGeom>,
    /// `ids[i]` = scene index of `spheres[i]`.
    ids: Vec<u32>,
    /// Power of two the boxes are scaled by (see [`Accel`]'s `scale`).
    scale: f32,
}

impl SphereBvh {
    fn build(spheres: &[sphere::SphereGeom]) -> SphereBvh {
        let corners: Vec<[Vec3; 2]> = spheres
            .iter()
            .map(|s| {
                [
                    s.center - Vec3::splat(s.radius),
                    s.center + Vec3::splat(s.radius),
                ]
            })
            .collect();
        let scale = bvh_scale(corners.iter().flatten());
        let boxes: Vec<Aabb> = corners
            .iter()
            .map(|[lo, hi]| Aabb::new(Vec3A::from(*lo * scale), Vec3A::from(*hi * scale)))
            .collect();
        let bvh = obvhs::cwbvh::builder::build_cwbvh(
            &boxes,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ids = bvh.primitive_indices.clone();
        let spheres = ids.iter().map(|&i| spheres[i as usize]).collect();
        SphereBvh {
            bvh,
            spheres,
            ids,
            scale,
        }
    }

    fn ray(&self, ray: &Ray, tmax: f32) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(
            Vec3A::from(ray.o * self.scale),
            Vec3A::from(ray.d),
            0.0,
            tmax * self.scale,
        )
    }

    /// The nearest sphere hit in `(0, tmax)`: (t, scene index). The intersection itself is
    /// [`sphere::SphereGeom::intersect`] on the unscaled ray, as in the linear test.
    #[inline]
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<(f32, u32)> {
        let mut hit = RayHit::none();
        let (spheres, scale) = (&self.spheres, self.scale);
        let found = self
            .bvh
            .ray_traverse(self.ray(ray, tmax), &mut hit, |r, id| {
                spheres[id]
                    .intersect(ray.o, ray.d, r.tmax / scale)
                    .map_or(f32::INFINITY, |t| t * scale)
            });
        found.then(|| (hit.t / scale, self.ids[hit.primitive_id as usize]))
    }

    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        let (spheres, scale) = (&self.spheres, self.scale);
        !self
            .bvh
            .ray_traverse_miss(self.ray(ray, ray.tmax), |_, id| {
                spheres[id]
                    .intersect(ray.o, ray.d, ray.tmax)
                    .map_or(f32::INFINITY, |t| t * scale)
            })
    }
}

/// What was hit: a triangle (by its index in the scene's global triangle list) or a sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Prim {
    Triangle(u32),
    Sphere(u32),
}

/// Closest intersection along a ray.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub prim: Prim,
}

/// A ray as the BVH traverses it (the BVH's scaled space, `tmin` 0): what ray capture
/// records (`kernel::capture`), so that a retrace is obvhs' traversal and nothing else.
/// A closest-hit ray's `tmax` is the ray's own, before any sphere shortens it (exact for
/// scenes without spheres, which are all the scenes measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraversalRay {
    pub o: Vec3,
    pub d: Vec3,
    pub tmax: f32,
}

/// The scene's acceleration structure.
pub struct Accel {
    bvh: Option<CwBvh>,
    /// Triangles in BVH leaf order (obvhs' `primitive_indices` order).
    tris: Vec<RtTriangle>,
    /// `tri_ids[i]` = global triangle index of `tris[i]`.
    tri_ids: Vec<u32>,
    spheres: Vec<sphere::SphereGeom>,
    /// Over `spheres` when there are more than [`SPHERE_BVH_FROM`].
    sphere_bvh: Option<SphereBvh>,
    /// Power of two the triangles are scaled by inside the BVH (1 for geometry a unit or
    /// more across). obvhs' node test ignores boxes closer than an absolute 1e-4
    /// (`cwbvh::node::EPSILON`), which in a scene 1e-4 units across culls real hits;
    /// scaling by a power of two is exact, so hit distances are unchanged otherwise.
    scale: f32,
    /// Wall time of the BVH build.
    pub build_time: Duration,
}

impl Accel {
    /// Builds over world-space triangles (given as vertex triples, indexed globally in this
    /// order) and spheres. The build is deterministic: the same input gives the same tree,
    /// which every MPI rank relies on.
    pub fn build(triangles: &[[Vec3; 3]], spheres: Vec<sphere::SphereGeom>) -> Accel {
        let start = Instant::now();
        let scale = bvh_scale(triangles.iter().flatten());
        let (bvh, tris, tri_ids) = if triangles.is_empty() {
            (None, Vec::new(), Vec::new())
        } else {
            let input: Vec<Triangle> = triangles
                .iter()
                .map(|t| Triangle {
                    v0: Vec3A::from(t[0] * scale),
                    v1: Vec3A::from(t[1] * scale),
                    v2: Vec3A::from(t[2] * scale),
                })
                .collect();
            let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
                &input,
                BvhBuildParams::medium_build(),
                &mut Duration::default(),
            );
            let tris = bvh
                .primitive_indices
                .iter()
                .map(|&i| RtTriangle::from(&input[i as usize]))
                .collect();
            let ids = bvh.primitive_indices.clone();
            (Some(bvh), tris, ids)
        };
        let sphere_bvh = (spheres.len() > SPHERE_BVH_FROM).then(|| SphereBvh::build(&spheres));
        Accel {
            bvh,
            tris,
            tri_ids,
            spheres,
            sphere_bvh,
            scale,
            build_time: start.elapsed(),
        }
    }

    #[inline]
    fn to_obvhs(&self, ray: &Ray, tmax: f32) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(
            Vec3A::from(ray.o * self.scale),
            Vec3A::from(ray.d),
            0.0,
            tmax * self.scale,
        )
    }

    /// Closest hit in `(0, ray.tmax)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        if let Some(sb) = &self.sphere_bvh {
            if let Some((t, i)) = sb.intersect(ray, tmax) {
                tmax = t;
                best = Some(Hit {
                    t,
                    prim: Prim::Sphere(i),
                });
            }
        } else {
            for (i, s) in self.spheres.iter().enumerate() {
                if let Some(t) = s.intersect(ray.o, ray.d, tmax) {
                    tmax = t;
                    best = Some(Hit {
                        t,
                        prim: Prim::Sphere(i as u32),
                    });
                }
            }
        }
        if let Some(bvh) = &self.bvh {
            let r = self.to_obvhs(ray, tmax);
            let mut hit = RayHit::none();
            let tris = &self.tris;
            if bvh.ray_traverse(r, &mut hit, |r, id| tris[id].intersect(r)) {
                best = Some(Hit {
                    t: hit.t / self.scale,
                    prim: Prim::Triangle(self.tri_ids[hit.primitive_id as usize]),
                });
            }
        }
        best
    }

    /// Is anything hit in `(0, tmax)`?
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        let sphere_hit = match &self.sphere_bvh {
            Some(sb) => sb.occluded(ray),
            None => self
                .spheres
                .iter()
                .any(|s| s.intersect(ray.o, ray.d, ray.tmax).is_some()),
        };
        if sphere_hit {
            return true;
        }
        match &self.bvh {
            Some(bvh) => {
                let tris = &self.tris;
                !bvh.ray_traverse_miss(self.to_obvhs(ray, ray.tmax), |r, id| tris[id].intersect(r))
            }
            None => false,
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.tri_ids.len()
    }

    /// `ray` in the BVH's space, as [`Accel::intersect`] and [`Accel::occluded`] hand it
    /// to obvhs.
    pub fn traversal_ray(&self, ray: &Ray) -> TraversalRay {
        TraversalRay {
            o: ray.o * self.scale,
            d: ray.d,
            tmax: ray.tmax * self.scale,
        }
    }

    /// obvhs' closest-hit traversal alone (no spheres, no hit record), with the callback
    /// [`Accel::intersect`] uses: the raw rate in-render throughput is measured against.
    /// Returns the hit distance in BVH space.
    #[inline]
    pub fn closest_raw(&self, r: &TraversalRay) -> Option<f32> {
        let bvh = self.bvh.as_ref()?;
        let ray = obvhs::ray::Ray::new(Vec3A::from(r.o), Vec3A::from(r.d), 0.0, r.tmax);
        let mut hit = RayHit::none();
        let tris = &self.tris;
        bvh.ray_traverse(ray, &mut hit, |r, id| tris[id].intersect(r))
            .then_some(hit.t)
    }

    /// obvhs' occlusion traversal alone, with [`Accel::occluded`]'s callback.
    #[inline]
    pub fn occluded_raw(&self, r: &TraversalRay) -> bool {
        let Some(bvh) = &self.bvh else {
            return false;
        };
        let ray = obvhs::ray::Ray::new(Vec3A::from(r.o), Vec3A::from(r.d), 0.0, r.tmax);
        let tris = &self.tris;
        !bvh.ray_traverse_miss(ray, |r, id| tris[id].intersect(r))
    }
}

/// The power of two that brings the triangles' largest extent to at least 1 (1 if it is
/// already, or if there is nothing to scale).
fn bvh_scale<'a>(points: impl Iterator<Item = &'a Vec3>) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in points {
        (lo, hi) = (lo.min(*p), hi.max(*p));
    }
    let extent = (hi - lo).max_element();
    if !extent.is_finite() || extent <= 0.0 || extent >= 1.0 {
        return 1.0;
    }
    // 2^k with extent · 2^k ≥ 1; k ≤ 64 keeps the scaled coordinates far from overflow.
    let k = (-extent.log2()).ceil().clamp(0.0, 64.0) as i32;
    2f32.powi(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    /// The sphere BVH finds exactly what the linear test finds (same sphere, same t, same
    /// occlusion answer) on random rays through a cloud of overlapping spheres, at unit and
    /// at 1e-5 scale (where the box scaling matters).
    #[test]
    fn sphere_bvh_agrees_with_linear_test() {
        for size in [1.0f32, 1e-5] {
            let mut rng = SmallRng::seed_from_u64(19);
            let v = |rng: &mut SmallRng| Vec3::new(rng.random(), rng.random(), rng.random()) * size;
            let spheres: Vec<sphere::SphereGeom> = (0..500)
                .map(|_| sphere::SphereGeom {
                    center: v(&mut rng),
                    radius: size * (0.005 + 0.03 * rng.random::<f32>()),
                })
                .collect();
            let with_bvh = Accel::build(&[], spheres.clone());
            assert!(with_bvh.sphere_bvh.is_some());
            let (mut hits, mut blocked) = (0, 0);
            for _ in 0..4000 {
                let o = v(&mut rng) * 1.2 - Vec3::splat(0.1 * size);
                let d = (v(&mut rng) - Vec3::splat(0.5 * size)).normalize();
                let tmax = if rng.random::<f32>() < 0.5 {
                    f32::MAX
                } else {
                    0.3 * size
                };
                let ray = Ray::new(o, d, tmax);
                let mut linear: Option<(f32, u32)> = None;
                for (i, s) in spheres.iter().enumerate() {
                    if let Some(t) = s.intersect(o, d, linear.map_or(tmax, |h| h.0)) {
                        linear = Some((t, i as u32));
                    }
                }
                let got = with_bvh.intersect(&ray).map(|h| match h.prim {
                    Prim::Sphere(i) => (h.t, i),
                    Prim::Triangle(_) => panic!("no triangles"),
                });
                assert_eq!(got, linear, "ray {ray:?}");
                assert_eq!(with_bvh.occluded(&ray), linear.is_some(), "ray {ray:?}");
                hits += usize::from(linear.is_some());
                blocked += usize::from(linear.is_none());
            }
            assert!(hits > 500 && blocked > 500, "{hits} hits, {blocked} misses");
        }
    }
}
