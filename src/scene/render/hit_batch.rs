//! Surface records for a batch of hits (the stream kernel's, [`crate::kernel::stream`]),
//! with the arithmetic of the commonest case in structure-of-arrays form across the batch.
//!
//! The common case is a triangle of a mesh without uvs and without attributes a texture
//! reads — every mesh of the scenes issue #15 measures (the Cornell box's OBJ walls, the
//! bunny and the terrain PLYs, whose vertex normals the loader computes as Mitsuba does).
//! Its record is the face normal, the barycentric point, the interpolated shading normal,
//! Mitsuba's `coordinate_system` tangent of the face normal made orthogonal to the shading
//! normal, and the ray offset: some hundred IEEE operations that the single-hit path
//! ([`Scene::triangle_hit`]) spends on `Vec3A` lanes with shuffles between them, and here
//! run as plain `f32` loops over 16 hits that the compiler vectorises (16 hits in a
//! handful of vector ops each). Every lane performs exactly the single-hit operations in
//! the same order (no fused multiply-add: Rust never contracts), so the records are the
//! same bits — held by the stream kernel's bit-equality tests (`tests/stream.rs`) and by
//! `batch_records_equal_single_records` below. Other hits (meshes with normals, uvs or
//! attributes; spheres; cylinders) take the single-hit path.

use super::{Scene, SurfaceHit};
use crate::accel::{Hit, Prim};
use crate::math::{Frame, RAY_EPSILON, Ray, Vec2, Vec3, prefetch};
use std::mem::MaybeUninit;

/// Hits computed together.
const LANES: usize = 16;

/// Mesh data above which [`Scene::surface_hits`] prefetches its reads: a core's L2 on the
/// machines measured (1 MiB, AMD EPYC); below it the reads hit cache and the prefetch
/// passes would only be work (measured: cbox's instruction count rose, large-mesh's render
/// time fell, `docs/accel.md`).
pub(super) const PREFETCH_FROM_BYTES: usize = 1 << 20;

/// The bytes of the arrays a triangle's record reads: the triangle → mesh map (4 bytes per
/// triangle), vertex indices, positions and normals.
pub(super) fn record_bytes(meshes: &[crate::scene::Mesh]) -> usize {
    meshes
        .iter()
        .map(|m| m.indices.len() * (12 + 4) + (m.positions.len() + m.normals.len()) * 12)
        .sum()
}

/// Scratch space of [`Scene::surface_hits`], made once per batch owner (about 5 KB, too
/// much to clear per call): lanes past a group's count hold stale values, computed on and
/// never read.
#[derive(Default)]
pub struct HitScratch(Soa);

/// The structure-of-arrays inputs and outputs of one group of [`LANES`] plain hits.
#[derive(Default)]
struct Soa {
    // Inputs: the triangle's vertices, the traversal's barycentrics, the ray.
    p0: [[f32; LANES]; 3],
    p1: [[f32; LANES]; 3],
    p2: [[f32; LANES]; 3],
    /// The vertex normals (zero where the mesh has none: `has_n` is then 0).
    n0: [[f32; LANES]; 3],
    n1: [[f32; LANES]; 3],
    n2: [[f32; LANES]; 3],
    has_n: [u32; LANES],
    bu: [f32; LANES],
    bv: [f32; LANES],
    /// The sign bit where the mesh flips its normals, else 0: XOR-ed in, it is the single
    /// path's negation bit for bit (NaN included).
    flip: [u32; LANES],
    o: [[f32; LANES]; 3],
    d: [[f32; LANES]; 3],
    t: [f32; LANES],
    // Outputs.
    p: [[f32; LANES]; 3],
    n: [[f32; LANES]; 3],
    ng: [[f32; LANES]; 3],
    s: [[f32; LANES]; 3],
    fs: [[f32; LANES]; 3],
    tt: [[f32; LANES]; 3],
    ft: [[f32; LANES]; 3],
    b: [[f32; LANES]; 2],
    offset: [f32; LANES],
}

