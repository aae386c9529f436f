//! Emitters matching Mitsuba 3 (`src/emitters/*.cpp`) and light selection.
//!
//! One module per emitter (`area`, `point`, `spot`, `projector`, `directional`, `constant`,
//! `envmap`) plus the sampling
//! distributions they share (`distribution`); this module keeps the enum and dispatches
//! with `match` (no trait objects, no allocation in any per-sample method). Each module
//! also reads its plugin's Mitsuba parameters (`from_props`, registered in [`PLUGINS`];
//! `area`'s is called by the shape it is nested in).

/// Defines `$name(c, v)`: the lane kernel `$body` compiled for the widest vector extension
/// this CPU has (AVX-512, AVX2, else the baseline build), detected per call (a cached
/// flag). The kernels are plain per-lane `f32`/`f64` arithmetic without FMA, so every form
/// gives the scalar code's bits.
macro_rules! lane_kernel {
    ($name:ident, $C:ty, $V:ty, $body:path) => {
        fn $name(c: &$C, v: &mut $V) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                unsafe fn avx512(c: &$C, v: &mut $V) {
                    $body(c, v)
                }
                #[target_feature(enable = "avx2")]
                unsafe fn avx2(c: &$C, v: &mut $V) {
                    $body(c, v)
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the feature was detected just above.
                    return unsafe { avx512(c, v) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: as above.
                    return unsafe { avx2(c, v) };
                }
            }
            $body(c, v)
        }
    };
}

pub mod area;
pub mod constant;
pub mod directional;
pub mod distribution;
pub mod envmap;
pub mod point;
pub mod projector;
pub mod spot;

use crate::math::{Mat4, Rgb, Vec3};
use crate::scene::plugins::registry::{Ctor, Registry};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Mitsuba's emitter plugins outside shapes by name, each constructor beside its
/// implementation (the order of the unsupported-plugin error's list, after `area`, which
/// only a shape builds).
pub(crate) static PLUGINS: Registry<Ctor<Emitter>> = Registry {
    kind: "emitter",
    plugins: &[
        ("point", point::from_props),
        ("spot", spot::from_props),
        ("projector", projector::from_props),
        ("directional", directional::from_props),
        ("constant", constant::from_props),
        ("envmap", envmap::from_props),
    ],
    first: &["area (inside a shape)"],
    also: &[],
};

/// A direction sampled towards an emitter from a reference point.
#[derive(Clone, Copy, Debug)]
pub struct EmitterSample {
    /// Unit direction from the reference point towards the emitter.
    pub d: Vec3,
    /// Distance to the sampled point (`f32::INFINITY` for environments/directional).
    pub dist: f32,
    /// Solid-angle pdf of `d` (not including light selection); 1 for delta emitters.
    pub pdf: f32,
    /// Incident radiance along `d` divided by `pdf` (includes 1/r² for point lights).
    pub weight: Rgb,
    /// Point and directional lights: no MIS, never hit by BSDF sampling.
    pub delta: bool,
}

/// The surface of an area emitter, in world space, with what uniform-area (or solid-angle)
/// sampling needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum AreaShape {
    /// Triangles with an area-weighted discrete distribution (Mitsuba's mesh sampling).
    Triangles {
        tris: Vec<[Vec3; 3]>,
        /// Unit face normals `normalize((p1 − p0) × (p2 − p0))`, one per triangle: computed
        /// once at build instead of on every light sample (the same expression, so the
        /// same bits).
        normals: Vec<Vec3>,
        /// Normalised cumulative areas, `cdf.last() == 1`.
        cdf: Vec<f32>,
        /// Guide table of `cdf` (one bucket per four triangles), so that choosing a
        /// triangle costs O(1) expected reads on a large emitting mesh; empty below 32
        /// triangles, where the plain binary search is shorter.
        guide: Vec<u32>,
        area: f32,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// Mitsuba's `cylinder` (`cylinder.cpp`): uniform in area, `to_world` rigid.
    Cylinder {
        to_world: Mat4,
        radius: f32,
        length: f32,
        flip_normals: bool,
    },
}

impl AreaShape {
    /// The area-sampling structure of a world-space triangle mesh.
    pub fn triangles(positions: &[Vec3], indices: &[[u32; 3]]) -> AreaShape {
        AreaShape::build_triangles(positions, indices)
    }
}

/// Lat-long environment map (Mitsuba's `envmap`), importance-sampled.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Envmap {
    pub width: u32,
    pub height: u32,
    pub scale: f32,
    pub to_world: Mat4,
    /// Texels, sampling density and direction transforms, boxed so that the `Emitter`
    /// enum stays small.
    tables: Box<envmap::Tables>,
}

