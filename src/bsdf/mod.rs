//! BSDFs matching Mitsuba 3's definitions (`src/bsdfs/*.cpp`).
//!
//! All directions are in the local shading frame (z = shading normal); `wi` points towards
//! the previous path vertex, `wo` towards the next, as in Mitsuba. `eval` returns
//! `f(wi, wo) · |cos θo|` (Mitsuba folds the cosine into `eval`), and `sample` returns the
//! weight `eval / pdf`. One-sided BSDFs are black from below (`wi.z <= 0`), as Mitsuba's.
//!
//! Each BSDF lives in its own module (`diffuse`, `conductor`, `roughconductor`,
//! `dielectric`, `thindielectric`, `roughdielectric`, `plastic`, `roughplastic`, `twosided`,
//! `mask`, `bumpmap`, `normalmap`, `blendbsdf`, `pplastic`, with the shared `microfacet`, `fresnel`, `ior` and `named_conductors`
//! definitions); this module keeps
//! the enum and dispatches with `match` — no trait objects and no allocation, because these
//! calls are the kernel's hot loop. Each module also reads its plugin's Mitsuba parameters
//! (`from_props`, registered in [`PLUGINS`]), as Mitsuba's one plugin per file.

pub mod blendbsdf;
pub mod bumpmap;
pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod fresnel;
pub mod ior;
pub mod mask;
pub mod microfacet;
pub mod named_conductors;
pub mod normalmap;
pub mod perturbed;
pub mod plastic;
pub mod pplastic;
pub mod roughconductor;
pub mod roughdielectric;
pub mod roughplastic;
pub mod thindielectric;
pub mod twosided;

use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::scene::plugins::registry::{Ctor, Registry};
use crate::texture::Texture;
use microfacet::MicrofacetDistribution;
use plastic::Plastic;
use roughconductor::RoughConductor;
use roughdielectric::RoughDielectric;
use roughplastic::RoughPlastic;
use serde::{Deserialize, Serialize};

/// Mitsuba's BSDF plugins by name, each constructor beside its implementation (the order
/// of the unsupported-plugin error's list).
pub(crate) static PLUGINS: Registry<Ctor<Bsdf>> = Registry {
    kind: "bsdf",
    plugins: &[
        ("diffuse", diffuse::from_props),
        ("conductor", conductor::from_props),
        ("roughconductor", roughconductor::from_props),
        ("dielectric", dielectric::from_props),
        ("thindielectric", thindielectric::from_props),
        ("roughdielectric", roughdielectric::from_props),
        ("twosided", twosided::from_props),
        ("plastic", plastic::from_props),
        ("roughplastic", roughplastic::from_props),
        ("mask", mask::from_props),
        ("bumpmap", bumpmap::from_props),
        ("normalmap", normalmap::from_props),
        ("blendbsdf", blendbsdf::from_props),
        ("pplastic", pplastic::from_props),
    ],
    first: &[],
    also: &[],
};

/// What a BSDF needs of the surface besides directions (the parts of Mitsuba's
/// `SurfaceInteraction3f` that BSDFs read).
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    pub uv: Vec2,
    /// The world-space frame of the local coordinates the BSDF is called in (the hit's
    /// shading frame; a perturbed one inside `bumpmap`/`normalmap`).
    pub frame: Frame,
    /// Geometric normal (world space, after `flip_normals`): `bumpmap` orients its normal
    /// by it.
    pub ng: Vec3,
    /// Position derivatives along uv (world space): `bumpmap` and `normalmap` build their
    /// tangents from `dp_du` as Mitsuba does.
    pub dp_du: Vec3,
    pub dp_dv: Vec3,
    /// Mesh-attribute values at the point (what `mesh_attribute` textures read).
    pub attrs: crate::texture::AttributeValues,
}

impl ShadingPoint {
    /// A flat point at `uv` whose shading frame is the world frame (z up, `dp_du` = x,
    /// `dp_dv` = y): what BSDF tests use.
    pub const fn at_uv(uv: Vec2) -> ShadingPoint {
        ShadingPoint {
            uv,
            frame: Frame {
                s: Vec3::X,
                t: Vec3::Y,
                n: Vec3::Z,
            },
            ng: Vec3::Z,
            dp_du: Vec3::X,
            dp_dv: Vec3::Y,
            attrs: crate::texture::NO_ATTRIBUTES,
        }
    }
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
        /// Roughness along the shading frame's `s` and `t` (a scalar texture, evaluated
        /// with Mitsuba's `eval_1` at the hit's uv; `alpha` sets both).
        alpha_u: Texture,
        alpha_v: Texture,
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
        /// As `RoughConductor`'s: scalar textures.
        alpha_u: Texture,
        alpha_v: Texture,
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
    /// `bumpmap`: `nested` evaluated in the shading frame perturbed by the gradient of a
    /// height-field texture times `scale`.
    BumpMap {
        height: Texture,
        scale: f32,
        nested: Box<Bsdf>,
    },
    /// `normalmap`: `nested` evaluated in the shading frame whose normal is read from a
    /// tangent-space normal map (`2 · rgb − 1`).
    NormalMap { normals: Texture, nested: Box<Bsdf> },
    /// `blendbsdf`: `(1 − weight) · bsdfs[0] + weight · bsdfs[1]`.
    Blend {
        weight: Texture,
        bsdfs: Box<[Bsdf; 2]>,
    },
    /// `pplastic` (unpolarized): rough dielectric specular plus an attenuated diffuse base.
    PPlastic(Box<pplastic::PPlastic>),
}

