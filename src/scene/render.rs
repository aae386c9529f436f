//! The render-ready scene: immutable, `Send + Sync`, built once from a [`SceneDesc`].

use super::{Camera, IntegratorDesc, SceneDesc};
use crate::accel::{Accel, Backend, Prim, hugepages, sphere::SphereGeom};
use crate::bsdf::Bsdf;
use crate::emitter::Emitter;
use crate::film::filter::FilmSampler;
use crate::math::{
    Frame, INV_PI, INV_TWO_PI, Ray, Vec2, Vec3, Vec3A, cross_a, from_normal_a, normalize_a,
    ray_offset_scale, try_normalize_a,
};
use crate::{Error, Result};
use std::time::Duration;

mod hit_batch;
pub use hit_batch::HitScratch;

/// Everything the kernel needs about a surface point (Mitsuba's `SurfaceInteraction3f`).
///
/// What the BSDF reads (uv, shading frame, `ng`, `dp_du`/`dp_dv`, mesh attributes) is kept
/// as one [`ShadingPoint`](crate::bsdf::ShadingPoint) inside the hit, reached through
/// `Deref` (`hit.frame`, `hit.uv`, …) and handed to BSDFs by reference: the path loop
/// used to copy those 128 bytes into a fresh `ShadingPoint` at every vertex (issue #15).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub t: f32,
    pub p: Vec3,
    /// The BSDF's view of the point (`sp.ng`, the geometric normal flipped with
    /// `flip_normals`, also offsets spawned rays). Its `frame` is the shading frame as Mitsuba's
    /// `SurfaceInteraction::initialize_sh_frame`: `n` the interpolated vertex normal (or
    /// `ng`), `s` the tangent `dp_du` made orthogonal to `n` (Gram–Schmidt), `t = n × s`;
    /// anisotropic BSDFs are oriented by it. `dp_du`/`dp_dv` are the position derivatives
    /// with respect to uv (world space, not normalised), as Mitsuba's `si.dp_du`/`si.dp_dv`:
    /// from the triangle's uvs, or when it has none (or they are degenerate) Mitsuba's
    /// `coordinate_system` of the unflipped face normal; analytic for spheres. `attrs` are
    /// the mesh-attribute values at the hit, per slot of `SceneDesc::attribute_names`.
    pub sp: crate::bsdf::ShadingPoint,
    pub bsdf: u32,
    pub emitter: Option<u32>,
    /// Distance spawned rays start off the surface ([`ray_offset_scale`] at `p`).
    pub offset: f32,
}

impl std::ops::Deref for SurfaceHit {
    type Target = crate::bsdf::ShadingPoint;
    #[inline]
    fn deref(&self) -> &crate::bsdf::ShadingPoint {
        &self.sp
    }
}

impl SurfaceHit {
    /// What the BSDF sees of this hit.
    #[inline]
    pub fn shading_point(&self) -> &crate::bsdf::ShadingPoint {
        &self.sp
    }

    /// A ray leaving the surface along unit `d`, offset off the surface on `d`'s side of
    /// the geometric normal (Mitsuba's `spawn_ray`).
    #[inline]
    pub fn spawn_ray(&self, d: Vec3) -> Ray {
        Ray::new(self.offset_origin(d), d, f32::INFINITY)
    }

    #[inline]
    fn offset_origin(&self, d: Vec3) -> Vec3 {
        self.p + self.ng * self.offset.copysign(self.ng.dot(d))
    }

    /// A shadow ray towards the point `dist` along unit direction `d`, stopping
    /// `SHADOW_EPSILON` short of it; `dist = ∞` for environment emitters. As Mitsuba's
    /// `spawn_ray_to`, the ray is aimed at the point from the *offset* origin: keeping `d`
    /// would displace its end sideways by the offset, which far from the origin (offset
    /// ≈ 9 units at 1e5) runs shadow rays into the light's own surface.
    #[inline]
    pub fn spawn_shadow_ray(&self, d: Vec3, dist: f32) -> Ray {
        if !dist.is_finite() {
            return self.spawn_ray(d);
        }
        let o = self.offset_origin(d);
        let to = self.p + d * dist - o;
        let len = to.length();
        if len.is_nan() || len <= 0.0 {
            return Ray::new(o, d, 0.0);
        }
        Ray::new(o, to / len, len * (1.0 - crate::math::SHADOW_EPSILON))
    }
}

