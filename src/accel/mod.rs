//! Ray–scene intersection behind a small API: closest hit ([`Accel::intersect`]) and
//! occlusion ([`Accel::occluded`]), over one of several triangle [`Backend`]s.
//!
//! * [`Backend::Wide`] (`wide`, the default): ptlab's own 8-wide BVH with SIMD node tests
//!   ([`wide`]);
//! * [`Backend::Cwbvh`] (`cwbvh`): obvhs' compressed wide BVH ([`cwbvh`]);
//! * [`Backend::Embree`] (`embree`, cargo feature `embree`): Intel Embree 3 through a thin
//!   FFI layer (`embree`); without the feature the name parses but building refuses it.
//!
//! All report distances with the same triangle arithmetic (Möller–Trumbore as obvhs'
//! `RtTriangle`; `embree` re-measures the triangle Embree finds with it), so they report
//! the same distance for the same triangle; they can differ only in which of two
//! coincident hits (a ray through a shared edge) their traversal finds first. The backend
//! is one enum match per query, not a virtual call.
//!
//! Analytic spheres are tested before the triangles, so the triangle BVH's ray starts with
//! the nearest sphere's t as `tmax`: up to [`SPHERE_BVH_FROM`] spheres linearly (the data
//! scenes have a handful), more through a CWBVH over their bounding boxes, so that a scene
//! of 100 000 spheres costs O(log N) per ray instead of O(N) (issue 19). Analytic
//! cylinders (Mitsuba's `cylinder`) are handled the same way, after the spheres, through
//! the same [`Analytic`] seam.

pub mod cwbvh;
pub mod cylinder;
#[cfg(feature = "embree")]
pub mod embree;
pub mod hugepages;
pub mod sphere;
pub mod wide;

use crate::math::{Ray, Vec3};
use glam::Vec3A;
use obvhs::{BvhBuildParams, aabb::Aabb, cwbvh::CwBvh, ray::RayHit, triangle::Triangle};
use std::time::{Duration, Instant};

/// Scenes with more analytic spheres than this get a BVH over them; up to it, a linear test
/// is as fast and keeps the hit order of the data scenes unchanged.
pub const SPHERE_BVH_FROM: usize = 16;

/// Smallest chunk of a batch `wide` traces as a packet in [`Accel::intersect_many`] and
/// [`Accel::occluded_many`]; shorter remainders go ray by ray (`docs/accel.md`, "Packet
/// traversal", for the measurement).
pub const PACKET_FROM: usize = 4;

/// An analytic primitive (sphere, cylinder): its world-space bounds and its own exact
/// ray test, which [`AnalyticBvh`] and the linear test call on the unscaled ray.
pub trait Analytic: Copy {
    fn bounds(&self) -> [Vec3; 2];
    /// Nearest hit distance in `(0, tmax)`.
    fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<f32>;
}

impl Analytic for sphere::SphereGeom {
    fn bounds(&self) -> [Vec3; 2] {
        let r = Vec3::splat(self.radius);
        [self.center - r, self.center + r]
    }
    #[inline]
    fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<f32> {
        sphere::SphereGeom::intersect(self, o, d, tmax)
    }
}

impl Analytic for cylinder::CylinderGeom {
    fn bounds(&self) -> [Vec3; 2] {
        cylinder::CylinderGeom::bounds(self)
    }
    #[inline]
    fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<f32> {
        cylinder::CylinderGeom::intersect(self, o, d, tmax)
    }
}

/// Analytic primitives behind a CWBVH over their bounding boxes.
struct AnalyticBvh<G> {
    bvh: CwBvh,
    /// Primitives in BVH leaf order.
    spheres: Vec<G>,
    /// `ids[i]` = scene index of `spheres[i]`.
    ids: Vec<u32>,
    /// Power of two the boxes are scaled by (see [`Accel`]'s `scale`).
    scale: f32,
}

/// A set of analytic primitives: tested linearly up to [`SPHERE_BVH_FROM`], through a BVH
/// beyond.
struct AnalyticSet<G> {
    prims: Vec<G>,
    bvh: Option<AnalyticBvh<G>>,
}

