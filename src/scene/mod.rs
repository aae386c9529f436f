//! Scenes: the Mitsuba 3 XML loader produces a [`SceneDesc`] (plain data, world space,
//! serialisable so that MPI rank 0 can broadcast it); [`Scene::build`] turns it into the
//! immutable, render-ready [`Scene`] (acceleration structure, light selection).

pub mod builder;
pub mod camera;
pub mod domains;
pub mod mitsuba;
pub mod obj;
pub(crate) mod plugins;
pub mod ply;
pub mod props;
pub mod render;
pub mod serialized;
pub mod shapes;
pub mod spectrum;
pub mod stress;
pub mod transform;

pub use camera::{Camera, ThinLens};
pub use mitsuba::{load, load_str};
pub use render::{HitScratch, Scene, SurfaceHit};

use crate::bsdf::Bsdf;
use crate::emitter::Emitter;
use crate::math::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Which light-transport estimator the kernel runs per camera ray (Mitsuba's integrator
/// plugin); the path loop's parameters stay in [`IntegratorDesc`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum IntegratorKind {
    /// Mitsuba's `path` (`kernel/path.rs`).
    #[default]
    Path,
    /// Mitsuba's `direct` (`kernel/direct.rs`): direct illumination only, with
    /// `emitter_samples` emitter-sampled and `bsdf_samples` BSDF-sampled directions per
    /// camera ray, combined by the power heuristic over the sample counts (Veach's
    /// multi-sample MIS).
    Direct {
        emitter_samples: u32,
        bsdf_samples: u32,
    },
}

/// Mitsuba's integrator parameters (`src/integrators/path.cpp`, `direct.cpp`, `aov.cpp`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntegratorDesc {
    /// The estimator (`path` unless the scene says otherwise).
    #[serde(default)]
    pub kind: IntegratorKind,
    /// Longest path depth; −1 = unbounded, 1 = emitters seen directly, 2 = direct lighting.
    pub max_depth: i32,
    /// Depth from which Russian roulette starts (Mitsuba default 5).
    pub rr_depth: i32,
    /// Hide emitters seen directly by the camera.
    pub hide_emitters: bool,
    /// Test-only: add emitter-sampled and BSDF-sampled light at full weight (no MIS), which
    /// counts direct light twice. The XML loader never sets it; it exists so a test can show
    /// that the statistical agreement check rejects such a kernel.
    #[doc(hidden)]
    #[serde(default)]
    pub disable_mis: bool,
    /// Mitsuba's `aov` around the integrator above (`kind` and the rest are then the
    /// nested integrator's): its AOV list and the nested integrator's name
    /// ([`crate::kernel::aov`]).
    #[serde(default)]
    pub aov: Option<crate::kernel::aov::AovDesc>,
}

impl Default for IntegratorDesc {
    fn default() -> Self {
        IntegratorDesc {
            kind: IntegratorKind::Path,
            max_depth: -1,
            rr_depth: 5,
            hide_emitters: false,
            disable_mis: false,
            aov: None,
        }
    }
}

pub use crate::film::filter::Filter;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilmDesc {
    pub width: u32,
    pub height: u32,
    pub filter: Filter,
}

/// A triangle mesh in world space (OBJ, PLY, and Mitsuba's rectangle/cube/disk, which are
/// triangulated exactly).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Mesh {
    /// Plugin and file it came from, for messages and statistics.
    pub name: String,
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (world space, unit length); empty when absent or when
    /// `face_normals` is set, in which case the geometric normal shades.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates; empty when absent (then uv = barycentrics, as Mitsuba).
    pub uvs: Vec<Vec2>,
    pub indices: Vec<[u32; 3]>,
    /// Index into [`SceneDesc::bsdfs`].
    pub bsdf: u32,
    /// Index into [`SceneDesc::emitters`] when the shape carries an `area` emitter.
    pub emitter: Option<u32>,
    /// Mitsuba's `flip_normals`: geometric and shading normals are negated.
    pub flip_normals: bool,
    /// Mesh attributes read from the file (Mitsuba's `vertex_*` / `face_*`), what
    /// `mesh_attribute` textures evaluate.
    #[serde(default)]
    pub attributes: Vec<MeshAttribute>,
}

/// One of a mesh's attributes (Mitsuba's `Mesh::add_attribute`): `name` starts with
/// `vertex_` (`dim` values per vertex, interpolated with the barycentrics) or `face_`
/// (`dim` values per triangle; a polygon's value is repeated on each of its triangles).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MeshAttribute {
    pub name: String,
    pub dim: u32,
    pub data: Vec<f32>,
}

