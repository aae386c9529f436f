//! Emitters matching Mitsuba 3 (`src/emitters/*.cpp`) and light selection.
//!
//! INTERFACE — the bodies are filled in by the emitter work.

use crate::math::{Rgb, Vec3};
use serde::{Deserialize, Serialize};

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

#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Emitter {
    /// Placeholder variant so the interface compiles; replaced by the real variants.
    Off,
}

impl Emitter {
    /// Samples a direction towards the emitter from `p` (a point on a surface).
    pub fn sample_direction(&self, _p: Vec3, _u: [f32; 2]) -> Option<EmitterSample> {
        None
    }
    /// Solid-angle pdf at reference `p` of sampling the point `p_light` with normal
    /// `n_light` on this (area) emitter, reached along unit direction `d` at distance `dist`.
    pub fn pdf_surface(&self, _p: Vec3, _p_light: Vec3, _n_light: Vec3, _d: Vec3, _dist: f32) -> f32 {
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