/// `f32::clamp` without its `min ≤ max` assertion (which stops vectorisation): the same
/// two compares in the same order.
#[inline(always)]
fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi { hi } else { x }
}

/// The plain-mesh record's arithmetic for every lane: [`Scene::triangle_hit`]'s statements
/// for a mesh without normals, uvs or attributes, spelled per component.
#[inline(always)]
fn compute(v: &mut Soa, floor: f32) {
    for l in 0..LANES {
        let (x0, y0, z0) = (v.p0[0][l], v.p0[1][l], v.p0[2][l]);
        let (x1, y1, z1) = (v.p1[0][l], v.p1[1][l], v.p1[2][l]);
        let (x2, y2, z2) = (v.p2[0][l], v.p2[1][l], v.p2[2][l]);
        let (e1x, e1y, e1z) = (x1 - x0, y1 - y0, z1 - z0);
        let (e2x, e2y, e2z) = (x2 - x0, y2 - y0, z2 - z0);
        let b1 = clamp(v.bu[l], 0.0, 1.0);
        let b2 = clamp(v.bv[l], 0.0, 1.0 - b1);
        let b0 = 1.0 - b1 - b2;
        let px = x0 * b0 + x1 * b1 + x2 * b2;
        let py = y0 * b0 + y1 * b1 + y2 * b2;
        let pz = z0 * b0 + z1 * b1 + z2 * b2;
        // `cross_a(e1, e2)`, then `normalize_a`: v · (1 / √((x² + y²) + z²)).
        let cx = e1y * e2z - e2y * e1z;
        let cy = e1z * e2x - e2z * e1x;
        let cz = e1x * e2y - e2x * e1y;
        let r = 1.0 / (cx * cx + cy * cy + cz * cz).sqrt();
        let (nx, ny, nz) = (cx * r, cy * r, cz * r);
        // `from_normal_a(face_n)` (Mitsuba's `coordinate_system`) of the unflipped normal.
        let sign = 1.0f32.copysign(nz);
        let a = -1.0 / (sign + nz);
        let (qx, qy, qz) = (nx * nx * a, ny * ny * a, nx * ny * a);
        let (sx, sy, sz) = (qx * sign + 1.0, qz * sign + -0.0, -nx * sign + -0.0);
        let (tx, ty, tz) = (qz + -0.0, qy + sign, -ny + -0.0);
        // The shading normal: the interpolated vertex normal where it normalises
        // (`try_normalize_a`: one unsigned compare on the bits of v·v), else the face normal.
        let ivx = v.n0[0][l] * b0 + v.n1[0][l] * b1 + v.n2[0][l] * b2;
        let ivy = v.n0[1][l] * b0 + v.n1[1][l] * b1 + v.n2[1][l] * b2;
        let ivz = v.n0[2][l] * b0 + v.n1[2][l] * b1 + v.n2[2][l] * b2;
        let dv = ivx * ivx + ivy * ivy + ivz * ivz;
        let ok = dv.to_bits().wrapping_sub(1) < 0x7f7f_ffff;
        let rv = 1.0 / dv.sqrt();
        let has_n = v.has_n[l] != 0;
        let use_v = has_n && ok;
        let (svx, svy, svz) = if use_v {
            (ivx * rv, ivy * rv, ivz * rv)
        } else {
            (nx, ny, nz)
        };
        // Flipped normals.
        let f = v.flip[l];
        let neg = |x: f32| f32::from_bits(x.to_bits() ^ f);
        let (gx, gy, gz) = (neg(nx), neg(ny), neg(nz));
        let (mx, my, mz) = (neg(svx), neg(svy), neg(svz));
        // The frame: with vertex normals `shading_frame_a(ns, s)` (Gram–Schmidt of the
        // face tangent against ns, `Frame::from_normal(ns)` where that degenerates);
        // without, `s` as it is and `t = ns × s`.
        let dd = mx * sx + my * sy + mz * sz;
        let (ux, uy, uz) = (sx - mx * dd, sy - my * dd, sz - mz * dd);
        let du = ux * ux + uy * uy + uz * uz;
        let ok_u = du.to_bits().wrapping_sub(1) < 0x7f7f_ffff;
        let ru = 1.0 / du.sqrt();
        let (gsx, gsy, gsz) = (ux * ru, uy * ru, uz * ru);
        // `Frame::from_normal(ns)`: the same roundings as `from_normal_a`.
        let sign2 = 1.0f32.copysign(mz);
        let a2 = -1.0 / (sign2 + mz);
        let (q2x, q2y, q2z) = (mx * mx * a2, my * my * a2, mx * my * a2);
        let (hsx, hsy, hsz) = (q2x * sign2 + 1.0, q2z * sign2 + -0.0, -mx * sign2 + -0.0);
        let (htx, hty, htz) = (q2z + -0.0, q2y + sign2, -my + -0.0);
        let (fsx, fsy, fsz) = if !has_n {
            (sx, sy, sz)
        } else if ok_u {
            (gsx, gsy, gsz)
        } else {
            (hsx, hsy, hsz)
        };
        let cfx = my * fsz - fsy * mz;
        let cfy = mz * fsx - fsz * mx;
        let cfz = mx * fsy - fsx * my;
        let (fx, fy, fz) = if has_n && !ok_u {
            (htx, hty, htz)
        } else {
            (cfx, cfy, cfz)
        };
        // A non-finite barycentric point falls back to the ray's point.
        let finite = px.is_finite() && py.is_finite() && pz.is_finite();
        let t = v.t[l];
        let px = if finite {
            px
        } else {
            v.o[0][l] + v.d[0][l] * t
        };
        let py = if finite {
            py
        } else {
            v.o[1][l] + v.d[1][l] * t
        };
        let pz = if finite {
            pz
        } else {
            v.o[2][l] + v.d[2][l] * t
        };
        v.p[0][l] = px;
        v.p[1][l] = py;
        v.p[2][l] = pz;
        v.n[0][l] = mx;
        v.n[1][l] = my;
        v.n[2][l] = mz;
        v.ng[0][l] = gx;
        v.ng[1][l] = gy;
        v.ng[2][l] = gz;
        v.s[0][l] = sx;
        v.s[1][l] = sy;
        v.s[2][l] = sz;
        v.fs[0][l] = fsx;
        v.fs[1][l] = fsy;
        v.fs[2][l] = fsz;
        v.tt[0][l] = tx;
        v.tt[1][l] = ty;
        v.tt[2][l] = tz;
        v.ft[0][l] = fx;
        v.ft[1][l] = fy;
        v.ft[2][l] = fz;
        v.b[0][l] = b1;
        v.b[1][l] = b2;
        // `ray_offset_scale`: ε · (floor + max(|x|, |y|, |z|)).
        v.offset[l] = RAY_EPSILON * (floor + px.abs().max(py.abs()).max(pz.abs()));
    }
}