impl Envmap {
    /// Loads a lat-long EXR (Mitsuba's lookup convention, +Y up).
    /// RGB or RGBA, f16 or f32, any channel order; NaN, infinite or negative texels and
    /// maps smaller than Mitsuba's 2×3 minimum are errors naming the file.
    pub fn load(path: &Path, scale: f32, to_world: Mat4) -> crate::Result<Envmap> {
        Envmap::load_exr(path, scale, to_world)
    }
    /// Builds from linear RGB pixels, row-major, top row (θ = 0, +Y) first.
    /// Panics unless `width ≥ 1`, `height ≥ 2` and `pixels.len() == width · height`
    /// (a programming error: file input goes through [`Envmap::load`], which reports it).
    pub fn from_rgb(
        width: u32,
        height: u32,
        pixels: Vec<Rgb>,
        scale: f32,
        to_world: Mat4,
    ) -> Envmap {
        Envmap::build(width, height, &pixels, scale, to_world)
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Emitter {
    /// `area`, attached to a shape; emits on the side of the shading normal only.
    Area {
        radiance: Rgb,
        shape: AreaShape,
    },
    /// `point` with `intensity` (W/sr).
    Point {
        position: Vec3,
        intensity: Rgb,
    },
    /// `spot`: a delta position with Mitsuba's angular falloff.
    Spot(spot::Spot),
    /// `projector`: a delta position projecting a texture (the reciprocal of a perspective
    /// camera).
    Projector(projector::Projector),
    /// `directional`: a delta direction (sun-like), never hit by rays.
    Directional(directional::Directional),
    /// `constant` environment.
    Constant {
        radiance: Rgb,
    },
    Envmap(Envmap),
}

impl Emitter {
    /// Samples a direction towards the emitter from `p` (a point on a surface); `None`
    /// where Mitsuba's sample has zero weight (back-facing light point, empty shape, black
    /// environment).
    ///
    /// An area light on a triangle mesh is sampled inline at the call site; every other
    /// emitter goes through one out-of-line `match`, as [`crate::bsdf::Bsdf::sample`] does
    /// (issue #15: call, prologue and dispatch were ≈ 25 of a cbox light sample's ≈ 175
    /// instructions, and the result came back through memory).
    #[inline(always)]
    pub fn sample_direction(&self, p: Vec3, u: [f32; 2]) -> Option<EmitterSample> {
        if let Emitter::Area {
            radiance,
            shape: shape @ AreaShape::Triangles { .. },
        } = self
        {
            return area::sample_triangles(*radiance, shape, p, u);
        }
        self.sample_direction_any(p, u)
    }

    /// [`Emitter::sample_direction`] of any emitter, by one `match`.
    #[inline(never)]
    fn sample_direction_any(&self, p: Vec3, u: [f32; 2]) -> Option<EmitterSample> {
        match self {
            Emitter::Area { radiance, shape } => area::sample_direction(*radiance, shape, p, u),
            Emitter::Point {
                position,
                intensity,
            } => point::sample_direction(*position, *intensity, p),
            Emitter::Spot(s) => s.sample_direction(p),
            Emitter::Projector(s) => s.sample_direction(p),
            Emitter::Directional(d) => d.sample_direction(),
            Emitter::Constant { radiance } => constant::sample_direction(*radiance, u),
            Emitter::Envmap(e) => e.sample(u),
        }
    }
    /// Solid-angle pdf at reference `p` of sampling the point `p_light` with normal
    /// `n_light` on this (area) emitter, reached along unit direction `d` at distance `dist`.
    /// Zero for the emitter's back side and for every non-area emitter.
    pub fn pdf_surface(&self, p: Vec3, p_light: Vec3, n_light: Vec3, d: Vec3, dist: f32) -> f32 {
        let _ = p_light;
        match self {
            Emitter::Area { shape, .. } => area::pdf_surface(shape, p, n_light, d, dist),
            _ => 0.0,
        }
    }
    /// Radiance leaving an area emitter's surface with normal `n` towards unit direction `w`
    /// (zero from the back side, as Mitsuba's `area`).
    pub fn eval_surface(&self, n: Vec3, w: Vec3) -> Rgb {
        match self {
            Emitter::Area { radiance, .. } if n.dot(w) > 0.0 => *radiance,
            _ => Rgb::ZERO,
        }
    }
    /// Radiance arriving along a ray with unit direction `d` that escaped the scene.
    pub fn eval_environment(&self, d: Vec3) -> Rgb {
        match self {
            Emitter::Constant { radiance } => *radiance,
            Emitter::Envmap(e) => e.eval(d),
            _ => Rgb::ZERO,
        }
    }
    /// Solid-angle pdf of `sample_direction` producing the escaping direction `d`.
    pub fn pdf_environment(&self, d: Vec3) -> f32 {
        match self {
            Emitter::Constant { .. } => crate::warp::square_to_uniform_sphere_pdf(),
            Emitter::Envmap(e) => e.pdf(d),
            _ => 0.0,
        }
    }
    /// `(eval_environment(d), pdf_environment(d))` in one call, bit-identical to the two
    /// (an envmap computes the direction's uv once for both).
    #[inline]
    pub fn eval_pdf_environment(&self, d: Vec3) -> (Rgb, f32) {
        match self {
            Emitter::Envmap(e) => e.eval_pdf(d),
            _ => (self.eval_environment(d), self.pdf_environment(d)),
        }
    }
    /// Environment-like emitters (`constant`, `envmap`) are seen by escaping rays.
    pub fn is_environment(&self) -> bool {
        matches!(self, Emitter::Constant { .. } | Emitter::Envmap(_))
    }
}
