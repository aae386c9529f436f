//! Mitsuba 3's `plastic` (`src/bsdfs/plastic.cpp`, "SmoothPlastic"): a diffuse base under a
//! smooth dielectric coating. Two lobes, both on the front side only:
//!
//! * a Dirac specular reflection off the coating with weight `F(cos θi)` (times the optional
//!   `specular_reflectance`);
//! * the base's diffuse light, refracted in and out: `ρ / (1 − Fdr_int) · (1/η²) ·
//!   (1 − F(cos θi)) (1 − F(cos θo)) · cos θo / π`, where `1 / (1 − Fdr_int)` sums the
//!   light reflected back and forth inside the coating (`nonlinear` makes that sum
//!   `1 / (1 − ρ Fdr_int)`, which also darkens and saturates the base colour) and `1/η²` is
//!   the radiance compression of entering the denser layer (Mitsuba's `m_inv_eta_2`).
//!
//! The lobe is chosen with probability proportional to `F(cos θi) · w` versus
//! `(1 − F(cos θi)) · (1 − w)`, `w = mean(specular) / (mean(diffuse) + mean(specular))`
//! (Mitsuba's `m_specular_sampling_weight`). `pdf` and `eval` cover the diffuse lobe only.

use super::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance, reflect_local};
use super::ior::ior_param;
use super::{BsdfSample, ShadingPoint};
use crate::math::Rgb;
use crate::math::Vec3;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use crate::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use serde::{Deserialize, Serialize};

/// A `plastic` with its derived constants (Mitsuba's `parameters_changed`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Plastic {
    pub diffuse_reflectance: Texture,
    pub specular_reflectance: Texture,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    pub nonlinear: bool,
    inv_eta_2: f32,
    /// `Fdr(1/η)`: diffuse reflectance of the coating seen from inside.
    fdr_int: f32,
    specular_sampling_weight: f32,
}

impl Plastic {
    pub fn new(
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
    ) -> Plastic {
        let d_mean = diffuse_reflectance.mean();
        let s_mean = specular_reflectance.mean();
        Plastic {
            inv_eta_2: 1.0 / (eta * eta),
            fdr_int: fresnel_diffuse_reflectance(1.0 / eta),
            specular_sampling_weight: s_mean / (d_mean + s_mean),
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
        }
    }

    /// Probability of sampling the specular lobe at `cos θi` with Fresnel term `f_i`.
    #[inline]
    fn prob_specular(&self, f_i: f32) -> f32 {
        let ps = f_i * self.specular_sampling_weight;
        let pd = (1.0 - f_i) * (1.0 - self.specular_sampling_weight);
        ps / (ps + pd)
    }

    /// The diffuse lobe's value without the `cos θo / π` factor.
    #[inline]
    fn diffuse_factor(&self, sp: &ShadingPoint, f_i: f32, f_o: f32) -> Rgb {
        let diff = self.diffuse_reflectance.eval_at(sp.uv, &sp.attrs);
        let denom = if self.nonlinear {
            Rgb::ONE - diff * self.fdr_int
        } else {
            Rgb::splat(1.0 - self.fdr_int)
        };
        diff / denom * (self.inv_eta_2 * (1.0 - f_i) * (1.0 - f_o))
    }

    pub fn sample(
        &self,
        sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        let cos_theta_i = wi.z;
        if cos_theta_i <= 0.0 {
            return None;
        }
        let f_i = fresnel_dielectric(cos_theta_i, self.eta).0;
        let prob_specular = self.prob_specular(f_i);
        if u_lobe < prob_specular {
            let weight =
                self.specular_reflectance.eval_at(sp.uv, &sp.attrs) * (f_i / prob_specular);
            return Some(BsdfSample {
                wo: reflect_local(wi),
                pdf: prob_specular,
                weight,
                delta: true,
                eta: 1.0,
            });
        }
        let prob_diffuse = 1.0 - prob_specular;
        let wo = square_to_cosine_hemisphere(u);
        let pdf = prob_diffuse * square_to_cosine_hemisphere_pdf(wo);
        if pdf.is_nan() || pdf <= 0.0 {
            return None;
        }
        let f_o = fresnel_dielectric(wo.z, self.eta).0;
        Some(BsdfSample {
            wo,
            pdf,
            weight: self.diffuse_factor(sp, f_i, f_o) / prob_diffuse,
            delta: false,
            eta: 1.0,
        })
    }

    /// The diffuse lobe (the specular one is a delta).
    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        let (cos_theta_i, cos_theta_o) = (wi.z, wo.z);
        if !(cos_theta_i > 0.0 && cos_theta_o > 0.0) {
            return (Rgb::ZERO, 0.0);
        }
        let f_i = fresnel_dielectric(cos_theta_i, self.eta).0;
        let f_o = fresnel_dielectric(cos_theta_o, self.eta).0;
        let hemi_pdf = square_to_cosine_hemisphere_pdf(wo);
        let value = self.diffuse_factor(sp, f_i, f_o) * hemi_pdf;
        (value, hemi_pdf * (1.0 - self.prob_specular(f_i)))
    }

    pub fn eval(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
        self.eval_pdf(sp, wi, wo).0
    }

    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        if !(wi.z > 0.0 && wo.z > 0.0) {
            return 0.0;
        }
        let f_i = fresnel_dielectric(wi.z, self.eta).0;
        square_to_cosine_hemisphere_pdf(wo) * (1.0 - self.prob_specular(f_i))
    }
}

// ---------------------------------------------------------------- parameters

/// `plastic.cpp`'s parameters: `int_ior` default "polypropylene" (1.49), `ext_ior` "air"
/// (1.000277), both non-negative; `diffuse_reflectance` 0.5; `specular_reflectance` unset
/// = 1; `nonlinear` false.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let int_ior = ior_param(p, "int_ior", "polypropylene")?;
    let ext_ior = ior_param(p, "ext_ior", "air")?;
    if int_ior < 0.0 || ext_ior < 0.0 {
        return Err(p.err("the interior and exterior indices of refraction must be positive"));
    }
    let eta = int_ior / ext_ior;
    let diffuse_reflectance = b.texture_param(p, "diffuse_reflectance", 0.5)?;
    let specular_reflectance = b.texture_param(p, "specular_reflectance", 1.0)?;
    let nonlinear = p.bool_or("nonlinear", false)?;
    Ok(super::Bsdf::Plastic(Box::new(Plastic::new(
        diffuse_reflectance,
        specular_reflectance,
        eta,
        nonlinear,
    ))))
}