/// [`compute`] compiled for AVX2 (two 8-lane ops per step instead of four SSE ones).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn compute_avx2(v: &mut Soa, floor: f32) {
    compute(v, floor)
}

/// [`compute`] compiled for AVX-512 (one 16-lane op per step).
///
/// # Safety
/// The CPU must support AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn compute_avx512(v: &mut Soa, floor: f32) {
    compute(v, floor)
}

/// The widest vector form of [`compute`] this CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum HitSimd {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl HitSimd {
    pub(crate) fn detect() -> HitSimd {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return HitSimd::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return HitSimd::Avx2;
            }
        }
        HitSimd::Baseline
    }

    #[inline]
    fn run(self, v: &mut Soa, floor: f32) {
        match self {
            // SAFETY: detected at scene build (`detect`).
            #[cfg(target_arch = "x86_64")]
            HitSimd::Avx512 => unsafe { compute_avx512(v, floor) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            HitSimd::Avx2 => unsafe { compute_avx2(v, floor) },
            HitSimd::Baseline => compute(v, floor),
        }
    }
}

impl Scene {
    /// The surface records of a batch of hits: `out[i]` is written, as
    /// [`Scene::surface_hit`]`(&rays[i], h)` bit for bit, exactly where `hits[i]` is
    /// `Some(h)`, and left untouched elsewhere.
    pub fn surface_hits(
        &self,
        scratch: &mut HitScratch,
        rays: &[Ray],
        hits: &[Option<Hit>],
        out: &mut [MaybeUninit<SurfaceHit>],
    ) {
        debug_assert!(rays.len() == hits.len() && hits.len() == out.len());
        if self.prefetch_records {
            self.prefetch_record_reads(hits);
        }
        let v = &mut scratch.0;
        let mut lane_of = [0usize; LANES];
        let mut mesh_of = [0u32; LANES];
        let mut k = 0;
        for i in 0..hits.len() {
            let Some(h) = hits[i] else { continue };
            let plain_mesh = match h.prim {
                Prim::Triangle(g) => {
                    let mi = self.tri_mesh[g as usize];
                    self.mesh_plain[mi as usize].then_some((g, mi))
                }
                _ => None,
            };
            let Some((g, mi)) = plain_mesh else {
                out[i].write(self.surface_hit(&rays[i], h));
                continue;
            };
            let m = &self.desc.meshes[mi as usize];
            let local = (g - self.mesh_first_tri[mi as usize]) as usize;
            let [i0, i1, i2] = m.indices[local].map(|i| i as usize);
            let pos = &m.positions[..];
            let (a, b, c) = (pos[i0], pos[i1], pos[i2]);
            (v.p0[0][k], v.p0[1][k], v.p0[2][k]) = (a.x, a.y, a.z);
            (v.p1[0][k], v.p1[1][k], v.p1[2][k]) = (b.x, b.y, b.z);
            (v.p2[0][k], v.p2[1][k], v.p2[2][k]) = (c.x, c.y, c.z);
            // Normals as long as the positions (checked at build): the same indices hold.
            let (a, b, c, has) = if m.normals.is_empty() {
                (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, 0)
            } else {
                let nrm = &m.normals[..pos.len()];
                (nrm[i0], nrm[i1], nrm[i2], 1)
            };
            (v.n0[0][k], v.n0[1][k], v.n0[2][k]) = (a.x, a.y, a.z);
            (v.n1[0][k], v.n1[1][k], v.n1[2][k]) = (b.x, b.y, b.z);
            (v.n2[0][k], v.n2[1][k], v.n2[2][k]) = (c.x, c.y, c.z);
            v.has_n[k] = has;
            v.bu[k] = h.bary[0];
            v.bv[k] = h.bary[1];
            v.flip[k] = if m.flip_normals { 0x8000_0000 } else { 0 };
            let r = &rays[i];
            (v.o[0][k], v.o[1][k], v.o[2][k]) = (r.o.x, r.o.y, r.o.z);
            (v.d[0][k], v.d[1][k], v.d[2][k]) = (r.d.x, r.d.y, r.d.z);
            v.t[k] = h.t;
            lane_of[k] = i;
            mesh_of[k] = mi;
            k += 1;
            if k == LANES {
                self.finish_plain(v, k, &lane_of, &mesh_of, hits, out);
                k = 0;
            }
        }
        if k > 0 {
            self.finish_plain(v, k, &lane_of, &mesh_of, hits, out);
        }
    }