impl<G: Analytic> AnalyticSet<G> {
    fn new(prims: Vec<G>) -> Self {
        let bvh = (prims.len() > SPHERE_BVH_FROM).then(|| AnalyticBvh::build(&prims));
        AnalyticSet { prims, bvh }
    }

    /// Nearest hit in `(0, tmax)`: (t, scene index).
    #[inline]
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<(f32, u32)> {
        if let Some(b) = &self.bvh {
            return b.intersect(ray, tmax);
        }
        let (mut tmax, mut best) = (tmax, None);
        for (i, s) in self.prims.iter().enumerate() {
            if let Some(t) = s.intersect(ray.o, ray.d, tmax) {
                tmax = t;
                best = Some((t, i as u32));
            }
        }
        best
    }

    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        match &self.bvh {
            Some(b) => b.occluded(ray),
            None => self
                .prims
                .iter()
                .any(|s| s.intersect(ray.o, ray.d, ray.tmax).is_some()),
        }
    }
}

impl<G: Analytic> AnalyticBvh<G> {
    fn build(spheres: &[G]) -> AnalyticBvh<G> {
        let corners: Vec<[Vec3; 2]> = spheres.iter().map(|s| s.bounds()).collect();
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
        AnalyticBvh {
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

/// Which triangle acceleration structure a scene is built with (`--accel NAME`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// obvhs' CWBVH.
    Cwbvh,
    /// ptlab's 8-wide BVH (the fastest pure-Rust backend, so the default).
    #[default]
    Wide,
    /// Intel Embree 3 (needs the cargo feature `embree`).
    Embree,
}

impl Backend {
    /// Every backend, in the order experiments report them (whether built in or not).
    pub const ALL: [Backend; 3] = [Backend::Cwbvh, Backend::Wide, Backend::Embree];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Cwbvh => "cwbvh",
            Backend::Wide => "wide",
            Backend::Embree => "embree",
        }
    }

    /// Whether this build of ptlab has the backend (`embree` only with its feature).
    pub fn is_available(self) -> bool {
        self != Backend::Embree || cfg!(feature = "embree")
    }

    /// The backends this build has, in [`Backend::ALL`]'s order.
    pub fn available() -> Vec<Backend> {
        Backend::ALL
            .into_iter()
            .filter(|b| b.is_available())
            .collect()
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Backend {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Backend> {
        Backend::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Backend::ALL.iter().map(|b| b.name()).collect();
                crate::Error::Invalid(format!(
                    "unknown acceleration backend `{s}` (expected one of: {})",
                    names.join(", ")
                ))
            })
    }
}

/// What was hit: a triangle (by its index in the scene's global triangle list) or a sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Prim {
    Triangle(u32),
    Sphere(u32),
    Cylinder(u32),
}

/// Closest intersection along a ray.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub prim: Prim,
    /// For a triangle, the barycentrics `(b1, b2)` of the hit (weights of its second and
    /// third vertex) as the backend's triangle test computed them, so the surface
    /// reconstruction does not intersect the triangle a second time; `[0, 0]` otherwise.
    pub bary: [f32; 2],
}

/// A ray as the BVH traverses it (the BVH's scaled space, `tmin` 0): what ray capture
/// records (`kernel::capture`), so that a retrace is the backend's traversal and nothing
/// else. A closest-hit ray's `tmax` is the ray's own, before any sphere shortens it (exact
/// for scenes without spheres, which are all the scenes measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraversalRay {
    pub o: Vec3,
    pub d: Vec3,
    pub tmax: f32,
}

/// The triangle structure of one backend.
enum Tris {
    None,
    Cwbvh(cwbvh::CwbvhAccel),
    Wide(wide::WideBvh),
    #[cfg(feature = "embree")]
    Embree(embree::EmbreeAccel),
}