impl MeshAttribute {
    pub fn per_face(&self) -> bool {
        self.name.starts_with("face_")
    }
    /// The attribute at triangle `tri` (vertices `idx`) and barycentrics `b`, as RGB (a
    /// 1-channel attribute in all three channels). Only dims 1 and 3 are evaluated, as
    /// Mitsuba's `eval_attribute`; the loader refuses others where a texture reads them.
    #[inline]
    pub fn eval(&self, tri: usize, idx: [u32; 3], b: [f32; 3]) -> crate::math::Rgb {
        let d = self.dim as usize;
        let at = |i: usize| -> crate::math::Rgb {
            if d == 1 {
                crate::math::Rgb::splat(self.data[i])
            } else {
                crate::math::Rgb::new(self.data[i * d], self.data[i * d + 1], self.data[i * d + 2])
            }
        };
        if self.per_face() {
            at(tri)
        } else {
            at(idx[0] as usize) * b[0] + at(idx[1] as usize) * b[1] + at(idx[2] as usize) * b[2]
        }
    }
}

/// Mesh names of shapes placed by an `instance` (flattened into world space) start with
/// this.
pub const INSTANCE_PREFIX: &str = "instance ";

/// Mitsuba's analytic `sphere`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    /// The orthogonal part of the sphere's `to_world` (linear part / radius; a reflection
    /// when the transform mirrors). Mitsuba's `sphere.cpp` computes `uv` and `dp/du`,
    /// `dp/dv` in object space (`m_to_object`), so a rotated sphere turns its texture with
    /// it; identity for an untransformed sphere.
    #[serde(default)]
    pub rotation: Mat3,
    pub bsdf: u32,
    pub emitter: Option<u32>,
    pub flip_normals: bool,
}

/// Mitsuba's analytic `cylinder` (`src/shapes/cylinder.cpp`): the open tube (no end caps)
/// of `radius` around the segment from the origin of `to_world` along its +Z for `length`.
/// `to_world` is rigid (a rotation, possibly improper, and a translation): the loader
/// folds `p0`, `p1`, `radius` and any uniform scale into `radius` and `length`, as
/// `cylinder.cpp`'s `update()` does.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Cylinder {
    pub to_world: crate::math::Mat4,
    pub radius: f32,
    pub length: f32,
    pub bsdf: u32,
    pub emitter: Option<u32>,
    pub flip_normals: bool,
}

impl Cylinder {
    /// World-space bounds of the two end circles.
    pub fn bounds(&self) -> [Vec3; 2] {
        self.geom().bounds()
    }
    /// What the acceleration structure tests.
    pub fn geom(&self) -> crate::accel::cylinder::CylinderGeom {
        crate::accel::cylinder::CylinderGeom {
            to_object: self.to_world.inverse(),
            radius: self.radius,
            length: self.length,
        }
    }
}

/// Mitsuba's sampler parameters besides type and `sample_count` (`src/samplers/*.cpp`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneSamplerParams {
    /// `seed` (default 0).
    pub seed: u64,
    /// `jitter` of `stratified`, `multijitter`, `orthogonal` (default true).
    pub jitter: Option<bool>,
    /// `strength` of `orthogonal` (default 2).
    pub strength: Option<u32>,
}

/// Everything a scene file says, in world space.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SceneDesc {
    /// The scene file, when loaded from one.
    pub source: Option<PathBuf>,
    /// 64-bit FNV-1a hash over the bytes of every file read (XML, includes, meshes,
    /// textures) and the `-D` overrides: the scene's identity in provenance records.
    pub content_hash: u64,
    pub camera: Camera,
    pub film: FilmDesc,
    pub integrator: IntegratorDesc,
    /// `<sampler sample_count>`: the default samples per pixel.
    pub spp: u32,
    /// `<sampler type>` as written in the file: the sampler `ptlab render` uses when
    /// `--sampler` is not given (Mitsuba's samplers are ptlab samplers of the same name).
    pub sampler: String,
    /// The `<sampler>`'s other parameters, for that default.
    pub sampler_params: SceneSamplerParams,
    pub meshes: Vec<Mesh>,
    pub spheres: Vec<Sphere>,
    /// Analytic cylinders.
    #[serde(default)]
    pub cylinders: Vec<Cylinder>,
    /// The mesh-attribute names `mesh_attribute` textures read; a texture's `slot` indexes
    /// this list (at most [`crate::texture::MAX_ATTRIBUTE_SLOTS`]).
    #[serde(default)]
    pub attribute_names: Vec<String>,
    pub bsdfs: Vec<Bsdf>,
    pub emitters: Vec<Emitter>,
    /// Things the loader skipped that cannot change the image (an object nothing references
    /// that uses a plugin ptlab lacks), each naming the object and its `file:line`; `ptlab`
    /// prints them as warnings.
    #[serde(default)]
    pub warnings: Vec<String>,
}

impl SceneDesc {
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.indices.len()).sum()
    }

    /// The overrides `ptlab render --res WxH --max-depth D` applies after loading (film and
    /// camera resolution; the integrator's `max_depth`, −1 = unbounded). One definition for
    /// the CLI and the Python module, so the same arguments describe the same job.
    pub fn apply_render_overrides(&mut self, res: Option<(u32, u32)>, max_depth: Option<i32>) {
        if let Some((w, h)) = res {
            self.film.width = w;
            self.film.height = h;
            self.camera.set_resolution(w, h);
        }
        if let Some(d) = max_depth {
            self.integrator.max_depth = d;
        }
    }
}

/// 64-bit FNV-1a, used for content hashes (stable across platforms and versions).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}