    /// Brings into cache what the records of `hits` read, in the order the reads depend on
    /// each other: every hit's mesh index, then its triangle's vertex indices, then its
    /// vertices' positions and normals, each stage over the whole batch before the next.
    /// On a mesh far larger than the caches, each hit's three reads are otherwise three
    /// cache misses in a row; staged, a batch's misses overlap (issue #15: the records of
    /// large-mesh's 1 M-triangle terrain waited on memory). Only a hint: no result depends
    /// on it.
    fn prefetch_record_reads(&self, hits: &[Option<Hit>]) {
        let tri = |h: &Option<Hit>| match h {
            Some(Hit {
                prim: Prim::Triangle(g),
                ..
            }) => Some(*g as usize),
            _ => None,
        };
        for g in hits.iter().filter_map(tri) {
            prefetch(self.tri_mesh.as_ptr().wrapping_add(g));
        }
        for g in hits.iter().filter_map(tri) {
            let mi = self.tri_mesh[g] as usize;
            let local = g - self.mesh_first_tri[mi] as usize;
            prefetch(self.desc.meshes[mi].indices.as_ptr().wrapping_add(local));
        }
        for g in hits.iter().filter_map(tri) {
            let mi = self.tri_mesh[g] as usize;
            let m = &self.desc.meshes[mi];
            let local = g - self.mesh_first_tri[mi] as usize;
            for i in m.indices[local] {
                prefetch(m.positions.as_ptr().wrapping_add(i as usize));
                if !m.normals.is_empty() {
                    prefetch(m.normals.as_ptr().wrapping_add(i as usize));
                }
            }
        }
    }

