//! BSDFs matching Mitsuba 3's definitions (`src/bsdfs/*.cpp`).
//!
//! All directions are in the local shading frame (z = shading normal); `wi` points towards
//! the previous path vertex, `wo` towards the next, as in Mitsuba. `eval` returns
//! `f(wi, wo) · |cos θo|` (Mitsuba folds the cosine into `eval`), and `sample` returns the
//! weight `eval / pdf`. One-sided BSDFs are black from below (`wi.z <= 0`), as Mitsuba's.
//!
//! INTERFACE — the bodies are filled in by the BSDF work.

use crate::math::{Rgb, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// What a BSDF needs of the surface besides directions.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    pub uv: Vec2,
}

/// Result of importance-sampling a BSDF.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Sampled outgoing direction (local frame).
    pub wo: Vec3,
    /// Solid-angle pdf of `wo` (for delta lobes: the discrete probability of the lobe).
    pub pdf: f32,
    /// `eval / pdf` (for delta lobes: the lobe's reflectance over its probability).
    pub weight: Rgb,
    /// The sampled lobe is a Dirac delta (no emitter sampling, no MIS on hitting a light).
    pub delta: bool,
    /// Relative index of refraction along the sampled direction (1 for reflection).
    pub eta: f32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Bsdf {
    /// Placeholder variant so the interface compiles; replaced by the real variants.
    Black,
}

impl Bsdf {
    /// Importance-samples `wo` given `wi`; `u_lobe` chooses among lobes, `u` the direction.
    pub fn sample(&self, _sp: &ShadingPoint, _wi: Vec3, _u_lobe: f32, _u: [f32; 2]) -> Option<BsdfSample> {
        None
    }
    /// `f(wi, wo) · |cos θo|`.
    pub fn eval(&self, _sp: &ShadingPoint, _wi: Vec3, _wo: Vec3) -> Rgb {
        Rgb::ZERO
    }
    /// Solid-angle pdf with which `sample` produces `wo`.
    pub fn pdf(&self, _sp: &ShadingPoint, _wi: Vec3, _wo: Vec3) -> f32 {
        0.0
    }
    /// `eval` and `pdf` together (cheaper for most BSDFs).
    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        (self.eval(sp, wi, wo), self.pdf(sp, wi, wo))
    }
    /// Has a non-delta lobe, so emitter sampling applies (Mitsuba's `BSDFFlags::Smooth`).
    pub fn has_smooth(&self) -> bool {
        false
    }
}
