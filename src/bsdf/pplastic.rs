//! Mitsuba 3's `pplastic` (`src/bsdfs/pplastic.cpp`) in its unpolarized form (what the RGB
//! variants compute): a rough dielectric specular lobe and a diffuse base simply *added*,
//! without plastic's internal-scattering model — neither energy-preserving nor
//! -conserving, as Mitsuba's documentation says:
//!
//! ```text
//! f·cos θo = ks · F(wi·h) · D(h) · G(wi, wo, h) / (4 cos θi)
//!          + kd · (1 − F(cos θo)) (1 − F(cos θi)) / π · cos θo
//! ```
//!
//! (`F` the dielectric Fresnel reflectance for η = `int_ior / ext_ior`). Sampling picks the
//! specular lobe with probability `ks_mean / (kd_mean + ks_mean)` (texture means; `ks` = 1
//! when `specular_reflectance` is not given), draws `h` from the microfacet distribution or
//! `wo` cosine-weighted, and weights by `eval / pdf` of the mixture. Front side only.

use super::fresnel::fresnel_dielectric;
use super::ior::ior_param;
use super::microfacet::{MicrofacetDistribution, reflect};
use super::{BsdfSample, ShadingPoint};
use crate::math::{INV_PI, Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use crate::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PPlastic {
    pub distribution: super::MicrofacetKind,
    /// Roughness (scalar textures, as Mitsuba 3.9.1 reads them).
    pub alpha_u: Texture,
    pub alpha_v: Texture,
    pub sample_visible: bool,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    pub diffuse_reflectance: Texture,
    /// `None` = Mitsuba's unset texture (1).
    pub specular_reflectance: Option<Texture>,
    /// `ks_mean / (kd_mean + ks_mean)`.
    pub specular_sampling_weight: f32,
}

impl PPlastic {
    pub fn new(
        distribution: super::MicrofacetKind,
        alpha_u: Texture,
        alpha_v: Texture,
        sample_visible: bool,
        eta: f32,
        diffuse_reflectance: Texture,
        specular_reflectance: Option<Texture>,
    ) -> PPlastic {
        let d_mean = diffuse_reflectance.mean();
        let s_mean = specular_reflectance.as_ref().map_or(1.0, Texture::mean);
        PPlastic {
            distribution,
            alpha_u,
            alpha_v,
            sample_visible,
            eta,
            diffuse_reflectance,
            specular_reflectance,
            specular_sampling_weight: s_mean / (d_mean + s_mean),
        }
    }

    #[inline]
    fn distr(&self, sp: &ShadingPoint) -> MicrofacetDistribution {
        MicrofacetDistribution::new(
            self.distribution,
            self.alpha_u.eval_1_at(sp.uv, &sp.attrs),
            self.alpha_v.eval_1_at(sp.uv, &sp.attrs),
            self.sample_visible,
        )
    }

    pub fn sample(
        &self,
        sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        let front = wi.z > 0.0;
        if !front {
            return None;
        }
        let wo = if u_lobe < self.specular_sampling_weight {
            reflect(wi, self.distr(sp).sample(wi, u).0)
        } else {
            square_to_cosine_hemisphere(u)
        };
        let (f, pdf) = self.eval_pdf(sp, wi, wo);
        let positive = pdf > 0.0;
        if !positive {
            return None;
        }
        let weight = f / pdf;
        if !weight.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wo,
            pdf,
            weight,
            delta: false,
            eta: 1.0,
        })
    }

    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        let (cos_i, cos_o) = (wi.z, wo.z);
        if !(cos_i > 0.0 && cos_o > 0.0) {
            return (Rgb::ZERO, 0.0);
        }
        let distr = self.distr(sp);
        let h = (wo + wi).normalize();
        let d = distr.eval(h);
        let f_spec = fresnel_dielectric(wi.dot(h), self.eta).0;
        let g = distr.g(wi, wo, h);
        let ks = self
            .specular_reflectance
            .as_ref()
            .map_or(Rgb::ONE, |t| t.eval_at(sp.uv, &sp.attrs));
        let specular = ks * (f_spec * d * g / (4.0 * cos_i));
        let r_i = fresnel_dielectric(cos_i, self.eta).0;
        let r_o = fresnel_dielectric(cos_o, self.eta).0;
        let diffuse = self.diffuse_reflectance.eval_at(sp.uv, &sp.attrs)
            * ((1.0 - r_o) * (1.0 - r_i) * INV_PI * cos_o);
        let p_spec = if wi.dot(h) <= 0.0 || wo.dot(h) <= 0.0 {
            0.0
        } else if self.sample_visible {
            d * distr.smith_g1(wi, h) / (4.0 * cos_i)
        } else {
            distr.pdf(wi, h) / (4.0 * wo.dot(h))
        };
        let ps = self.specular_sampling_weight;
        let pdf = ps * p_spec + (1.0 - ps) * square_to_cosine_hemisphere_pdf(wo);
        (specular + diffuse, pdf)
    }
}

// ---------------------------------------------------------------- parameters

/// `pplastic.cpp`'s parameters: `diffuse_reflectance` 0.5, `specular_reflectance` unset
/// (= 1), `int_ior` "polypropylene", `ext_ior` "air" (positive and different), the
/// microfacet parameters of `roughconductor` (beckmann, `alpha` 0.1, textures allowed,
/// `sample_visible` true).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let int_ior = ior_param(p, "int_ior", "polypropylene")?;
    let ext_ior = ior_param(p, "ext_ior", "air")?;
    if int_ior < 0.0 || ext_ior < 0.0 || int_ior == ext_ior {
        return Err(
            p.err("the interior and exterior indices of refraction must be positive and differ")
        );
    }
    let diffuse = b.texture_param(p, "diffuse_reflectance", 0.5)?;
    let specular = if p.has("specular_reflectance") {
        Some(b.texture_param(p, "specular_reflectance", 1.0)?)
    } else {
        None
    };
    let (distribution, alpha_u, alpha_v) = super::microfacet::texture_params(b, p)?;
    let sample_visible = p.bool_or("sample_visible", true)?;
    Ok(super::Bsdf::PPlastic(Box::new(PPlastic::new(
        distribution,
        alpha_u,
        alpha_v,
        sample_visible,
        int_ior / ext_ior,
        diffuse,
        specular,
    ))))
}
