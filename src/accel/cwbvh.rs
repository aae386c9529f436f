//! `cwbvh`: obvhs' compressed 8-wide BVH (Ylitie et al. 2017, "Efficient Incoherent Ray
//! Traversal on GPUs Through Compressed Wide BVHs") with its `RtTriangle` test, the
//! triangles reordered into leaf order so no index lookup sits in the inner loop.

use super::wide::triangle::Tri;
use glam::Vec3A;
use obvhs::{
    BvhBuildParams, cwbvh::CwBvh, ray::RayHit, rt_triangle::RtTriangle, triangle::Triangle,
};
use std::time::Duration;

pub struct CwbvhAccel {
    bvh: CwBvh,
    tris: Vec<RtTriangle>,
}

impl CwbvhAccel {
    /// Builds over non-empty `input`; returns the BVH and the leaf-order → input map.
    pub fn build(input: &[Triangle]) -> (CwbvhAccel, Vec<u32>) {
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            input,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&input[i as usize]))
            .collect();
        let ids = bvh.primitive_indices.clone();
        (CwbvhAccel { bvh, tris }, ids)
    }

    #[inline]
    fn ray(o: [f32; 3], d: [f32; 3], tmax: f32) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, tmax)
    }

    /// Closest hit with `0 ≤ t < tmax`: `(t, leaf-order triangle index, barycentrics)`.
    /// obvhs' traversal callback reports a distance only, so the barycentrics of the one
    /// triangle found are computed after it, from the leaf-order triangle just tested and
    /// with the shared test's arithmetic ([`Tri::barycentrics`]): the bits `wide` reports.
    #[inline]
    pub fn closest(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32, [f32; 2])> {
        let mut hit = RayHit::none();
        let tris = &self.tris;
        if !self
            .bvh
            .ray_traverse(Self::ray(o, d, tmax), &mut hit, |r, id| {
                tris[id].intersect(r)
            })
        {
            return None;
        }
        let rt = &tris[hit.primitive_id as usize];
        let tri = Tri {
            v0: rt.v0.to_array(),
            e1: rt.e1.to_array(),
            e2: rt.e2.to_array(),
            ng: rt.ng.to_array(),
        };
        Some((hit.t, hit.primitive_id, tri.barycentrics(o, d)))
    }

    /// Whether any triangle is hit with `0 ≤ t < tmax`.
    #[inline]
    pub fn occluded(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> bool {
        let tris = &self.tris;
        !self
            .bvh
            .ray_traverse_miss(Self::ray(o, d, tmax), |r, id| tris[id].intersect(r))
    }

    /// Heap bytes held (nodes, index map, triangles).
    pub fn memory_bytes(&self) -> usize {
        self.bvh.nodes.len() * size_of::<obvhs::cwbvh::node::CwBvhNode>()
            + self.bvh.primitive_indices.len() * 4
            + self.tris.len() * size_of::<RtTriangle>()
    }
}