/// The scene's acceleration structure.
pub struct Accel {
    tris: Tris,
    backend: Backend,
    /// `tri_ids[i]` = global triangle index of the backend's leaf-order index `i`
    /// (`wide` pads its four-lane packets with `u32::MAX`, never hit).
    tri_ids: Vec<u32>,
    triangle_count: usize,
    spheres: AnalyticSet<sphere::SphereGeom>,
    cylinders: AnalyticSet<cylinder::CylinderGeom>,
    /// Whether there are spheres or cylinders at all: one branch per query for the
    /// (common) triangle-only scene instead of two sets' BVH-or-list checks.
    analytic: bool,
    /// Power of two the triangles are scaled by inside the BVH (1 for geometry a unit or
    /// more across). obvhs' node test ignores boxes closer than an absolute 1e-4
    /// (`cwbvh::node::EPSILON`), which in a scene 1e-4 units across culls real hits;
    /// scaling by a power of two is exact, so hit distances are unchanged otherwise. Both
    /// backends use it, so their traversal rays are the same.
    scale: f32,
    /// Wall time of the BVH build.
    pub build_time: Duration,
}

impl Accel {
    /// Builds over world-space triangles (given as vertex triples, indexed globally in this
    /// order) and spheres with `backend`. The build is deterministic: the same input gives
    /// the same tree, which every MPI rank relies on.
    pub fn build(
        triangles: &[[Vec3; 3]],
        spheres: Vec<sphere::SphereGeom>,
        backend: Backend,
    ) -> crate::Result<Accel> {
        Accel::build_with_cylinders(triangles.to_vec(), spheres, Vec::new(), backend)
    }

    /// [`Accel::build`] with analytic cylinders as well, taking the triangles by value:
    /// they are dropped as soon as the backend's input is made from them, before the BVH
    /// build, whose temporaries make the peak of a large mesh's memory (36 bytes per
    /// triangle less at that peak: 34.5 MiB on the 1 M-triangle `large-mesh`).
    pub fn build_with_cylinders(
        triangles: Vec<[Vec3; 3]>,
        spheres: Vec<sphere::SphereGeom>,
        cylinders: Vec<cylinder::CylinderGeom>,
        backend: Backend,
    ) -> crate::Result<Accel> {
        let start = Instant::now();
        if !backend.is_available() {
            return Err(Self::embree_missing());
        }
        let scale = bvh_scale(triangles.iter().flatten());
        let triangle_count = triangles.len();
        let (tris, tri_ids) = if triangles.is_empty() {
            (Tris::None, Vec::new())
        } else {
            let input: Vec<Triangle> = triangles
                .iter()
                .map(|t| Triangle {
                    v0: Vec3A::from(t[0] * scale),
                    v1: Vec3A::from(t[1] * scale),
                    v2: Vec3A::from(t[2] * scale),
                })
                .collect();
            drop(triangles);
            match backend {
                Backend::Cwbvh => {
                    let (b, ids) = cwbvh::CwbvhAccel::build(&input);
                    (Tris::Cwbvh(b), ids)
                }
                Backend::Wide => {
                    let (b, ids) = wide::WideBvh::build(&input).map_err(crate::Error::Invalid)?;
                    (Tris::Wide(b), ids)
                }
                #[cfg(feature = "embree")]
                Backend::Embree => {
                    let (b, ids) =
                        embree::EmbreeAccel::build(&input).map_err(crate::Error::Invalid)?;
                    (Tris::Embree(b), ids)
                }
                #[cfg(not(feature = "embree"))]
                Backend::Embree => return Err(Self::embree_missing()),
            }
        };
        // Read once a hit, at the hit's leaf index: as random as the tree's own arrays.
        hugepages::collapse(&tri_ids);
        Ok(Accel {
            tris,
            backend,
            triangle_count,
            tri_ids,
            analytic: !spheres.is_empty() || !cylinders.is_empty(),
            spheres: AnalyticSet::new(spheres),
            cylinders: AnalyticSet::new(cylinders),
            scale,
            build_time: start.elapsed(),
        })
    }

