//! BSDFs matching Mitsuba 3's definitions (`src/bsdfs/*.cpp`).
//!
//! All directions are in the local shading frame (z = shading normal); `wi` points towards
//! the previous path vertex, `wo` towards the next, as in Mitsuba. `eval` returns
//! `f(wi, wo) · |cos θo|` (Mitsuba folds the cosine into `eval`), and `sample` returns the
//! weight `eval / pdf`. One-sided BSDFs are black from below (`wi.z <= 0`), as Mitsuba's.
//!
//! INTERFACE — the bodies are filled in by the BSDF work.

use crate::math::{Rgb, Vec2, Vec3};
use crate::texture::Texture;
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

/// Microfacet normal distribution (Mitsuba's `distribution` parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MicrofacetKind {
    Beckmann,
    Ggx,
}

/// Every BSDF the loader can produce. The loader fills in Mitsuba's defaults for omitted
/// parameters; the BSDF code never guesses.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Bsdf {
    /// `diffuse` (Lambertian).
    Diffuse { reflectance: Texture },
    /// `conductor`: smooth mirror with Fresnel of a conductor with complex IOR `eta + i k`.
    Conductor {
        eta: Rgb,
        k: Rgb,
        specular_reflectance: Texture,
    },
    /// `roughconductor` (Walter et al. 2007 microfacet model; Heitz 2018 visible-normal
    /// sampling when `sample_visible`).
    RoughConductor {
        distribution: MicrofacetKind,
        alpha_u: f32,
        alpha_v: f32,
        eta: Rgb,
        k: Rgb,
        specular_reflectance: Texture,
        sample_visible: bool,
    },
    /// `twosided`: `front` on the side of the normal, `back` (evaluated with flipped
    /// directions) on the other; Mitsuba uses the same BSDF twice when one is nested.
    TwoSided { front: Box<Bsdf>, back: Box<Bsdf> },
}

impl Bsdf {
    /// Importance-samples `wo` given `wi`; `u_lobe` chooses among lobes, `u` the direction.
    pub fn sample(
        &self,
        _sp: &ShadingPoint,
        _wi: Vec3,
        _u_lobe: f32,
        _u: [f32; 2],
    ) -> Option<BsdfSample> {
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