/// Mitsuba's `SurfaceInteraction::initialize_sh_frame`: `s` is `dp_du` made orthogonal to
/// the shading normal, `t = n × s`; where `dp_du` is zero (or parallel to `n`) the frame
/// falls back to `coordinate_system(n)`, as Mitsuba does for a zero `dp_du`.
#[inline]
pub fn shading_frame(n: Vec3, dp_du: Vec3) -> Frame {
    shading_frame_a(n.into(), dp_du.into())
}

/// [`shading_frame`] on `Vec3A` (the one definition: the `Vec3A` helpers give `Vec3`'s
/// bits, `math::tests::vec3a_helpers_give_vec3_bits`).
#[inline(always)]
fn shading_frame_a(n: Vec3A, dp_du: Vec3A) -> Frame {
    match try_normalize_a(dp_du - n * n.dot(dp_du)) {
        Some(s) => Frame {
            s: s.into(),
            t: cross_a(n, s).into(),
            n: n.into(),
        },
        None => Frame::from_normal(n.into()),
    }
}

/// `cylinder.cpp`'s `compute_surface_interaction` at the ray point `p_ray`: `uv = (φ / 2π,
/// z / length)`, `dp_du = 2π (−y, x, 0)`, `dp_dv = (0, 0, length)` (object space, mapped by
/// the rigid `to_world`), the normal `normalize(dp_du × dp_dv)` (negated by
/// `flip_normals`), and the point moved along it onto the tube to undo round-off.
/// Returns (p, n, uv, dp_du, dp_dv).
#[inline]
pub fn cylinder_surface(c: &super::Cylinder, p_ray: Vec3) -> (Vec3, Vec3, Vec2, Vec3, Vec3) {
    let local = c.to_world.inverse().transform_point3(p_ray);
    let mut phi = local.y.atan2(local.x);
    if phi < 0.0 {
        phi += 2.0 * std::f32::consts::PI;
    }
    let uv = Vec2::new(phi * INV_TWO_PI, local.z / c.length);
    let dp_du = c
        .to_world
        .transform_vector3(Vec3::new(-local.y, local.x, 0.0) * (2.0 * std::f32::consts::PI));
    let dp_dv = c.to_world.transform_vector3(Vec3::new(0.0, 0.0, c.length));
    let mut n = dp_du.cross(dp_dv).normalize();
    let rho = (local.x * local.x + local.y * local.y).sqrt();
    let p = p_ray + n * (c.radius - rho);
    if c.flip_normals {
        n = -n;
    }
    (p, n, uv, dp_du, dp_dv)
}

