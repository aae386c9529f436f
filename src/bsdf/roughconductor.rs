//! Mitsuba 3's `roughconductor` (`src/bsdfs/roughconductor.cpp`): Walter et al. 2007
//! microfacet reflection `F(wi·m) · D(m) · G(wi, wo, m) / (4 cos θi)` (the `cos θo` of the
//! rendering equation cancels against the BRDF's `1 / (4 cos θi cos θo)`), with Smith's
//! separable `G` and Fresnel evaluated at `dot(wi, m)`.

use super::fresnel::fresnel_conductor;
use super::microfacet::{MicrofacetDistribution, reflect};
use super::{BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;

/// Parameters of one `roughconductor` at a shading point.
#[derive(Clone, Copy)]
pub struct RoughConductor<'a> {
    pub distr: MicrofacetDistribution,
    pub eta: Rgb,
    pub k: Rgb,
    pub specular_reflectance: &'a Texture,
}

impl RoughConductor<'_> {
    /// Samples `m` (visible normals or all normals), reflects `wi` about it.
    pub fn sample(&self, sp: &ShadingPoint, wi: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
        let cos_theta_i = wi.z;
        if cos_theta_i <= 0.0 {
            return None;
        }
        let (m, pdf_m) = self.distr.sample(wi, u);
        let wo = reflect(wi, m);
        if !(pdf_m != 0.0 && wo.z > 0.0) {
            return None;
        }
        let g_weight = if self.distr.sample_visible {
            self.distr.smith_g1(wo, m)
        } else {
            self.distr.g(wi, wo, m) * wi.dot(m) / (cos_theta_i * m.z)
        };
        // Jacobian of the half-direction mapping.
        let pdf = pdf_m / (4.0 * wo.dot(m));
        let f = fresnel_conductor(wi.dot(m), self.eta, self.k);
        let weight = f * g_weight * self.specular_reflectance.eval_at(sp.uv, &sp.attrs);
        if !(pdf > 0.0 && pdf.is_finite() && weight.is_finite()) {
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

    pub fn eval(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
        self.eval_pdf(sp, wi, wo, false).0
    }

    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        let cos_theta_i = wi.z;
        let cos_theta_o = wo.z;
        let m = (wo + wi).normalize();
        if !(cos_theta_i > 0.0 && cos_theta_o > 0.0 && wi.dot(m) > 0.0 && wo.dot(m) > 0.0) {
            return 0.0;
        }
        if self.distr.sample_visible {
            self.distr.eval(m) * self.distr.smith_g1(wi, m) / (4.0 * cos_theta_i)
        } else {
            self.distr.pdf(wi, m) / (4.0 * wo.dot(m))
        }
    }

    /// Mitsuba's `eval_pdf`; with `want_pdf == false` it is `eval` (whose side test does
    /// not include the `dot(·, m) > 0` checks — `smith_g1` zeroes those cases anyway).
    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3, want_pdf: bool) -> (Rgb, f32) {
        let cos_theta_i = wi.z;
        let cos_theta_o = wo.z;
        if !(cos_theta_i > 0.0 && cos_theta_o > 0.0) {
            return (Rgb::ZERO, 0.0);
        }
        let h = (wo + wi).normalize();
        let d = self.distr.eval(h);
        if d == 0.0 {
            return (Rgb::ZERO, 0.0);
        }
        let g1_wi = self.distr.smith_g1(wi, h);
        let g = g1_wi * self.distr.smith_g1(wo, h);
        let value = d * g / (4.0 * cos_theta_i);
        let f = fresnel_conductor(wi.dot(h), self.eta, self.k);
        let result = f * value * self.specular_reflectance.eval_at(sp.uv, &sp.attrs);
        let pdf = if want_pdf && wi.dot(h) > 0.0 && wo.dot(h) > 0.0 {
            if self.distr.sample_visible {
                d * g1_wi / (4.0 * cos_theta_i)
            } else {
                self.distr.pdf(wi, h) / (4.0 * wo.dot(h))
            }
        } else {
            0.0
        };
        (result, pdf)
    }
}

// ---------------------------------------------------------------- parameters

/// `roughconductor.cpp`'s parameters: those of `conductor` plus `distribution`
/// (beckmann|ggx, default beckmann), `alpha` 0.1 or `alpha_u` + `alpha_v` (floats or
/// textures) and `sample_visible` (default true).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let (eta, k) = super::conductor::ior_params(b, p)?;
    let (distribution, alpha_u, alpha_v) = super::microfacet::texture_params(b, p)?;
    Ok(super::Bsdf::RoughConductor {
        distribution,
        alpha_u,
        alpha_v,
        eta,
        k,
        specular_reflectance: b.texture_param(p, "specular_reflectance", 1.0)?,
        sample_visible: p.bool_or("sample_visible", true)?,
    })
}