    /// Runs [`compute`] over the first `k` lanes of `v` and writes their records.
    fn finish_plain(
        &self,
        v: &mut Soa,
        k: usize,
        lane_of: &[usize; LANES],
        mesh_of: &[u32; LANES],
        hits: &[Option<Hit>],
        out: &mut [MaybeUninit<SurfaceHit>],
    ) {
        self.hit_simd.run(v, self.offset_floor);
        for l in 0..k {
            let i = lane_of[l];
            let m = &self.desc.meshes[mesh_of[l] as usize];
            let get = |a: &[[f32; LANES]; 3]| Vec3::new(a[0][l], a[1][l], a[2][l]);
            let n = get(&v.n);
            let s = get(&v.s);
            let fs = get(&v.fs);
            // `hits[i]` is `Some` for every gathered lane.
            let t = hits[i].map_or(0.0, |h| h.t);
            out[i].write(SurfaceHit {
                t,
                p: get(&v.p),
                offset: v.offset[l],
                sp: crate::bsdf::ShadingPoint {
                    uv: Vec2::new(v.b[0][l], v.b[1][l]),
                    frame: Frame {
                        s: fs,
                        t: get(&v.ft),
                        n,
                    },
                    ng: get(&v.ng),
                    dp_du: s,
                    dp_dv: get(&v.tt),
                    attrs: crate::texture::NO_ATTRIBUTES,
                },
                bsdf: m.bsdf,
                emitter: m.emitter,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneDesc;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    fn same(a: &SurfaceHit, b: &SurfaceHit) -> bool {
        let v = |x: Vec3| x.to_array().map(f32::to_bits);
        a.t.to_bits() == b.t.to_bits()
            && v(a.p) == v(b.p)
            && a.offset.to_bits() == b.offset.to_bits()
            && a.uv.to_array().map(f32::to_bits) == b.uv.to_array().map(f32::to_bits)
            && v(a.frame.s) == v(b.frame.s)
            && v(a.frame.t) == v(b.frame.t)
            && v(a.frame.n) == v(b.frame.n)
            && v(a.ng) == v(b.ng)
            && v(a.dp_du) == v(b.dp_du)
            && v(a.dp_dv) == v(b.dp_dv)
            && a.bsdf == b.bsdf
            && a.emitter == b.emitter
    }

    /// Every record of a batch equals the single-hit record bit for bit, for every vector
    /// form this CPU has, on random rays into a scene of plain meshes (flipped and not),
    /// a mesh with normals and spheres (the single-hit lanes mixed in), including
    /// barycentrics on and beyond the edges.
    #[test]
    fn batch_records_equal_single_records() {
        let desc: SceneDesc = crate::scene::load_str(
            r#"<scene version="3.0.0">
                <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/>
                    <integer name="height" value="4"/></film></sensor>
                <shape type="cube"><boolean name="flip_normals" value="true"/>
                    <transform name="to_world"><scale value="3"/></transform></shape>
                <shape type="rectangle"/>
                <shape type="sphere"><float name="radius" value="0.3"/>
                    <point name="center" x="0.5" y="0.2" z="0.6"/></shape>
                <shape type="cube"><transform name="to_world"><scale value="0.2"/>
                    <translate x="-0.4" y="0.1" z="0.3"/></transform></shape>
            </scene>"#,
            std::path::Path::new("."),
            &[],
        )
        .unwrap();
        let mut desc = desc;
        // The cubes without uvs (batch lanes): the first with vertex normals, the second
        // with none; the rectangle kept with its uvs (a single-path lane), the sphere
        // analytic.
        let mut plain_meshes = 0;
        for m in desc.meshes.iter_mut() {
            if m.positions.len() > 4 {
                m.uvs.clear();
                if plain_meshes == 0 {
                    if m.normals.is_empty() {
                        m.normals = crate::scene::shapes::vertex_normals(&m.positions, &m.indices);
                    }
                } else {
                    m.normals.clear();
                }
                plain_meshes += 1;
            }
        }
        assert_eq!(plain_meshes, 2);
        let mut scene = Scene::build(desc).unwrap();
        let mut rng = SmallRng::seed_from_u64(5);
        let mut forms = vec![HitSimd::Baseline];
        if HitSimd::detect() != HitSimd::Baseline {
            forms.push(HitSimd::detect());
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            forms.push(HitSimd::Avx2);
        }
        let mut plain = 0;
        for form in forms {
            scene.hit_simd = form;
            for _ in 0..200 {
                let n = rng.random_range(1..=40);
                let rays: Vec<Ray> = (0..n)
                    .map(|_| {
                        let o = Vec3::new(
                            rng.random_range(-1.0..1.0),
                            rng.random_range(-1.0..1.0),
                            rng.random_range(-1.0..1.0),
                        );
                        let d = Vec3::new(
                            rng.random_range(-1.0..1.0),
                            rng.random_range(-1.0..1.0),
                            rng.random_range(-1.0..1.0),
                        )
                        .normalize();
                        Ray::new(o, d, f32::INFINITY)
                    })
                    .collect();
                let mut hits: Vec<Option<Hit>> =
                    rays.iter().map(|r| scene.accel.intersect(r)).collect();
                // Barycentrics outside the triangle and on its edges (clamped alike).
                for h in hits.iter_mut().flatten() {
                    match rng.random_range(0..4) {
                        0 => h.bary = [rng.random_range(-0.5..1.5), rng.random_range(-0.5..1.5)],
                        1 => h.bary = [0.0, 1.0],
                        _ => {}
                    }
                }
                let mut out = vec![MaybeUninit::uninit(); n];
                scene.surface_hits(&mut HitScratch::default(), &rays, &hits, &mut out);
                for i in 0..n {
                    if let Some(h) = hits[i] {
                        // SAFETY: written for every `Some` hit (the contract tested).
                        let got = unsafe { out[i].assume_init_ref() };
                        let want = scene.surface_hit(&rays[i], h);
                        assert!(
                            same(got, &want),
                            "{form:?}: hit {i} differs: {got:?} vs {want:?}"
                        );
                        if let Prim::Triangle(g) = h.prim {
                            plain += scene.mesh_plain[scene.tri_mesh[g as usize] as usize] as usize;
                        }
                    }
                }
            }
        }
        assert!(plain > 1000, "too few plain-mesh hits tested ({plain})");
    }
}
