//! Mitsuba 3's `roughplastic` (`src/bsdfs/roughplastic.cpp`): `plastic` with a rough
//! (microfacet) coating, isotropic Beckmann or GGX.
//!
//! * Glossy lobe: Walter et al. 2007 dielectric microfacet reflection
//!   `F(wi·h) D(h) G(wi, wo, h) / (4 cos θi)` (times the optional `specular_reflectance`).
//! * Diffuse lobe: `ρ / (1 − R_int) · (1/η²) · T(cos θi) T(cos θo) · cos θo / π`, where
//!   `T(μ)` is the rough coating's directional transmittance and `R_int` its hemispherical
//!   internal reflectance (`ρ R_int` in the denominator when `nonlinear`).
//!
//! `T` and `R_int` are precomputed at load exactly as Mitsuba's `parameters_changed`:
//! `T` on 64 cosines `μ = max(10⁻⁶, linspace(0, 1, 64))` by `eval_transmittance` (a 32×32 —
//! 128×128 for η < 1 — Gauss–Legendre quadrature over the visible-normal sampling
//! domain of `∫ G1(wo, m) (1 − F(wi·m)) dm` with `wo` refracted), looked up with linear
//! interpolation (Mitsuba's `lerp_gather`); `R_int = 2 · mean(μ · eval_reflectance(μ, 1/η))`,
//! the cosine-weighted mean of the internal microfacet reflectance.
//!
//! The lobe is chosen with probability `∝ (1 − T(cos θi)) · w` versus `T(cos θi) (1 − w)`
//! with Mitsuba's `specular_sampling_weight` `w`; `pdf` is the mixture of both densities.

use super::MicrofacetKind;
use super::fresnel::fresnel_dielectric;
use super::ior::ior_param;
use super::microfacet::{MicrofacetDistribution, reflect};
use super::roughdielectric::refract_m;
use super::{BsdfSample, ShadingPoint};
use crate::math::{INV_PI, Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use crate::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use serde::{Deserialize, Serialize};

/// Mitsuba's `MI_ROUGH_TRANSMITTANCE_RES`.
pub const TRANSMITTANCE_RES: usize = 64;

/// A `roughplastic` with its precomputed coating tables.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RoughPlastic {
    pub distribution: MicrofacetKind,
    pub alpha: f32,
    pub sample_visible: bool,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    pub diffuse_reflectance: Texture,
    pub specular_reflectance: Texture,
    pub nonlinear: bool,
    inv_eta_2: f32,
    specular_sampling_weight: f32,
    /// `T(μ)` at `μ_j = j / 63` (the first clamped to 10⁻⁶).
    external_transmittance: Vec<f32>,
    internal_reflectance: f32,
}

/// Gauss–Legendre nodes and weights on `[−1, 1]` (Newton iteration on `P_n`, in f64 as
/// Mitsuba's `quad::gauss_legendre`, then rounded to f32).
pub fn gauss_legendre(n: usize) -> (Vec<f32>, Vec<f32>) {
    let mut nodes = vec![0f32; n];
    let mut weights = vec![0f32; n];
    for i in 0..n.div_ceil(2) {
        // Tricomi's initial guess for the i-th root, descending from +1.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0f64, x);
            for k in 2..=n {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pn1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * pn - pn1) / (x * x - 1.0);
            let step = pn / dp;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        nodes[n - 1 - i] = x as f32;
        nodes[i] = -x as f32;
        weights[i] = w as f32;
        weights[n - 1 - i] = w as f32;
    }
    (nodes, weights)
}

/// The quadrature both tables share: `¼ Σ_jk w_j w_k g(m_jk)` over visible normals
/// `m_jk = sample(wi, (x_j/2 + ½, x_k/2 + ½))`, i.e. the expectation of `g` under the
/// visible-normal distribution of `wi`.
fn visible_normal_quadrature(
    distr: &MicrofacetDistribution,
    wi: Vec3,
    eta: f32,
    mut g: impl FnMut(Vec3) -> f64,
) -> f64 {
    let res = if eta > 1.0 { 32 } else { 128 };
    let (nodes, weights) = gauss_legendre(res);
    let mut sum = 0.0f64;
    for (&ny, &wy) in nodes.iter().zip(&weights) {
        for (&nx, &wx) in nodes.iter().zip(&weights) {
            let u = [nx.mul_add(0.5, 0.5), ny.mul_add(0.5, 0.5)];
            let m = distr.sample(wi, u).0;
            sum += g(m) * (wx * wy) as f64 * 0.25;
        }
    }
    sum
}

