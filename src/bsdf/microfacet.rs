//! Beckmann and GGX microfacet distributions, transcribed from Mitsuba 3's
//! `MicrofacetDistribution` (`include/mitsuba/render/microfacet.h`): Walter et al. 2007,
//! "Microfacet Models for Refraction through Rough Surfaces"; visible-normal sampling after
//! Heitz & d'Eon 2014 with Jakob's improved Beckmann inversion and Heitz 2018's exact GGX
//! routine. Anisotropic roughness: `alpha_u` along the tangent (local x), `alpha_v` along
//! the bitangent (local y).

use super::MicrofacetKind;
use crate::math::{PI, Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use crate::warp::{erf, erfinv, safe_sqrt, square_to_uniform_disk_concentric};

const INV_SQRT_PI: f32 = 0.564_189_6;

/// A microfacet normal distribution with fixed roughness.
#[derive(Clone, Copy, Debug)]
pub struct MicrofacetDistribution {
    pub kind: MicrofacetKind,
    pub alpha_u: f32,
    pub alpha_v: f32,
    pub sample_visible: bool,
}

impl MicrofacetDistribution {
    /// Mitsuba's `configure()` clamps both roughnesses to at least 10⁻⁴.
    #[inline]
    pub fn new(kind: MicrofacetKind, alpha_u: f32, alpha_v: f32, sample_visible: bool) -> Self {
        MicrofacetDistribution {
            kind,
            alpha_u: alpha_u.max(1e-4),
            alpha_v: alpha_v.max(1e-4),
            sample_visible,
        }
    }

    #[inline]
    fn is_isotropic(&self) -> bool {
        self.alpha_u == self.alpha_v
    }

    /// `D(m)`; zero where `D · cos θm ≤ 10⁻²⁰` (Mitsuba's guard against numerical trouble).
    #[inline]
    pub fn eval(&self, m: Vec3) -> f32 {
        let alpha_uv = self.alpha_u * self.alpha_v;
        let cos_theta = m.z;
        let cos_theta_2 = cos_theta * cos_theta;
        let xu = m.x / self.alpha_u;
        let yv = m.y / self.alpha_v;
        let result = match self.kind {
            MicrofacetKind::Beckmann => {
                (-(xu * xu + yv * yv) / cos_theta_2).exp()
                    / (PI * alpha_uv * cos_theta_2 * cos_theta_2)
            }
            MicrofacetKind::Ggx => {
                let t = xu * xu + yv * yv + m.z * m.z;
                1.0 / (PI * alpha_uv * t * t)
            }
        };
        if result * cos_theta > 1e-20 {
            result
        } else {
            0.0
        }
    }

    /// Density of [`Self::sample`] over microfacet normals (solid angle).
    #[inline]
    pub fn pdf(&self, wi: Vec3, m: Vec3) -> f32 {
        let d = self.eval(m);
        if self.sample_visible {
            d * self.smith_g1(wi, m) * wi.dot(m).abs() / wi.z
        } else {
            d * m.z
        }
    }

    /// Samples a microfacet normal; returns it with its solid-angle density.
    pub fn sample(&self, wi: Vec3, u: [f32; 2]) -> (Vec3, f32) {
        if !self.sample_visible {
            let (sin_phi, cos_phi, alpha_2) = if self.is_isotropic() {
                let (s, c) = crate::warp::sin_cos(2.0 * PI * u[1]);
                (s, c, self.alpha_u * self.alpha_u)
            } else {
                let ratio = self.alpha_v / self.alpha_u;
                let tmp = ratio * (2.0 * PI * u[1]).tan();
                let cos_phi =
                    (1.0 / tmp.mul_add(tmp, 1.0).sqrt()).copysign((u[1] - 0.5).abs() - 0.25);
                let sin_phi = cos_phi * tmp;
                let a = cos_phi / self.alpha_u;
                let b = sin_phi / self.alpha_v;
                (sin_phi, cos_phi, 1.0 / (a * a + b * b))
            };
            let (cos_theta, pdf) = match self.kind {
                MicrofacetKind::Beckmann => {
                    let cos_theta = 1.0 / (1.0 - alpha_2 * (1.0 - u[0]).ln()).sqrt();
                    let cos_theta_3 = (cos_theta * cos_theta * cos_theta).max(1e-20);
                    let pdf = (1.0 - u[0]) / (PI * self.alpha_u * self.alpha_v * cos_theta_3);
                    (cos_theta, pdf)
                }
                MicrofacetKind::Ggx => {
                    let tan_theta_m_2 = alpha_2 * u[0] / (1.0 - u[0]);
                    let cos_theta = 1.0 / (1.0 + tan_theta_m_2).sqrt();
                    let temp = 1.0 + tan_theta_m_2 / alpha_2;
                    let cos_theta_3 = (cos_theta * cos_theta * cos_theta).max(1e-20);
                    let pdf = 1.0 / (PI * self.alpha_u * self.alpha_v * cos_theta_3 * temp * temp);
                    (cos_theta, pdf)
                }
            };
            let sin_theta = (1.0 - cos_theta * cos_theta).sqrt();
            (
                Vec3::new(cos_phi * sin_theta, sin_phi * sin_theta, cos_theta),
                pdf,
            )
        } else {
            // Step 1: stretch wi.
            let wi_p = Vec3::new(self.alpha_u * wi.x, self.alpha_v * wi.y, wi.z).normalize();
            let (sin_phi, cos_phi) = sincos_phi(wi_p);
            let cos_theta = wi_p.z;
            // Step 2: sample the slope distribution of the α = 1 configuration.
            let slope = self.sample_visible_11(cos_theta, u);
            // Step 3: rotate and unstretch.
            let slope = Vec2::new(
                (cos_phi * slope.x - sin_phi * slope.y) * self.alpha_u,
                (sin_phi * slope.x + cos_phi * slope.y) * self.alpha_v,
            );
            // Step 4: normal and density.
            let m = Vec3::new(-slope.x, -slope.y, 1.0).normalize();
            let pdf = self.eval(m) * self.smith_g1(wi, m) * wi.dot(m).abs() / wi.z;
            (m, pdf)
        }
    }

    /// Smith's separable shadowing-masking `G1(wi, m) · G1(wo, m)`.
    #[inline]
    pub fn g(&self, wi: Vec3, wo: Vec3, m: Vec3) -> f32 {
        self.smith_g1(wi, m) * self.smith_g1(wo, m)
    }

    /// Smith's `G1(v, m)`; Beckmann uses Walter et al.'s rational approximation (< 0.35 %
    /// error) exactly as Mitsuba. Zero where `v` sees the back of `m`.
    #[inline]
    pub fn smith_g1(&self, v: Vec3, m: Vec3) -> f32 {
        let au = self.alpha_u * v.x;
        let av = self.alpha_v * v.y;
        let xy_alpha_2 = au * au + av * av;
        let tan_theta_alpha_2 = xy_alpha_2 / (v.z * v.z);
        let mut result = match self.kind {
            MicrofacetKind::Beckmann => {
                let a = 1.0 / tan_theta_alpha_2.sqrt();
                let a_sqr = a * a;
                if a >= 1.6 {
                    1.0
                } else {
                    (3.535 * a + 2.181 * a_sqr) / (1.0 + 2.276 * a + 2.577 * a_sqr)
                }
            }
            MicrofacetKind::Ggx => 2.0 / (1.0 + (1.0 + tan_theta_alpha_2).sqrt()),
        };
        if xy_alpha_2 == 0.0 {
            result = 1.0;
        }
        if v.dot(m) * v.z <= 0.0 {
            result = 0.0;
        }
        result
    }

    /// Visible-slope sampling for α = 1 (Mitsuba's `sample_visible_11`).
    fn sample_visible_11(&self, cos_theta_i: f32, u: [f32; 2]) -> Vec2 {
        match self.kind {
            MicrofacetKind::Beckmann => {
                let tan_theta_i = safe_sqrt((-cos_theta_i).mul_add(cos_theta_i, 1.0)) / cos_theta_i;
                let cot_theta_i = 1.0 / tan_theta_i;
                let maxval = erf(cot_theta_i);
                let mut s = [u[0].clamp(1e-6, 1.0 - 1e-6), u[1].clamp(1e-6, 1.0 - 1e-6)];
                let mut x = maxval - (maxval + 1.0) * erf((-s[0].ln()).sqrt());
                s[0] *=
                    1.0 + maxval + INV_SQRT_PI * tan_theta_i * (-cot_theta_i * cot_theta_i).exp();
                for _ in 0..3 {
                    let slope = erfinv(x);
                    let value = 1.0 + x + INV_SQRT_PI * tan_theta_i * (-slope * slope).exp() - s[0];
                    let derivative = 1.0 - slope * tan_theta_i;
                    x -= value / derivative;
                }
                Vec2::new(erfinv(x), erfinv(2.0 * s[1] - 1.0))
            }
            MicrofacetKind::Ggx => {
                let mut p = square_to_uniform_disk_concentric(u);
                let s = 0.5 * (1.0 + cos_theta_i);
                let lo = safe_sqrt(1.0 - p.x * p.x);
                p.y = lo + (p.y - lo) * s;
                let x = p.x;
                let y = p.y;
                let z = safe_sqrt(1.0 - p.length_squared());
                let sin_theta_i = safe_sqrt(1.0 - cos_theta_i * cos_theta_i);
                let norm = 1.0 / sin_theta_i.mul_add(y, cos_theta_i * z);
                Vec2::new(cos_theta_i * y - sin_theta_i * z, x) * norm
            }
        }
    }
}

/// Mitsuba's `Frame3f::sincos_phi`: `(sin φ, cos φ)` of `v`, `(0, 1)` along the pole.
#[inline]
fn sincos_phi(v: Vec3) -> (f32, f32) {
    let sin_theta_2 = v.x * v.x + v.y * v.y;
    if sin_theta_2.abs() <= 4.0 * f32::EPSILON {
        return (0.0, 1.0);
    }
    let inv = 1.0 / sin_theta_2.sqrt();
    ((v.y * inv).clamp(-1.0, 1.0), (v.x * inv).clamp(-1.0, 1.0))
}

/// Mirror `wi` about the microfacet normal `m` (Mitsuba's `reflect(wi, m)`).
#[inline]
pub fn reflect(wi: Vec3, m: Vec3) -> Vec3 {
    m * (2.0 * wi.dot(m)) - wi
}

// ---------------------------------------------------------------- parameters

/// `distribution`: beckmann|ggx, default beckmann (`MicrofacetDistribution`'s
/// constructor from properties).
pub(crate) fn kind_param(p: &Props<'_>) -> crate::Result<MicrofacetKind> {
    Ok(match p.string("distribution")? {
        None => MicrofacetKind::Beckmann,
        Some((d, prop)) => match d.to_ascii_lowercase().as_str() {
            "beckmann" => MicrofacetKind::Beckmann,
            "ggx" => MicrofacetKind::Ggx,
            _ => {
                return Err(p.err_at(
                    prop,
                    format!("invalid distribution \"{d}\", must be \"beckmann\" or \"ggx\""),
                ));
            }
        },
    })
}

/// `distribution` (beckmann|ggx, default beckmann), `alpha` (default 0.1) or both
/// `alpha_u` and `alpha_v`, as plain floats (`roughplastic.cpp` reads them so).
pub(crate) fn float_params(p: &Props<'_>) -> crate::Result<(MicrofacetKind, f64, f64)> {
    let distribution = kind_param(p)?;
    let (alpha_u, alpha_v) = if p.has("alpha_u") || p.has("alpha_v") {
        if !(p.has("alpha_u") && p.has("alpha_v")) {
            return Err(p.err("both 'alpha_u' and 'alpha_v' must be specified"));
        }
        if p.has("alpha") {
            return Err(p.err("specify either 'alpha' or 'alpha_u'/'alpha_v'"));
        }
        (p.float_or("alpha_u", 0.1)?, p.float_or("alpha_v", 0.1)?)
    } else {
        let a = p.float_or("alpha", 0.1)?;
        (a, a)
    };
    Ok((distribution, alpha_u, alpha_v))
}

/// `distribution` and the roughness of `roughconductor`/`roughdielectric`/`pplastic`:
/// `alpha` (default 0.1) or both `alpha_u` and `alpha_v`, each a float or a texture
/// (Mitsuba 3.9.1 reads them with `props.texture<Texture>`; its `eval_1` is the roughness
/// at the hit).
pub(crate) fn texture_params(
    b: &mut Builder<'_>,
    p: &Props<'_>,
) -> crate::Result<(MicrofacetKind, Texture, Texture)> {
    let distribution = kind_param(p)?;
    if p.has("alpha_u") || p.has("alpha_v") {
        if !(p.has("alpha_u") && p.has("alpha_v")) {
            return Err(p.err("both 'alpha_u' and 'alpha_v' must be specified"));
        }
        if p.has("alpha") {
            return Err(p.err("specify either 'alpha' or 'alpha_u'/'alpha_v'"));
        }
        let au = b.texture_param(p, "alpha_u", 0.1)?;
        let av = b.texture_param(p, "alpha_v", 0.1)?;
        Ok((distribution, au, av))
    } else {
        let a = b.texture_param(p, "alpha", 0.1)?;
        Ok((distribution, a.clone(), a))
    }
}
