//! BSDFs matching Mitsuba 3's definitions (`src/bsdfs/*.cpp`).
//!
//! All directions are in the local shading frame (z = shading normal); `wi` points towards
//! the previous path vertex, `wo` towards the next, as in Mitsuba. `eval` returns
//! `f(wi, wo) · |cos θo|` (Mitsuba folds the cosine into `eval`), and `sample` returns the
//! weight `eval / pdf`. One-sided BSDFs are black from below (`wi.z <= 0`), as Mitsuba's.
//!
//! Each BSDF lives in its own module (`diffuse`, `conductor`, `roughconductor`,
//! `dielectric`, `thindielectric`, `roughdielectric`, `plastic`, `roughplastic`, `twosided`,
//! `mask`, with the shared `microfacet`, `fresnel`, `ior` and `named_conductors`
//! definitions); this module keeps
//! the enum and dispatches with `match` — no trait objects and no allocation, because these
//! calls are the kernel's hot loop.

pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod fresnel;
pub mod ior;
pub mod mask;
pub mod microfacet;
pub mod named_conductors;
pub mod plastic;
pub mod roughconductor;
pub mod roughdielectric;
pub mod roughplastic;
pub mod thindielectric;
pub mod twosided;

use crate::math::{Rgb, Vec2, Vec3};
use crate::texture::Texture;
use microfacet::MicrofacetDistribution;
use plastic::Plastic;
use roughconductor::RoughConductor;
use roughdielectric::RoughDielectric;
use roughplastic::RoughPlastic;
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
    /// `dielectric`: smooth interface with relative IOR `eta = int_ior / ext_ior`; Dirac
    /// reflection and refraction chosen by Fresnel. Scatters on both sides.
    Dielectric {
        eta: f32,
        specular_reflectance: Texture,
        specular_transmittance: Texture,
    },
    /// `thindielectric`: a thin slab, Dirac reflection or straight pass-through with the
    /// slab's summed internal reflections. Scatters on both sides.
    ThinDielectric {
        eta: f32,
        specular_reflectance: Texture,
        specular_transmittance: Texture,
    },
    /// `roughdielectric` (Walter et al. 2007 microfacet reflection and refraction).
    /// Scatters on both sides.
    RoughDielectric {
        distribution: MicrofacetKind,
        alpha_u: f32,
        alpha_v: f32,
        /// `int_ior / ext_ior`.
        eta: f32,
        specular_reflectance: Texture,
        specular_transmittance: Texture,
        sample_visible: bool,
    },
    /// `twosided`: `front` on the side of the normal, `back` (evaluated with flipped
    /// directions) on the other; Mitsuba uses the same BSDF twice when one is nested.
    TwoSided { front: Box<Bsdf>, back: Box<Bsdf> },
    /// `plastic`: smooth dielectric coating over a diffuse base (front side only).
    Plastic(Box<Plastic>),
    /// `roughplastic`: rough dielectric coating over a diffuse base (front side only).
    RoughPlastic(Box<RoughPlastic>),
    /// `mask`: `nested` where `opacity` says the surface is there, a null pass-through lobe
    /// elsewhere. Scatters on both sides (the null lobe).
    Mask { opacity: Texture, nested: Box<Bsdf> },
}