/// Mitsuba's `Emitter::set_scene` for `directional`: the radius of the bounding sphere of
/// the scene's bounding box (`BoundingBox::bounding_sphere`: centre at the box centre,
/// radius to a corner), enlarged by `RayEpsilon` (`89 · 2⁻²⁴`), at least `RayEpsilon`.
fn fit_directional_lights(desc: &mut SceneDesc) {
    if !desc
        .emitters
        .iter()
        .any(|e| matches!(e, Emitter::Directional(_)))
    {
        return;
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for m in &desc.meshes {
        for &p in &m.positions {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    for s in &desc.spheres {
        lo = lo.min(s.center - Vec3::splat(s.radius));
        hi = hi.max(s.center + Vec3::splat(s.radius));
    }
    for c in &desc.cylinders {
        let [a, b] = c.bounds();
        (lo, hi) = (lo.min(a), hi.max(b));
    }
    let ray_epsilon = 89.0 * f32::EPSILON / 2.0;
    let radius = if lo.x <= hi.x {
        (hi - (lo + hi) * 0.5).length()
    } else {
        0.0
    };
    let radius = (radius * (1.0 + ray_epsilon)).max(ray_epsilon);
    for e in &mut desc.emitters {
        if let Emitter::Directional(d) = e {
            d.bsphere_radius = radius;
        }
    }
}

/// The scene, ready to render.
pub struct Scene {
    pub desc: SceneDesc,
    accel: Accel,
    /// Global triangle index → mesh index.
    tri_mesh: Vec<u32>,
    /// First global triangle of each mesh.
    mesh_first_tri: Vec<u32>,
    /// Per mesh that has attributes a texture reads: for each slot of
    /// `desc.attribute_names`, the index of that attribute in the mesh (`None`: absent).
    mesh_attr_slots: Vec<Option<[Option<u32>; crate::texture::MAX_ATTRIBUTE_SLOTS]>>,
    /// The environment emitter (`constant`/`envmap`), at most one, as in Mitsuba.
    env: Option<u32>,
    /// Film position sampling from the reconstruction filter.
    film_sampler: FilmSampler,
    /// `floor` of [`ray_offset_scale`]: `min(1, largest extent of the geometry's bounds)`.
    offset_floor: f32,
    /// [`Bsdf::has_smooth`] per BSDF, computed once: the path loop asks at every vertex,
    /// and for nested BSDFs (`twosided`, `blendbsdf`, `mask`, …) the answer is a recursive
    /// walk behind a call.
    bsdf_smooth: Vec<bool>,
    /// How the kernel traces this scene's `path` samples (same image either way).
    kernel_mode: crate::kernel::KernelMode,
    /// Fewest samples a kernel call streams ([`crate::kernel::STREAM_MIN_SAMPLES`]).
    stream_min_samples: u64,
    /// Per mesh: no uvs and no texture-read attributes, the case [`Scene::surface_hits`]
    /// computes across a batch.
    mesh_plain: Vec<bool>,
    /// The vector form of that batch arithmetic this CPU runs.
    hit_simd: hit_batch::HitSimd,
    /// Whether the meshes' per-triangle and per-vertex arrays outgrow a core's L2, so that
    /// [`Scene::surface_hits`] prefetches a batch's reads stage by stage.
    prefetch_records: bool,
}

impl Scene {
    /// [`Scene::build_with`] the default acceleration backend.
    pub fn build(desc: SceneDesc) -> Result<Scene> {
        Scene::build_with(desc, Backend::default())
    }

    /// Builds the acceleration structure with `backend`; checks cross-references so the
    /// kernel can index without bounds surprises.
    pub fn build_with(mut desc: SceneDesc, backend: Backend) -> Result<Scene> {
        fit_directional_lights(&mut desc);
        let nb = desc.bsdfs.len() as u32;
        let ne = desc.emitters.len() as u32;
        let mut tris = Vec::with_capacity(desc.triangle_count());
        let mut tri_mesh = Vec::with_capacity(desc.triangle_count());
        let mut mesh_first_tri = Vec::with_capacity(desc.meshes.len());
        for (mi, m) in desc.meshes.iter().enumerate() {
            if m.bsdf >= nb || m.emitter.is_some_and(|e| e >= ne) {
                return Err(Error::Invalid(format!(
                    "mesh `{}`: BSDF or emitter index out of range",
                    m.name
                )));
            }
            if !m.normals.is_empty() && m.normals.len() != m.positions.len()
                || !m.uvs.is_empty() && m.uvs.len() != m.positions.len()
            {
                return Err(Error::Invalid(format!(
                    "mesh `{}`: {} positions but {} normals and {} uvs",
                    m.name,
                    m.positions.len(),
                    m.normals.len(),
                    m.uvs.len()
                )));
            }
            mesh_first_tri.push(tris.len() as u32);
            for (ti, idx) in m.indices.iter().enumerate() {
                if idx.iter().any(|&i| i as usize >= m.positions.len()) {
                    return Err(Error::Invalid(format!(
                        "mesh `{}`: triangle {ti} has a vertex index out of range ({} vertices)",
                        m.name,
                        m.positions.len()
                    )));
                }
                tris.push(idx.map(|i| m.positions[i as usize]));
                tri_mesh.push(mi as u32);
            }
        }
        for s in &desc.spheres {
            if s.bsdf >= nb || s.emitter.is_some_and(|e| e >= ne) {
                return Err(Error::Invalid(
                    "sphere: BSDF or emitter index out of range".into(),
                ));
            }
        }
        for c in &desc.cylinders {
            if c.bsdf >= nb || c.emitter.is_some_and(|e| e >= ne) {
                return Err(Error::Invalid(
                    "cylinder: BSDF or emitter index out of range".into(),
                ));
            }
        }
        let envs: Vec<u32> = (0..ne)
            .filter(|&i| desc.emitters[i as usize].is_environment())
            .collect();
        if envs.len() > 1 {
            return Err(Error::Invalid(
                "more than one environment emitter (constant/envmap): Mitsuba allows only one"
                    .into(),
            ));
        }
        let spheres = desc
            .spheres
            .iter()
            .map(|s| SphereGeom {
                center: s.center,
                radius: s.radius,
            })
            .collect();
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in tris.iter().flatten() {
            (lo, hi) = (lo.min(*p), hi.max(*p));
        }
        for s in &desc.spheres {
            let r = Vec3::splat(s.radius);
            (lo, hi) = (lo.min(s.center - r), hi.max(s.center + r));
        }
        for c in &desc.cylinders {
            let [a, b] = c.bounds();
            (lo, hi) = (lo.min(a), hi.max(b));
        }
        let extent = (hi - lo).max_element();
        let offset_floor = if extent > 0.0 && extent.is_finite() {
            extent.min(1.0)
        } else {
            1.0
        };
        let cylinders = desc.cylinders.iter().map(|c| c.geom()).collect();
        if desc.attribute_names.len() > crate::texture::MAX_ATTRIBUTE_SLOTS {
            return Err(Error::Invalid(format!(
                "{} mesh-attribute names are read by textures; at most {} are supported",
                desc.attribute_names.len(),
                crate::texture::MAX_ATTRIBUTE_SLOTS
            )));
        }
        let mut mesh_attr_slots = Vec::with_capacity(desc.meshes.len());
        for m in &desc.meshes {
            let mut slots = [None; crate::texture::MAX_ATTRIBUTE_SLOTS];
            for (slot, name) in desc.attribute_names.iter().enumerate() {
                if let Some(ai) = m.attributes.iter().position(|a| &a.name == name) {
                    let a = &m.attributes[ai];
                    let n = if a.per_face() {
                        m.indices.len()
                    } else {
                        m.positions.len()
                    };
                    if !matches!(a.dim, 1 | 3) || a.data.len() != n * a.dim as usize {
                        return Err(Error::Invalid(format!(
                            "mesh `{}`: attribute \"{name}\" has dimension {} and {} values for \
                             {n} elements; expected dimension 1 or 3",
                            m.name,
                            a.dim,
                            a.data.len()
                        )));
                    }
                    slots[slot] = Some(ai as u32);
                }
            }
            mesh_attr_slots.push(slots.iter().any(Option::is_some).then_some(slots));
        }
        let accel = Accel::build_with_cylinders(tris, spheres, cylinders, backend)?;
        // Hit reconstruction reads each hit's indices, positions and normals at random
        // (`surface_hits`): for a million-triangle mesh, tens of MiB that 4 KiB pages map
        // with a TLB miss a read. The arrays were filled by the loader, so they are
        // collapsed in place rather than allocated huge (same bytes either way). No gain
        // measured on the AVX2 EPYC of `docs/accel.md` stop 33, whose TLB covers it.
        for m in &desc.meshes {
            hugepages::collapse(&m.indices);
            hugepages::collapse(&m.positions);
            hugepages::collapse(&m.normals);
            hugepages::collapse(&m.uvs);
        }
        hugepages::collapse(&tri_mesh);
        Ok(Scene {
            bsdf_smooth: desc.bsdfs.iter().map(Bsdf::has_smooth).collect(),
            kernel_mode: crate::kernel::KernelMode::default(),
            stream_min_samples: crate::kernel::STREAM_MIN_SAMPLES,
            mesh_plain: desc
                .meshes
                .iter()
                .zip(&mesh_attr_slots)
                .map(|(m, a)| m.uvs.is_empty() && a.is_none())
                .collect(),
            hit_simd: hit_batch::HitSimd::detect(),
            prefetch_records: hit_batch::record_bytes(&desc.meshes)
                > hit_batch::PREFETCH_FROM_BYTES,
            offset_floor,
            env: envs.first().copied(),
            film_sampler: FilmSampler::new(desc.film.filter),
            desc,
            accel,
            tri_mesh,
            mesh_first_tri,
            mesh_attr_slots,
        })
    }

    /// The attribute values of mesh `m` (attribute index per slot `slots`) at its triangle
    /// `tri` (vertices `idx`, barycentrics `b`), for every slot its textures may read. Out
    /// of line and taken only for meshes a texture reads attributes of, so the common hit
    /// writes the constant [`crate::texture::NO_ATTRIBUTES`] straight into its record.
    #[cold]
    #[inline(never)]
    fn mesh_attributes(
        &self,
        slots: &[Option<u32>; crate::texture::MAX_ATTRIBUTE_SLOTS],
        m: &super::Mesh,
        tri: usize,
        idx: [usize; 3],
        b: [f32; 3],
    ) -> crate::texture::AttributeValues {
        let mut out = crate::texture::NO_ATTRIBUTES;
        let idx = idx.map(|i| i as u32);
        for (o, s) in out.iter_mut().zip(slots) {
            if let Some(ai) = s {
                *o = m.attributes[*ai as usize].eval(tri, idx, b);
            }
        }
        out
    }

    /// The surface record of the hit at distance `t`, barycentrics `bary`, on global
    /// triangle `g` (see [`Scene::intersect`] for the conventions).
    ///
    /// The vector arithmetic runs on `Vec3A` (one SSE op per step; `Vec3` takes two or
    /// three, issue #15) with exactly the `Vec3` operations and operation order it replaced
    /// ([`crate::math::cross_a`], [`normalize_a`], [`try_normalize_a`]), so the record is
    /// bit-identical to the scalar one.
    ///
    /// Inlined: as a call, both it and [`Scene::intersect`] copied the 160-byte record
    /// (`memcpy`) instead of building it in the caller's `Option` (callgrind, issue #15).
    #[inline]
    fn triangle_hit(&self, ray: &Ray, t: f32, bary: [f32; 2], g: u32) -> SurfaceHit {
        let mi = self.tri_mesh[g as usize];
        let m = &self.desc.meshes[mi as usize];
        // SAFETY: `mesh_first_tri` has one entry per mesh and `tri_mesh` holds only mesh
        // indices (both built together in `build_with`, private and never changed).
        let first = unsafe { *self.mesh_first_tri.get_unchecked(mi as usize) };
        let local = (g - first) as usize;
        let [i0, i1, i2] = m.indices[local].map(|i| i as usize);
        let pos = |i: usize| Vec3A::from(m.positions[i]);
        let (p0, p1, p2) = (pos(i0), pos(i1), pos(i2));
        let (e1, e2) = (p1 - p0, p2 - p0);
        // Barycentrics of the hit point: the backend's triangle test computed them on this
        // triangle (the BVH's copy, scaled by a power of two, which leaves them unchanged),
        // so they are reused rather than intersecting again.
        let b1 = bary[0].clamp(0.0, 1.0);
        let b2 = bary[1].clamp(0.0, 1.0 - b1);
        let b0 = 1.0 - b1 - b2;
        let p = p0 * b0 + p1 * b1 + p2 * b2;
        let face_n = normalize_a(cross_a(e1, e2));
        let mut ng = face_n;
        let has_normals = !m.normals.is_empty();
        let mut ns = if has_normals {
            // As long as the positions (checked in `build_with`): the vertex indices,
            // already checked against the positions, then need no checks of their own.
            let normals = &m.normals[..m.positions.len()];
            let nv = |i: usize| Vec3A::from(normals[i]);
            try_normalize_a(nv(i0) * b0 + nv(i1) * b1 + nv(i2) * b2).unwrap_or(ng)
        } else {
            ng
        };
        if m.flip_normals {
            ng = -ng;
            ns = -ns;
        }
        // The uv derivatives where the triangle has a non-degenerate uv parameterisation,
        // else Mitsuba's default tangents of the unflipped face normal (`mesh.cpp`),
        // computed only then.
        let (uv, uv_tangents) = if m.uvs.is_empty() {
            (Vec2::new(b1, b2), None)
        } else {
            let uvs = &m.uvs[..m.positions.len()];
            let (uv0, uv1, uv2) = (uvs[i0], uvs[i1], uvs[i2]);
            let (duv0, duv1) = (uv1 - uv0, uv2 - uv0);
            let det = duv0.x * duv1.y - duv0.y * duv1.x;
            let tangents = (det != 0.0).then(|| {
                let inv_det = 1.0 / det;
                (
                    (e1 * duv1.y - e2 * duv0.y) * inv_det,
                    (e2 * duv0.x - e1 * duv1.x) * inv_det,
                )
            });
            (uv0 * b0 + uv1 * b1 + uv2 * b2, tangents)
        };
        // Without uv tangents, `dp_du` is the face normal's `coordinate_system` tangent,
        // already a unit vector orthogonal to the face normal: where the shading normal is
        // that face normal (no vertex normals), Mitsuba's Gram–Schmidt leaves it as it is
        // (up to rounding), so the frame is taken directly, `t = n × s` as
        // `initialize_sh_frame` (negated with the normal under `flip_normals`).
        let (dp_du, dp_dv, frame) = match uv_tangents {
            Some((du, dv)) => (du.into(), dv.into(), shading_frame_a(ns, du)),
            None => {
                let (s, t) = from_normal_a(face_n);
                let frame = if has_normals {
                    shading_frame_a(ns, s)
                } else {
                    Frame {
                        s: s.into(),
                        t: cross_a(ns, s).into(),
                        n: ns.into(),
                    }
                };
                (s.into(), t.into(), frame)
            }
        };
        let p = if p.is_finite() { p.into() } else { ray.at(t) };
        // SAFETY: `mesh_attr_slots` has one entry per mesh (built in `build_with`, private
        // and never changed) and `mi` is a mesh index from `tri_mesh`.
        let attrs = match unsafe { self.mesh_attr_slots.get_unchecked(mi as usize) } {
            None => crate::texture::NO_ATTRIBUTES,
            Some(slots) => self.mesh_attributes(slots, m, local, [i0, i1, i2], [b0, b1, b2]),
        };
        SurfaceHit {
            t,
            p,
            offset: ray_offset_scale(p, self.offset_floor),
            sp: crate::bsdf::ShadingPoint {
                uv,
                frame,
                ng: ng.into(),
                dp_du,
                dp_dv,
                attrs,
            },
            bsdf: m.bsdf,
            emitter: m.emitter,
        }
    }

    pub fn camera(&self) -> &Camera {
        &self.desc.camera
    }
    /// Maps a sample's film dimensions to a film position (filter importance sampling).
    pub fn film_sampler(&self) -> &FilmSampler {
        &self.film_sampler
    }
    /// How the kernel traces `path` samples ([`crate::kernel::KernelMode`]).
    pub fn kernel_mode(&self) -> crate::kernel::KernelMode {
        self.kernel_mode
    }

    /// Picks the kernel's form; the image does not change with it.
    pub fn set_kernel_mode(&mut self, mode: crate::kernel::KernelMode) {
        self.kernel_mode = mode;
    }

    /// Fewest samples (pixels × samples per pixel) a kernel call hands the stream kernel
    /// in [`crate::kernel::KernelMode::Stream`]; smaller calls run the scalar loop.
    pub fn stream_min_samples(&self) -> u64 {
        self.stream_min_samples
    }

    /// Sets [`Scene::stream_min_samples`] (1: every call streams, as the tests that hold
    /// the two forms equal need); the image does not change with it.
    pub fn set_stream_min_samples(&mut self, samples: u64) {
        self.stream_min_samples = samples;
    }

    pub fn integrator(&self) -> &IntegratorDesc {
        &self.desc.integrator
    }
    pub fn bsdf(&self, i: u32) -> &Bsdf {
        &self.desc.bsdfs[i as usize]
    }
    /// `self.bsdf(i).has_smooth()`, from the table built with the scene.
    #[inline]
    pub fn bsdf_has_smooth(&self, i: u32) -> bool {
        self.bsdf_smooth[i as usize]
    }
    pub fn emitters(&self) -> &[Emitter] {
        &self.desc.emitters
    }
    /// The probability of choosing any one emitter for next-event estimation: uniform, as
    /// Mitsuba's `sample_emitter` (0 without emitters).
    #[inline]
    pub fn light_selection_pdf(&self) -> f32 {
        let n = self.desc.emitters.len();
        if n > 0 { 1.0 / n as f32 } else { 0.0 }
    }
    pub fn environment(&self) -> Option<(u32, &Emitter)> {
        self.env.map(|i| (i, &self.desc.emitters[i as usize]))
    }
    pub fn bvh_build_time(&self) -> Duration {
        self.accel.build_time
    }
    pub fn triangle_count(&self) -> usize {
        self.accel.triangle_count()
    }

    /// The acceleration structure (for raw-traversal measurements).
    pub fn accel(&self) -> &Accel {
        &self.accel
    }

    /// `ray` as the BVH traverses it (see [`crate::accel::TraversalRay`]).
    pub fn traversal_ray(&self, ray: &Ray) -> crate::accel::TraversalRay {
        self.accel.traversal_ray(ray)
    }

    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel.occluded(ray)
    }

    /// The shape and primitive the closest hit along `ray` lies on, for the `aov`
    /// integrator's `shape_index` / `prim_index`: shapes numbered meshes first, then
    /// spheres, then cylinders (each in load order); the primitive is the triangle's index
    /// within its mesh (0 for the analytic shapes, as Mitsuba's).
    pub fn shape_and_primitive(&self, ray: &Ray) -> Option<[u32; 2]> {
        let hit = self.accel.intersect(ray)?;
        let (meshes, spheres) = (
            self.desc.meshes.len() as u32,
            self.desc.spheres.len() as u32,
        );
        Some(match hit.prim {
            Prim::Triangle(g) => {
                let mi = self.tri_mesh[g as usize];
                [mi, g - self.mesh_first_tri[mi as usize]]
            }
            Prim::Sphere(i) => [meshes + i, 0],
            Prim::Cylinder(i) => [meshes + spheres + i, 0],
        })
    }

    /// Closest surface hit, with Mitsuba's surface-interaction conventions: geometric normal
    /// from the triangle winding `(p1 − p0) × (p2 − p0)`, shading normal interpolated from
    /// vertex normals, uv interpolated (or the barycentrics `(b1, b2)` without uvs);
    /// `flip_normals` negates both normals.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let hit = self.accel.intersect(ray)?;
        Some(self.surface_hit(ray, hit))
    }

    /// The surface record of `hit`, found along `ray` by the accelerator
    /// ([`Scene::intersect`] is the accelerator's closest hit and this).
    #[inline]
    pub fn surface_hit(&self, ray: &Ray, hit: crate::accel::Hit) -> SurfaceHit {
        match hit.prim {
            Prim::Triangle(g) => self.triangle_hit(ray, hit.t, hit.bary, g),
            Prim::Sphere(i) => {
                let p_ray = ray.at(hit.t);
                let s = &self.desc.spheres[i as usize];
                let mut n = ((p_ray - s.center) / s.radius).normalize();
                // Object space (`sphere.cpp`: `m_to_object`): the inverse of the orthogonal
                // `rotation` is its transpose.
                let local = s.rotation.transpose() * n;
                // Project onto the sphere for a precise position (Mitsuba does the same).
                let p = s.center + n * s.radius;
                if s.flip_normals {
                    n = -n;
                }
                let mut u = local.y.atan2(local.x) * INV_TWO_PI;
                if u < 0.0 {
                    u += 1.0;
                }
                let v = local.z.clamp(-1.0, 1.0).acos() * INV_PI;
                // `sphere.cpp`: dp/du = 2π r (−y, x, 0), dp/dv = π r (z cos φ, z sin φ, −ρ)
                // in the sphere's frame (ρ the distance to the axis; (1, 0, 0) at a pole).
                let l = local.normalize();
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                let dp_du = s.rotation
                    * Vec3::new(-l.y, l.x, 0.0)
                    * (s.radius * 2.0 * std::f32::consts::PI);
                let dp_dv = s.rotation
                    * if rho == 0.0 {
                        Vec3::X
                    } else {
                        Vec3::new(l.z * l.x / rho, l.z * l.y / rho, -rho)
                    }
                    * (s.radius * std::f32::consts::PI);
                SurfaceHit {
                    t: hit.t,
                    p,
                    offset: ray_offset_scale(p, self.offset_floor),
                    sp: crate::bsdf::ShadingPoint {
                        uv: Vec2::new(u, v),
                        frame: shading_frame(n, dp_du),
                        ng: n,
                        dp_du,
                        dp_dv,
                        attrs: crate::texture::NO_ATTRIBUTES,
                    },
                    bsdf: s.bsdf,
                    emitter: s.emitter,
                }
            }
            Prim::Cylinder(i) => {
                let c = &self.desc.cylinders[i as usize];
                let (p, ng, uv, dp_du, dp_dv) = cylinder_surface(c, ray.at(hit.t));
                SurfaceHit {
                    t: hit.t,
                    p,
                    offset: ray_offset_scale(p, self.offset_floor),
                    sp: crate::bsdf::ShadingPoint {
                        uv,
                        frame: shading_frame(ng, dp_du),
                        ng,
                        dp_du,
                        dp_dv,
                        attrs: crate::texture::NO_ATTRIBUTES,
                    },
                    bsdf: c.bsdf,
                    emitter: c.emitter,
                }
            }
        }
    }
}