/// Mitsuba's `eval_transmittance(distr, wi, eta)`: the fraction of light arriving along `wi`
/// that the rough interface refracts, after masking of the refracted ray.
pub fn eval_transmittance(distr: &MicrofacetDistribution, wi: Vec3, eta: f32) -> f32 {
    visible_normal_quadrature(distr, wi, eta, |m| {
        let (f, cos_theta_t, _, eta_ti) = fresnel_dielectric(wi.dot(m), eta);
        let wo = refract_m(wi, m, cos_theta_t, eta_ti);
        if wo.z * wi.z >= 0.0 {
            0.0
        } else {
            (distr.smith_g1(wo, m) * (1.0 - f)) as f64
        }
    }) as f32
}

/// Mitsuba's `eval_reflectance(distr, wi, eta)`: the directional albedo of microfacet
/// reflection off the interface (Fresnel and masking of the reflected ray included).
pub fn eval_reflectance(distr: &MicrofacetDistribution, wi: Vec3, eta: f32) -> f32 {
    visible_normal_quadrature(distr, wi, eta, |m| {
        let wo = reflect(wi, m);
        if wo.z <= 0.0 || wi.z <= 0.0 {
            0.0
        } else {
            let f = fresnel_dielectric(wi.dot(m), eta).0;
            (distr.smith_g1(wo, m) * f) as f64
        }
    }) as f32
}

impl RoughPlastic {
    pub fn new(
        distribution: MicrofacetKind,
        alpha: f32,
        sample_visible: bool,
        eta: f32,
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        nonlinear: bool,
    ) -> RoughPlastic {
        let d_mean = diffuse_reflectance.mean();
        let s_mean = specular_reflectance.mean();
        // Mitsuba builds the precomputation distribution with its default visible-normal
        // sampling, whatever `sample_visible` says.
        let distr = MicrofacetDistribution::new(distribution, alpha, alpha, true);
        let n = TRANSMITTANCE_RES;
        let mut external_transmittance = Vec::with_capacity(n);
        let mut internal = 0.0f64;
        for j in 0..n {
            let mu = (j as f32 / (n - 1) as f32).max(1e-6);
            let wi = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
            external_transmittance.push(eval_transmittance(&distr, wi, eta));
            internal += (eval_reflectance(&distr, wi, 1.0 / eta) * mu) as f64;
        }
        RoughPlastic {
            distribution,
            alpha,
            sample_visible,
            eta,
            diffuse_reflectance,
            specular_reflectance,
            nonlinear,
            inv_eta_2: 1.0 / (eta * eta),
            specular_sampling_weight: s_mean / (d_mean + s_mean),
            external_transmittance,
            internal_reflectance: (internal / n as f64 * 2.0) as f32,
        }
    }

    /// `T(μ)` (precomputed coating transmittance).
    pub fn transmittance(&self, mu: f32) -> f32 {
        let data = &self.external_transmittance;
        let x = mu * (data.len() - 1) as f32;
        let index = (x as u32).min(data.len() as u32 - 2) as usize;
        let (v0, v1) = (data[index], data[index + 1]);
        let t = x - index as f32;
        v0 + (v1 - v0) * t
    }

    /// `R_int` (precomputed internal reflectance of the coating).
    pub fn internal_reflectance(&self) -> f32 {
        self.internal_reflectance
    }

    #[inline]
    fn distr(&self) -> MicrofacetDistribution {
        MicrofacetDistribution::new(
            self.distribution,
            self.alpha,
            self.alpha,
            self.sample_visible,
        )
    }