    fn embree_missing() -> crate::Error {
        crate::Error::Invalid(
            "acceleration backend `embree` is not in this build of ptlab: rebuild with \
             `--features embree` (Embree 3 from `scripts/setup-embree`)"
                .into(),
        )
    }

    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The backend and, for `wide`, the SIMD path its node test runs (`wide (avx2)`); for
    /// `embree`, its version and whether it traces 16-ray packets (`embree (3.13.5, ray16)`)
    /// or single rays (`ray1`).
    pub fn describe(&self) -> String {
        match &self.tris {
            Tris::Wide(w) => format!("wide ({})", w.simd_path().name()),
            #[cfg(feature = "embree")]
            Tris::Embree(e) => format!("embree ({}, {})", e.version(), e.query_name()),
            _ => self.backend.name().to_string(),
        }
    }

    /// The `wide` BVH, if that is the backend (for measurements).
    pub fn wide(&self) -> Option<&wide::WideBvh> {
        match &self.tris {
            Tris::Wide(w) => Some(w),
            _ => None,
        }
    }

    /// The `wide` BVH, if that is the backend (for tests and measurements).
    pub fn wide_mut(&mut self) -> Option<&mut wide::WideBvh> {
        match &mut self.tris {
            Tris::Wide(w) => Some(w),
            _ => None,
        }
    }

    /// Heap bytes of the triangle structure (nodes, triangles, index maps).
    pub fn memory_bytes(&self) -> usize {
        self.tri_ids.len() * 4
            + match &self.tris {
                Tris::None => 0,
                Tris::Cwbvh(b) => b.memory_bytes(),
                Tris::Wide(w) => w.memory_bytes(),
                #[cfg(feature = "embree")]
                Tris::Embree(e) => e.memory_bytes(),
            }
    }

    /// The backend's closest hit in BVH space: `(t, leaf-order index, barycentrics)`.
    #[inline(always)]
    fn tri_closest(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<(f32, u32, [f32; 2])> {
        // The default backend first, by one compare and branch rather than the match's
        // jump table.
        if let Tris::Wide(w) = &self.tris {
            return w.closest(o.into(), d.into(), tmax);
        }
        match &self.tris {
            Tris::None => None,
            Tris::Cwbvh(b) => b.closest(o.into(), d.into(), tmax),
            Tris::Wide(w) => w.closest(o.into(), d.into(), tmax),
            #[cfg(feature = "embree")]
            Tris::Embree(e) => e.closest(o.into(), d.into(), tmax),
        }
    }

    #[inline(always)]
    fn tri_occluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        if let Tris::Wide(w) = &self.tris {
            return w.occluded(o.into(), d.into(), tmax);
        }
        match &self.tris {
            Tris::None => false,
            Tris::Cwbvh(b) => b.occluded(o.into(), d.into(), tmax),
            Tris::Wide(w) => w.occluded(o.into(), d.into(), tmax),
            #[cfg(feature = "embree")]
            Tris::Embree(e) => e.occluded(o.into(), d.into(), tmax),
        }
    }

