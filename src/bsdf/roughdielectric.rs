//! Mitsuba 3's `roughdielectric` (`src/bsdfs/roughdielectric.cpp`): the microfacet
//! refraction model of Walter et al. 2007, "Microfacet Models for Refraction through Rough
//! Surfaces". A microfacet normal `m` is drawn (visible normals, or the full distribution
//! with Walter's roughness widening `1.2 − 0.2 √|cos θi|` that tames the weights), the
//! lobe is chosen by the Fresnel reflectance at `wi·m`, and `wo` is the mirror or the
//! refraction of `wi` about `m`. Densities carry the Jacobians of the half-vector maps:
//! `1 / (4 |wo·m|)` for reflection and `η² |wo·m| / (wi·m + η wo·m)²` for refraction
//! (Walter 2007, eqs. 14 and 17). Refraction is scaled by `1/η²` in radiance transport
//! (Mitsuba's `TransportMode::Radiance`, the "missing term in the original paper"), and
//! `eta` is returned for Russian roulette, as for the smooth `dielectric`.
//!
//! Both sides scatter; `wi.z < 0` is light from inside (the roles of the media swap).

use super::fresnel::fresnel_dielectric;
use super::ior::ior_param;
use super::microfacet::{MicrofacetDistribution, reflect};
use super::{BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;

/// Parameters of one `roughdielectric` at a shading point.
#[derive(Clone, Copy)]
pub struct RoughDielectric<'a> {
    pub distr: MicrofacetDistribution,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    pub specular_reflectance: &'a Texture,
    pub specular_transmittance: &'a Texture,
}

/// `v` with its sign flipped where `s` is negative (Mitsuba's `mulsign`).
#[inline]
fn mulsign(v: Vec3, s: f32) -> Vec3 {
    v * 1f32.copysign(s)
}

/// Mitsuba's `refract(wi, m, cos_theta_t, eta_ti)`.
#[inline]
pub(super) fn refract_m(wi: Vec3, m: Vec3, cos_theta_t: f32, eta_ti: f32) -> Vec3 {
    m * wi.dot(m).mul_add(eta_ti, cos_theta_t) - wi * eta_ti
}