impl Bsdf {
    /// Importance-samples `wo` given `wi`; `u_lobe` chooses among lobes, `u` the direction.
    /// `None` where Mitsuba's sample would be invalid (zero weight): below the surface for
    /// one-sided BSDFs, or a microfacet reflection that leaves the hemisphere.
    ///
    /// `diffuse` is tested first and handled inline at the call site; every other BSDF
    /// goes through one out-of-line `match` (issue #15: the prologue and dispatch of the
    /// whole match cost a diffuse sample a quarter of its instructions).
    #[inline]
    pub fn sample(
        &self,
        sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        if let Bsdf::Diffuse { reflectance } = self {
            return diffuse::sample(reflectance, sp, wi, u);
        }
        self.sample_any(sp, wi, u_lobe, u)
    }

    /// Whether [`Bsdf::sample`] reads its lobe variate `u_lobe`: `diffuse` has one lobe and
    /// ignores it, so the path loop skips drawing it there (issue #15: one hash per diffuse
    /// bounce; the sampler is a pure function of `(pixel, index, dim)`, so leaving a
    /// dimension undrawn changes no other number).
    #[inline]
    pub fn reads_lobe_variate(&self) -> bool {
        !matches!(self, Bsdf::Diffuse { .. })
    }

    /// [`Bsdf::sample`] of any BSDF, by one `match`.
    #[inline(never)]
    fn sample_any(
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
            Bsdf::RoughConductor { .. } => self.rough(sp).and_then(|r| r.sample(sp, wi, u)),
            Bsdf::RoughDielectric { .. } => self
                .rough_dielectric(sp)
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
            Bsdf::BumpMap {
                height,
                scale,
                nested,
            } => bumpmap::frame(height, *scale, sp).sample(nested, sp, wi, u_lobe, u),
            Bsdf::NormalMap { normals, nested } => {
                normalmap::frame(normals, sp).sample(nested, sp, wi, u_lobe, u)
            }
            Bsdf::Blend { weight, bsdfs } => blendbsdf::sample(weight, bsdfs, sp, wi, u_lobe, u),
            Bsdf::PPlastic(p) => p.sample(sp, wi, u_lobe, u),
        }
    }
    /// `f(wi, wo) · |cos θo|`.
    pub fn eval(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
        match self {
            Bsdf::Diffuse { reflectance } => diffuse::eval(reflectance, sp, wi, wo),
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => {
                Rgb::ZERO
            }
            Bsdf::RoughConductor { .. } => self.rough(sp).map_or(Rgb::ZERO, |r| r.eval(sp, wi, wo)),
            Bsdf::RoughDielectric { .. } => self
                .rough_dielectric(sp)
                .map_or(Rgb::ZERO, |r| r.eval(sp, wi, wo)),
            Bsdf::TwoSided { front, back } => twosided::eval(front, back, sp, wi, wo),
            Bsdf::Plastic(p) => p.eval(sp, wi, wo),
            Bsdf::RoughPlastic(p) => p.eval(sp, wi, wo),
            Bsdf::Mask { opacity, nested } => mask::eval(opacity, nested, sp, wi, wo),
            Bsdf::BumpMap {
                height,
                scale,
                nested,
            } => {
                bumpmap::frame(height, *scale, sp)
                    .eval_pdf(nested, sp, wi, wo)
                    .0
            }
            Bsdf::NormalMap { normals, nested } => {
                normalmap::frame(normals, sp).eval_pdf(nested, sp, wi, wo).0
            }
            Bsdf::Blend { weight, bsdfs } => blendbsdf::eval_pdf(weight, bsdfs, sp, wi, wo).0,
            Bsdf::PPlastic(p) => p.eval_pdf(sp, wi, wo).0,
        }
    }
    /// Solid-angle pdf with which `sample` produces `wo`.
    pub fn pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> f32 {
        match self {
            Bsdf::Diffuse { .. } => diffuse::pdf(wi, wo),
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => 0.0,
            Bsdf::RoughConductor { .. } => self.rough(sp).map_or(0.0, |r| r.pdf(wi, wo)),
            Bsdf::RoughDielectric { .. } => {
                self.rough_dielectric(sp).map_or(0.0, |r| r.pdf(wi, wo))
            }
            Bsdf::TwoSided { front, back } => twosided::pdf(front, back, sp, wi, wo),
            Bsdf::Plastic(p) => p.pdf(wi, wo),
            Bsdf::RoughPlastic(p) => p.pdf(sp, wi, wo),
            Bsdf::Mask { opacity, nested } => mask::pdf(opacity, nested, sp, wi, wo),
            Bsdf::BumpMap {
                height,
                scale,
                nested,
            } => {
                bumpmap::frame(height, *scale, sp)
                    .eval_pdf(nested, sp, wi, wo)
                    .1
            }
            Bsdf::NormalMap { normals, nested } => {
                normalmap::frame(normals, sp).eval_pdf(nested, sp, wi, wo).1
            }
            Bsdf::Blend { weight, bsdfs } => blendbsdf::eval_pdf(weight, bsdfs, sp, wi, wo).1,
            Bsdf::PPlastic(p) => p.eval_pdf(sp, wi, wo).1,
        }
    }
    /// `eval` and `pdf` together (cheaper for most BSDFs); `diffuse` inline at the call
    /// site, the rest out of line, as [`Bsdf::sample`].
    #[inline]
    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        if let Bsdf::Diffuse { reflectance } = self {
            return (diffuse::eval(reflectance, sp, wi, wo), diffuse::pdf(wi, wo));
        }
        self.eval_pdf_any(sp, wi, wo)
    }

    /// [`Bsdf::eval_pdf`] of any BSDF, by one `match`.
    #[inline(never)]
    fn eval_pdf_any(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        match self {
            Bsdf::Diffuse { reflectance } => {
                (diffuse::eval(reflectance, sp, wi, wo), diffuse::pdf(wi, wo))
            }
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => {
                (Rgb::ZERO, 0.0)
            }
            Bsdf::RoughConductor { .. } => self
                .rough(sp)
                .map_or((Rgb::ZERO, 0.0), |r| r.eval_pdf(sp, wi, wo, true)),
            // Mitsuba's `eval_pdf` adds the side filter of `pdf` to `eval`, where Smith's G
            // already vanishes, so it equals the pair.
            Bsdf::RoughDielectric { .. } => self
                .rough_dielectric(sp)
                .map_or((Rgb::ZERO, 0.0), |r| (r.eval(sp, wi, wo), r.pdf(wi, wo))),
            Bsdf::TwoSided { front, back } => twosided::eval_pdf(front, back, sp, wi, wo),
            Bsdf::Plastic(p) => p.eval_pdf(sp, wi, wo),
            Bsdf::RoughPlastic(p) => p.eval_pdf(sp, wi, wo),
            Bsdf::Mask { opacity, nested } => mask::eval_pdf(opacity, nested, sp, wi, wo),
            Bsdf::BumpMap {
                height,
                scale,
                nested,
            } => bumpmap::frame(height, *scale, sp).eval_pdf(nested, sp, wi, wo),
            Bsdf::NormalMap { normals, nested } => {
                normalmap::frame(normals, sp).eval_pdf(nested, sp, wi, wo)
            }
            Bsdf::Blend { weight, bsdfs } => blendbsdf::eval_pdf(weight, bsdfs, sp, wi, wo),
            Bsdf::PPlastic(p) => p.eval_pdf(sp, wi, wo),
        }
    }
    /// Has a non-delta lobe, so emitter sampling applies (Mitsuba's `BSDFFlags::Smooth`).
    pub fn has_smooth(&self) -> bool {
        match self {
            Bsdf::Diffuse { .. }
            | Bsdf::RoughConductor { .. }
            | Bsdf::RoughDielectric { .. }
            | Bsdf::Plastic(_)
            | Bsdf::RoughPlastic(_)
            | Bsdf::PPlastic(_) => true,
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => false,
            Bsdf::Blend { bsdfs, .. } => bsdfs[0].has_smooth() || bsdfs[1].has_smooth(),
            Bsdf::TwoSided { front, back } => front.has_smooth() || back.has_smooth(),
            Bsdf::Mask { nested, .. }
            | Bsdf::BumpMap { nested, .. }
            | Bsdf::NormalMap { nested, .. } => nested.has_smooth(),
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
            | Bsdf::RoughPlastic(_)
            | Bsdf::PPlastic(_) => false,
            Bsdf::TwoSided { front, back } => front.has_transmission() || back.has_transmission(),
            Bsdf::Blend { bsdfs, .. } => bsdfs[0].has_transmission() || bsdfs[1].has_transmission(),
            Bsdf::BumpMap { nested, .. } | Bsdf::NormalMap { nested, .. } => {
                nested.has_transmission()
            }
        }
    }

    /// The microfacet view of a `RoughDielectric` variant.
    #[inline]
    fn rough_dielectric(&self, sp: &ShadingPoint) -> Option<RoughDielectric<'_>> {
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
                    alpha_u.eval_1_at(sp.uv, &sp.attrs),
                    alpha_v.eval_1_at(sp.uv, &sp.attrs),
                    *sample_visible,
                ),
                eta: *eta,
                specular_reflectance,
                specular_transmittance,
            }),
            _ => None,
        }
    }

    /// The microfacet view of a `RoughConductor` variant at `sp` (the roughness textures
    /// evaluated there, four floats and a reference: cheap to build per call, as Mitsuba
    /// builds its distribution per call).
    #[inline]
    fn rough(&self, sp: &ShadingPoint) -> Option<RoughConductor<'_>> {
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
                    alpha_u.eval_1_at(sp.uv, &sp.attrs),
                    alpha_v.eval_1_at(sp.uv, &sp.attrs),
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