    #[inline]
    fn prob_specular(&self, t_i: f32) -> f32 {
        let ps = (1.0 - t_i) * self.specular_sampling_weight;
        let pd = t_i * (1.0 - self.specular_sampling_weight);
        ps / (ps + pd)
    }

    pub fn sample(
        &self,
        sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let prob_specular = self.prob_specular(self.transmittance(wi.z));
        let wo = if u_lobe < prob_specular {
            reflect(wi, self.distr().sample(wi, u).0)
        } else {
            square_to_cosine_hemisphere(u)
        };
        let (value, pdf) = self.eval_pdf(sp, wi, wo);
        if pdf.is_nan() || pdf <= 0.0 {
            return None;
        }
        let weight = value / pdf;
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

    /// Mitsuba's `eval_pdf` (the same value as its separate `eval` and `pdf`).
    pub fn eval_pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        let (cos_theta_i, cos_theta_o) = (wi.z, wo.z);
        if !(cos_theta_i > 0.0 && cos_theta_o > 0.0) {
            return (Rgb::ZERO, 0.0);
        }
        let distr = self.distr();
        let t_i = self.transmittance(cos_theta_i);
        let prob_specular = self.prob_specular(t_i);
        let prob_diffuse = 1.0 - prob_specular;
        let h = (wo + wi).normalize();
        let d = distr.eval(h);
        let g1_wi = distr.smith_g1(wi, h);
        let spec_pdf = if self.sample_visible {
            d * g1_wi / (4.0 * cos_theta_i)
        } else {
            distr.pdf(wi, h) / (4.0 * wo.dot(h))
        };
        let pdf = spec_pdf * prob_specular + prob_diffuse * square_to_cosine_hemisphere_pdf(wo);

        let f = fresnel_dielectric(wi.dot(h), self.eta).0;
        let g = distr.smith_g1(wo, h) * g1_wi;
        let specular =
            self.specular_reflectance.eval_at(sp.uv, &sp.attrs) * (f * d * g / (4.0 * cos_theta_i));
        let t_o = self.transmittance(cos_theta_o);
        let diff = self.diffuse_reflectance.eval_at(sp.uv, &sp.attrs);
        let denom = if self.nonlinear {
            Rgb::ONE - diff * self.internal_reflectance
        } else {
            Rgb::splat(1.0 - self.internal_reflectance)
        };
        let diffuse = diff / denom * (INV_PI * self.inv_eta_2 * cos_theta_o * t_i * t_o);
        (specular + diffuse, pdf)
    }

    pub fn eval(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
        self.eval_pdf(sp, wi, wo).0
    }

    pub fn pdf(&self, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> f32 {
        self.eval_pdf(sp, wi, wo).1
    }
}

// ---------------------------------------------------------------- parameters

/// `roughplastic.cpp`'s parameters: those of `plastic` (the IORs must also differ) plus
/// the microfacet parameters of `roughconductor` (beckmann, `alpha` 0.1, `sample_visible`
/// true) as plain floats (Mitsuba reads them so) and, as Mitsuba, no anisotropic
/// roughness.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let int_ior = ior_param(p, "int_ior", "polypropylene")?;
    let ext_ior = ior_param(p, "ext_ior", "air")?;
    if int_ior < 0.0 || ext_ior < 0.0 || int_ior == ext_ior {
        return Err(
            p.err("the interior and exterior indices of refraction must be positive and differ")
        );
    }
    let eta = int_ior / ext_ior;
    let diffuse_reflectance = b.texture_param(p, "diffuse_reflectance", 0.5)?;
    let specular_reflectance = b.texture_param(p, "specular_reflectance", 1.0)?;
    let nonlinear = p.bool_or("nonlinear", false)?;
    let (distribution, alpha_u, alpha_v) = super::microfacet::float_params(p)?;
    if alpha_u != alpha_v {
        return Err(
            p.err("the roughplastic plugin does not support anisotropic microfacet distributions")
        );
    }
    Ok(super::Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
        distribution,
        alpha_u as f32,
        p.bool_or("sample_visible", true)?,
        eta,
        diffuse_reflectance,
        specular_reflectance,
        nonlinear,
    ))))
}