impl RoughDielectric<'_> {
    /// The distribution the sampler draws from: Walter et al.'s widened roughness when not
    /// sampling visible normals (Mitsuba's `scale_alpha`, applied after the 10⁻⁴ clamp).
    #[inline]
    fn sample_distr(&self, cos_theta_i: f32) -> MicrofacetDistribution {
        let mut d = self.distr;
        if !d.sample_visible {
            let s = 1.2 - 0.2 * cos_theta_i.abs().sqrt();
            d.alpha_u *= s;
            d.alpha_v *= s;
        }
        d
    }

    /// Mitsuba's `sample`; `None` where its weight is zero for geometric reasons (grazing
    /// `wi`, zero density, or `wo` on the wrong side of `m` — the shadowing term vanishes).
    ///
    /// Without visible-normal sampling the weight is Walter's `G |wi·m| / (|cos θi| cos θm)`,
    /// which assumes `m` was drawn from `D` itself; Mitsuba draws it from the widened `D_s`
    /// (and `pdf` reports `D_s`), so its weight is `eval / pdf · D_s(m) / D(m)` rather than
    /// `eval / pdf`. We keep Mitsuba's weight so that renders match Mitsuba's.
    pub fn sample(
        &self,
        sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        let cos_theta_i = wi.z;
        if cos_theta_i == 0.0 {
            return None;
        }
        let (m, pdf_m) = self
            .sample_distr(cos_theta_i)
            .sample(mulsign(wi, cos_theta_i), u);
        if pdf_m == 0.0 {
            return None;
        }
        let wi_m = wi.dot(m);
        let (f, cos_theta_t, eta_it, eta_ti) = fresnel_dielectric(wi_m, self.eta);
        let selected_r = u_lobe <= f;
        let (wo, eta, mut weight, dwh_dwo, lobe_p) = if selected_r {
            let wo = reflect(wi, m);
            let w = self.specular_reflectance.eval_at(sp.uv, &sp.attrs);
            (wo, 1.0, w, 1.0 / (4.0 * wo.dot(m)), f)
        } else {
            let wo = refract_m(wi, m, cos_theta_t, eta_ti);
            let w = self.specular_transmittance.eval_at(sp.uv, &sp.attrs) * (eta_ti * eta_ti);
            let wo_m = wo.dot(m);
            let denom = eta_it.mul_add(wo_m, wi_m);
            (
                wo,
                eta_it,
                w,
                eta_it * eta_it * wo_m / (denom * denom),
                1.0 - f,
            )
        };
        let g = if self.distr.sample_visible {
            self.distr.smith_g1(wo, m)
        } else {
            self.distr.g(wi, wo, m) * wi_m / (cos_theta_i * m.z)
        };
        weight *= g;
        let pdf = pdf_m * lobe_p * dwh_dwo.abs();
        if g == 0.0 || !(pdf > 0.0 && pdf.is_finite() && weight.is_finite()) {
            return None;
        }
        Some(BsdfSample {
            wo,
            pdf,
            weight,
            delta: false,
            eta,
        })
    }

    /// The generalised half vector of Walter 2007 (eq. 16 for refraction), on the side of
    /// the macro-normal; with the relative IOR seen from `wi` and whether it is reflection.
    #[inline]
    fn half_vector(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32, bool) {
        let reflect = wi.z * wo.z > 0.0;
        let eta = if wi.z > 0.0 { self.eta } else { 1.0 / self.eta };
        let m = (wi + wo * if reflect { 1.0 } else { eta }).normalize();
        (mulsign(m, m.z), eta, reflect)
    }

    /// Mitsuba's `eval`: `F D G / (4 |cos θi|)` for reflection and
    /// `|(1/η²) (1 − F) D G η² (wi·m)(wo·m) / (cos θi (wi·m + η wo·m)²)|` for refraction.
    pub fn eval(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
        let cos_theta_i = wi.z;
        if cos_theta_i == 0.0 {
            return Rgb::ZERO;
        }
        let (m, eta, reflect) = self.half_vector(wi, wo);
        let inv_eta = 1.0 / eta;
        let d = self.distr.eval(m);
        let (wi_m, wo_m) = (wi.dot(m), wo.dot(m));
        let f = fresnel_dielectric(wi_m, self.eta).0;
        let g = self.distr.g(wi, wo, m);
        if reflect {
            self.specular_reflectance.eval_at(sp.uv, &sp.attrs)
                * (f * d * g / (4.0 * cos_theta_i.abs()))
        } else {
            let denom = eta.mul_add(wo_m, wi_m);
            let value = (inv_eta * inv_eta * (1.0 - f) * d * g * eta * eta * wi_m * wo_m
                / (cos_theta_i * denom * denom))
                .abs();
            self.specular_transmittance.eval_at(sp.uv, &sp.attrs) * value
        }
    }

    /// Mitsuba's `pdf`: the sampling density of `m` (widened distribution when not
    /// sampling visible normals), times the Fresnel lobe probability, times the Jacobian;
    /// zero where micro- and macro-surface disagree on the side of `wi` or `wo`.
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        let cos_theta_i = wi.z;
        if cos_theta_i == 0.0 {
            return 0.0;
        }
        let (m, eta, reflect) = self.half_vector(wi, wo);
        let (wi_m, wo_m) = (wi.dot(m), wo.dot(m));
        if !(wi_m * cos_theta_i > 0.0 && wo_m * wo.z > 0.0) {
            return 0.0;
        }
        let dwh_dwo = if reflect {
            1.0 / (4.0 * wo_m)
        } else {
            let denom = eta.mul_add(wo_m, wi_m);
            eta * eta * wo_m / (denom * denom)
        };
        let prob = self
            .sample_distr(cos_theta_i)
            .pdf(mulsign(wi, cos_theta_i), m);
        let f = fresnel_dielectric(wi_m, self.eta).0;
        let prob = prob * if reflect { f } else { 1.0 - f };
        prob * dwh_dwo.abs()
    }
}

// ---------------------------------------------------------------- parameters

/// `roughdielectric.cpp`'s parameters: IORs as `dielectric` but they must also differ;
/// microfacet parameters as `roughconductor` (beckmann, alpha 0.1, textures allowed,
/// sample_visible true); `specular_*` default 1.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let int_ior = ior_param(p, "int_ior", "bk7")?;
    let ext_ior = ior_param(p, "ext_ior", "air")?;
    if int_ior < 0.0 || ext_ior < 0.0 || int_ior == ext_ior {
        return Err(
            p.err("the interior and exterior indices of refraction must be positive and differ")
        );
    }
    let (distribution, alpha_u, alpha_v) = super::microfacet::texture_params(b, p)?;
    Ok(super::Bsdf::RoughDielectric {
        distribution,
        alpha_u,
        alpha_v,
        eta: int_ior / ext_ior,
        specular_reflectance: b.texture_param(p, "specular_reflectance", 1.0)?,
        specular_transmittance: b.texture_param(p, "specular_transmittance", 1.0)?,
        sample_visible: p.bool_or("sample_visible", true)?,
    })
}