    /// Closest hit in `(0, ray.tmax)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let (mut best, tmax) = self.analytic_closest(ray);
        if let Some((t, id, bary)) = self.tri_closest(ray.o * self.scale, ray.d, tmax * self.scale)
        {
            best = Some(self.triangle_hit(t, id, bary));
        }
        best
    }

    /// The triangle hit the backend reported in BVH space, in world space.
    #[inline(always)]
    fn triangle_hit(&self, t: f32, id: u32, bary: [f32; 2]) -> Hit {
        // Barycentrics are invariant under the power-of-two scale (exactly so: every term
        // of the test scales by a power of two).
        Hit {
            t: t / self.scale,
            prim: Prim::Triangle(self.tri_ids[id as usize]),
            bary,
        }
    }

    /// The nearest sphere or cylinder hit and the `tmax` the triangles are then traced
    /// with (the hit's distance, or the ray's own).
    #[inline(always)]
    fn analytic_closest(&self, ray: &Ray) -> (Option<Hit>, f32) {
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        if self.analytic {
            if let Some((t, i)) = self.spheres.intersect(ray, tmax) {
                tmax = t;
                best = Some(Hit {
                    t,
                    prim: Prim::Sphere(i),
                    bary: [0.0; 2],
                });
            }
            if !self.cylinders.prims.is_empty()
                && let Some((t, i)) = self.cylinders.intersect(ray, tmax)
            {
                tmax = t;
                best = Some(Hit {
                    t,
                    prim: Prim::Cylinder(i),
                    bary: [0.0; 2],
                });
            }
        }
        (best, tmax)
    }

    /// Is anything hit in `(0, tmax)`?
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.analytic && (self.spheres.occluded(ray) || self.cylinders.occluded(ray)) {
            return true;
        }
        self.tri_occluded(ray.o * self.scale, ray.d, ray.tmax * self.scale)
    }

    /// Closest hits of a batch of rays: `out[i]` is [`Accel::intersect`]`(&rays[i])`, bit for
    /// bit, whatever the batch. The stream kernel's seam (`kernel::stream`): a backend may
    /// trace the batch as packets, but a ray's hit never depends on its batch-mates, so
    /// images stay a function of the job alone.
    ///
    /// `wide` traces the batch in packets of [`wide::packet::LANES`] consecutive rays
    /// ([`wide::WideBvh::closest_packet`], bit-identical to its single-ray traversal),
    /// spheres and cylinders per ray first as in [`Accel::intersect`]; a remainder of
    /// fewer than [`PACKET_FROM`] rays goes ray by ray. `embree`, where the device has
    /// native 16-ray packets, traces every chunk of 16 (remainders too) as one
    /// `rtcIntersect16` ([`embree::EmbreeAccel::closest_packet`], whose lanes are traced
    /// independently, as its single queries are); `cwbvh` goes ray by ray. (Packets
    /// of diverging rays lose a little on a large tree, but a direction-octant test to
    /// send them ray by ray lost more on coherent ones: `docs/accel.md`.)
    pub fn intersect_many(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        debug_assert_eq!(rays.len(), out.len());
        if let Tris::Wide(w) = &self.tris {
            let lanes = wide::packet::LANES;
            for (rs, os) in rays.chunks(lanes).zip(out.chunks_mut(lanes)) {
                if rs.len() < PACKET_FROM {
                    for (r, o) in rs.iter().zip(os.iter_mut()) {
                        *o = self.intersect(r);
                    }
                    continue;
                }
                let mut p = wide::packet::Packet::EMPTY;
                for (i, (r, o)) in rs.iter().zip(os.iter_mut()).enumerate() {
                    let (best, tmax) = self.analytic_closest(r);
                    *o = best;
                    p.set(i, (r.o * self.scale).into(), r.d.into(), tmax * self.scale);
                }
                let active = (1u32 << rs.len()) - 1;
                let h = w.closest_packet(&p, active);
                let mut m = h.mask;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    os[i] = Some(self.triangle_hit(h.t[i], h.id[i], [h.u[i], h.v[i]]));
                }
            }
            return;
        }
        #[cfg(feature = "embree")]
        if let Tris::Embree(e) = &self.tris
            && e.packets()
        {
            let lanes = embree::LANES;
            for (rs, os) in rays.chunks(lanes).zip(out.chunks_mut(lanes)) {
                let mut p = embree::Packet::new();
                for (i, (r, o)) in rs.iter().zip(os.iter_mut()).enumerate() {
                    let (best, tmax) = self.analytic_closest(r);
                    *o = best;
                    p.set(i, (r.o * self.scale).into(), r.d.into(), tmax * self.scale);
                }
                let active = (1u32 << rs.len()) - 1;
                let hits = e.closest_packet(&mut p, active);
                for (o, h) in os.iter_mut().zip(hits) {
                    if let Some((t, id, bary)) = h {
                        *o = Some(self.triangle_hit(t, id, bary));
                    }
                }
            }
            return;
        }
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.intersect(r);
        }
    }

    /// Occlusion of a batch of rays: `out[i]` is [`Accel::occluded`]`(&rays[i])`; `wide`
    /// traces it in packets as [`Accel::intersect_many`] does (a ray a sphere or cylinder
    /// blocks leaves its packet before the triangles).
    pub fn occluded_many(&self, rays: &[Ray], out: &mut [bool]) {
        debug_assert_eq!(rays.len(), out.len());
        if let Tris::Wide(w) = &self.tris {
            let lanes = wide::packet::LANES;
            for (rs, os) in rays.chunks(lanes).zip(out.chunks_mut(lanes)) {
                if rs.len() < PACKET_FROM {
                    for (r, o) in rs.iter().zip(os.iter_mut()) {
                        *o = self.occluded(r);
                    }
                    continue;
                }
                let mut p = wide::packet::Packet::EMPTY;
                let mut active = 0u32;
                for (i, r) in rs.iter().enumerate() {
                    if self.analytic && (self.spheres.occluded(r) || self.cylinders.occluded(r)) {
                        continue;
                    }
                    active |= 1 << i;
                    p.set(
                        i,
                        (r.o * self.scale).into(),
                        r.d.into(),
                        r.tmax * self.scale,
                    );
                }
                let blocked = w.occluded_packet(&p, active);
                for (i, o) in os.iter_mut().enumerate() {
                    *o = active >> i & 1 == 0 || blocked >> i & 1 != 0;
                }
            }
            return;
        }
        #[cfg(feature = "embree")]
        if let Tris::Embree(e) = &self.tris
            && e.packets()
        {
            let lanes = embree::LANES;
            for (rs, os) in rays.chunks(lanes).zip(out.chunks_mut(lanes)) {
                let mut p = embree::Packet::new();
                let mut active = 0u32;
                for (i, r) in rs.iter().enumerate() {
                    if self.analytic && (self.spheres.occluded(r) || self.cylinders.occluded(r)) {
                        continue;
                    }
                    active |= 1 << i;
                    let (o, tmax) = (r.o * self.scale, r.tmax * self.scale);
                    p.set(i, o.into(), r.d.into(), tmax);
                }
                let blocked = e.occluded_packet(&mut p, active);
                for (i, o) in os.iter_mut().enumerate() {
                    *o = active >> i & 1 == 0 || blocked >> i & 1 != 0;
                }
            }
            return;
        }
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded(r);
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    /// `ray` in the BVH's space, as [`Accel::intersect`] and [`Accel::occluded`] hand it
    /// to the backend.
    pub fn traversal_ray(&self, ray: &Ray) -> TraversalRay {
        TraversalRay {
            o: ray.o * self.scale,
            d: ray.d,
            tmax: ray.tmax * self.scale,
        }
    }

    /// The backend's closest-hit traversal alone (no spheres, no hit record): the raw
    /// rate in-render throughput is measured against. Returns the hit distance in BVH
    /// space and the global triangle index.
    #[inline]
    pub fn closest_raw(&self, r: &TraversalRay) -> Option<(f32, u32)> {
        let hit = match &self.tris {
            // Embree's traversal and triangle test alone, without the re-measured distance:
            // its single-ray `rtcIntersect1`, the fastest way it answers one ray (the render
            // goes through its packet entry point, `embree` module doc).
            #[cfg(feature = "embree")]
            Tris::Embree(e) => e.closest_embree1(r.o.into(), r.d.into(), r.tmax),
            _ => self.tri_closest(r.o, r.d, r.tmax).map(|(t, id, _)| (t, id)),
        };
        hit.map(|(t, id)| (t, self.tri_ids[id as usize]))
    }

    /// The closest triangle hit in BVH space as [`Accel::intersect`] sees it (for `embree`,
    /// with the distance re-measured by the shared triangle test; for the others the same
    /// as [`Accel::closest_raw`]): `(t, global triangle index, barycentrics)`.
    #[inline]
    pub fn closest_traversal(&self, r: &TraversalRay) -> Option<(f32, u32, [f32; 2])> {
        self.tri_closest(r.o, r.d, r.tmax)
            .map(|(t, id, b)| (t, self.tri_ids[id as usize], b))
    }

    /// The backend's occlusion traversal alone.
    #[inline]
    pub fn occluded_raw(&self, r: &TraversalRay) -> bool {
        self.tri_occluded(r.o, r.d, r.tmax)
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
            let with_bvh = Accel::build(&[], spheres.clone(), Backend::default()).unwrap();
            assert!(with_bvh.spheres.bvh.is_some());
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
                    Prim::Triangle(_) | Prim::Cylinder(_) => panic!("only spheres"),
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
