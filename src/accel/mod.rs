//! Ray–scene intersection behind a small API: closest hit ([`Accel::intersect`]) and
//! occlusion ([`Accel::occluded`]).
//!
//! Triangles go into obvhs' compressed 8-wide BVH (Ylitie et al. 2017, "Efficient
//! Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs"), with the triangles
//! reordered into BVH leaf order so traversal reads them sequentially and no index lookup
//! sits in the inner loop. Analytic spheres are few in every scene we know, so they are
//! tested linearly after the BVH (and shorten the BVH ray when hit first is not possible:
//! they are tested first, so the BVH ray starts with the sphere's t as `tmax`).

pub mod sphere;

use crate::math::{Ray, Vec3};
use glam::Vec3A;
use obvhs::{
    BvhBuildParams, cwbvh::CwBvh, ray::RayHit, rt_triangle::RtTriangle, triangle::Triangle,
};
use std::time::{Duration, Instant};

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
        let scale = bvh_scale(triangles);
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
        Accel {
            bvh,
            tris,
            tri_ids,
            spheres,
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
        for (i, s) in self.spheres.iter().enumerate() {
            if let Some(t) = s.intersect(ray.o, ray.d, tmax) {
                tmax = t;
                best = Some(Hit {
                    t,
                    prim: Prim::Sphere(i as u32),
                });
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
        if self
            .spheres
            .iter()
            .any(|s| s.intersect(ray.o, ray.d, ray.tmax).is_some())
        {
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
fn bvh_scale(triangles: &[[Vec3; 3]]) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in triangles.iter().flatten() {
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
