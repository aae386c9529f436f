//! Emitters matching Mitsuba 3 (`src/emitters/*.cpp`) and light selection.
//!
//! INTERFACE — the bodies are filled in by the emitter work.

use crate::math::{Mat4, Rgb, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
        /// Normalised cumulative areas, `cdf.last() == 1`.
        cdf: Vec<f32>,
        area: f32,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
}

impl AreaShape {
    /// The area-sampling structure of a world-space triangle mesh.
    pub fn triangles(positions: &[Vec3], indices: &[[u32; 3]]) -> AreaShape {
        let _ = (positions, indices);
        AreaShape::Triangles {
            tris: Vec::new(),
            cdf: Vec::new(),
            area: 0.0,
        }
    }
}

/// Lat-long environment map (Mitsuba's `envmap`), importance-sampled.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Envmap {
    pub width: u32,
    pub height: u32,
    pub scale: f32,
    pub to_world: Mat4,
}

impl Envmap {
    /// Loads a lat-long EXR (Mitsuba's lookup convention, +Y up).
    pub fn load(path: &Path, scale: f32, to_world: Mat4) -> crate::Result<Envmap> {
        let _ = (path, scale, to_world);
        Err(crate::Error::Invalid("envmap: not yet built".into()))
    }
    /// Builds from linear RGB pixels, row-major, top row (θ = 0, +Y) first.
    pub fn from_rgb(
        width: u32,
        height: u32,
        pixels: Vec<Rgb>,
        scale: f32,
        to_world: Mat4,
    ) -> Envmap {
        let _ = pixels;
        Envmap {
            width,
            height,
            scale,
            to_world,
        }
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
    /// `constant` environment.
    Constant {
        radiance: Rgb,
    },
    Envmap(Envmap),
}

impl Emitter {
    /// Samples a direction towards the emitter from `p` (a point on a surface).
    pub fn sample_direction(&self, _p: Vec3, _u: [f32; 2]) -> Option<EmitterSample> {
        None
    }
    /// Solid-angle pdf at reference `p` of sampling the point `p_light` with normal
    /// `n_light` on this (area) emitter, reached along unit direction `d` at distance `dist`.
    pub fn pdf_surface(
        &self,
        _p: Vec3,
        _p_light: Vec3,
        _n_light: Vec3,
        _d: Vec3,
        _dist: f32,
    ) -> f32 {
        0.0
    }
    /// Radiance leaving an area emitter's surface with normal `n` towards unit direction `w`
    /// (zero from the back side, as Mitsuba's `area`).
    pub fn eval_surface(&self, _n: Vec3, _w: Vec3) -> Rgb {
        Rgb::ZERO
    }
    /// Radiance arriving along a ray with unit direction `d` that escaped the scene.
    pub fn eval_environment(&self, _d: Vec3) -> Rgb {
        Rgb::ZERO
    }
    /// Solid-angle pdf of `sample_direction` producing the escaping direction `d`.
    pub fn pdf_environment(&self, _d: Vec3) -> f32 {
        0.0
    }
    /// Environment-like emitters (`constant`, `envmap`) are seen by escaping rays.
    pub fn is_environment(&self) -> bool {
        false
    }
}