impl Bsdf {
    /// Importance-samples `wo` given `wi`; `u_lobe` chooses among lobes, `u` the direction.
    /// `None` where Mitsuba's sample would be invalid (zero weight): below the surface for
    /// one-sided BSDFs, or a microfacet reflection that leaves the hemisphere.
    pub fn sample(
        &self,
        sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        match self {
            Bsdf::Diffuse { reflectance } => diffuse::sample(reflectance, sp, wi, u),
            Bsdf::Conductor {
                eta,
                k,
                specular_reflectance,
            } => conductor::sample(*eta, *k, specular_reflectance, sp, wi),
            Bsdf::RoughConductor { .. } => self.rough().and_then(|r| r.sample(sp, wi, u)),
            Bsdf::RoughDielectric { .. } => self
                .rough_dielectric()
                .and_then(|r| r.sample(sp, wi, u_lobe, u)),
            Bsdf::Dielectric {
                eta,
                specular_reflectance,
                specular_transmittance,
            } => Some(dielectric::sample(
                *eta,
                specular_reflectance,
                specular_transmittance,
                sp,
                wi,
                u_lobe,
            )),
            Bsdf::ThinDielectric {
                eta,
                specular_reflectance,
                specular_transmittance,
            } => Some(thindielectric::sample(
                *eta,
                specular_reflectance,
                specular_transmittance,
                sp,
                wi,
                u_lobe,
            )),
            Bsdf::TwoSided { front, back } => twosided::sample(front, back, sp, wi, u_lobe, u),
            Bsdf::Plastic(p) => p.sample(sp, wi, u_lobe, u),
            Bsdf::RoughPlastic(p) => p.sample(sp, wi, u_lobe, u),
            Bsdf::Mask { opacity, nested } => mask::sample(opacity, nested, sp, wi, u_lobe, u),
        }
    }
    /// `f(wi, wo) · |cos θo|`.
    pub fn eval(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
        match self {
            Bsdf::Diffuse { reflectance } => diffuse::eval(reflectance, sp, wi, wo),
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => {
                Rgb::ZERO
            }
            Bsdf::RoughConductor { .. } => self.rough().map_or(Rgb::ZERO, |r| r.eval(sp, wi, wo)),
            Bsdf::RoughDielectric { .. } => self
                .rough_dielectric()
                .map_or(Rgb::ZERO, |r| r.eval(sp, wi, wo)),
            Bsdf::TwoSided { front, back } => twosided::eval(front, back, sp, wi, wo),
            Bsdf::Plastic(p) => p.eval(sp, wi, wo),
            Bsdf::RoughPlastic(p) => p.eval(sp, wi, wo),
            Bsdf::Mask { opacity, nested } => mask::eval(opacity, nested, sp, wi, wo),
        }
    }
    /// Solid-angle pdf with which `sample` produces `wo`.
    pub fn pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> f32 {
        match self {
            Bsdf::Diffuse { .. } => diffuse::pdf(wi, wo),
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => 0.0,
            Bsdf::RoughConductor { .. } => self.rough().map_or(0.0, |r| r.pdf(wi, wo)),
            Bsdf::RoughDielectric { .. } => self.rough_dielectric().map_or(0.0, |r| r.pdf(wi, wo)),
            Bsdf::TwoSided { front, back } => twosided::pdf(front, back, sp, wi, wo),
            Bsdf::Plastic(p) => p.pdf(wi, wo),
            Bsdf::RoughPlastic(p) => p.pdf(sp, wi, wo),
            Bsdf::Mask { opacity, nested } => mask::pdf(opacity, nested, sp, wi, wo),
        }
    }
    /// `eval` and `pdf` together (cheaper for most BSDFs).
    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        match self {
            Bsdf::Diffuse { reflectance } => {
                (diffuse::eval(reflectance, sp, wi, wo), diffuse::pdf(wi, wo))
            }
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => {
                (Rgb::ZERO, 0.0)
            }
            Bsdf::RoughConductor { .. } => self
                .rough()
                .map_or((Rgb::ZERO, 0.0), |r| r.eval_pdf(sp, wi, wo, true)),
            // Mitsuba's `eval_pdf` adds the side filter of `pdf` to `eval`, where Smith's G
            // already vanishes, so it equals the pair.
            Bsdf::RoughDielectric { .. } => self
                .rough_dielectric()
                .map_or((Rgb::ZERO, 0.0), |r| (r.eval(sp, wi, wo), r.pdf(wi, wo))),
            Bsdf::TwoSided { front, back } => twosided::eval_pdf(front, back, sp, wi, wo),
            Bsdf::Plastic(p) => p.eval_pdf(sp, wi, wo),
            Bsdf::RoughPlastic(p) => p.eval_pdf(sp, wi, wo),
            Bsdf::Mask { opacity, nested } => mask::eval_pdf(opacity, nested, sp, wi, wo),
        }
    }
    /// Has a non-delta lobe, so emitter sampling applies (Mitsuba's `BSDFFlags::Smooth`).
    pub fn has_smooth(&self) -> bool {
        match self {
            Bsdf::Diffuse { .. }
            | Bsdf::RoughConductor { .. }
            | Bsdf::RoughDielectric { .. }
            | Bsdf::Plastic(_)
            | Bsdf::RoughPlastic(_) => true,
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => false,
            Bsdf::TwoSided { front, back } => front.has_smooth() || back.has_smooth(),
            Bsdf::Mask { nested, .. } => nested.has_smooth(),
        }
    }

    /// Scatters into the other hemisphere (Mitsuba's `BSDFFlags::Transmission`, which
    /// includes `Null`): such BSDFs cannot be nested in `twosided`.
    pub fn has_transmission(&self) -> bool {
        match self {
            Bsdf::Dielectric { .. }
            | Bsdf::ThinDielectric { .. }
            | Bsdf::RoughDielectric { .. }
            | Bsdf::Mask { .. } => true,
            Bsdf::Diffuse { .. }
            | Bsdf::Conductor { .. }
            | Bsdf::RoughConductor { .. }
            | Bsdf::Plastic(_)
            | Bsdf::RoughPlastic(_) => false,
            Bsdf::TwoSided { front, back } => front.has_transmission() || back.has_transmission(),
        }
    }

    /// The microfacet view of a `RoughDielectric` variant.
    #[inline]
    fn rough_dielectric(&self) -> Option<RoughDielectric<'_>> {
        match self {
            Bsdf::RoughDielectric {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                specular_reflectance,
                specular_transmittance,
                sample_visible,
            } => Some(RoughDielectric {
                distr: MicrofacetDistribution::new(
                    *distribution,
                    *alpha_u,
                    *alpha_v,
                    *sample_visible,
                ),
                eta: *eta,
                specular_reflectance,
                specular_transmittance,
            }),
            _ => None,
        }
    }

    /// The microfacet view of a `RoughConductor` variant (a copy of four floats and a
    /// reference: free to build per call, as Mitsuba builds its distribution per call).
    #[inline]
    fn rough(&self) -> Option<RoughConductor<'_>> {
        match self {
            Bsdf::RoughConductor {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                k,
                specular_reflectance,
                sample_visible,
            } => Some(RoughConductor {
                distr: MicrofacetDistribution::new(
                    *distribution,
                    *alpha_u,
                    *alpha_v,
                    *sample_visible,
                ),
                eta: *eta,
                k: *k,
                specular_reflectance,
            }),
            _ => None,
        }
    }
}
