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

/// The scene's acceleration structure.
pub struct Accel {
    bvh: Option<CwBvh>,
    /// Triangles in BVH leaf order (obvhs' `primitive_indices` order).
    tris: Vec<RtTriangle>,
    /// `tri_ids[i]` = global triangle index of `tris[i]`.
    tri_ids: Vec<u32>,
    spheres: Vec<sphere::SphereGeom>,
    /// Wall time of the BVH build.
    pub build_time: Duration,
}

impl Accel {
    /// Builds over world-space triangles (given as vertex triples, indexed globally in this
    /// order) and spheres. The build is deterministic: the same input gives the same tree,
    /// which every MPI rank relies on.
    pub fn build(triangles: &[[Vec3; 3]], spheres: Vec<sphere::SphereGeom>) -> Accel {
        let start = Instant::now();
        let (bvh, tris, tri_ids) = if triangles.is_empty() {
            (None, Vec::new(), Vec::new())
        } else {
            let input: Vec<Triangle> = triangles
                .iter()
                .map(|t| Triangle {
                    v0: Vec3A::from(t[0]),
                    v1: Vec3A::from(t[1]),
                    v2: Vec3A::from(t[2]),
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
            build_time: start.elapsed(),
        }
    }

    #[inline]
    fn to_obvhs(ray: &Ray) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(Vec3A::from(ray.o), Vec3A::from(ray.d), 0.0, ray.tmax)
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
            let mut r = Self::to_obvhs(ray);
            r.tmax = tmax;
            let mut hit = RayHit::none();
            let tris = &self.tris;
            if bvh.ray_traverse(r, &mut hit, |r, id| tris[id].intersect(r)) {
                best = Some(Hit {
                    t: hit.t,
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
                !bvh.ray_traverse_miss(Self::to_obvhs(ray), |r, id| tris[id].intersect(r))
            }
            None => false,
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.tri_ids.len()
    }
}
