//! Mitsuba 3's `thindielectric` (`src/bsdfs/thindielectric.cpp`): an infinitely thin slab
//! of dielectric (a window pane, a soap bubble) whose two parallel interfaces are
//! collapsed into one surface. Light either reflects (a Dirac lobe) or passes straight
//! through undeflected (`wo = −wi`, Mitsuba's `Null` transmission: the two refractions
//! cancel). The infinite series of internal bounces is summed in closed form: with the
//! single-interface Fresnel `R` and `T = 1 − R`,
//! `R' = R + T²R + T²R³ + … = R + T²R / (1 − R²) = 2R / (1 + R)`, `T' = 1 − R'`.
//! Lobes are chosen with probabilities `R'` and `T'`, so the weights are the `specular_*`
//! factors. No radiance scaling and `eta = 1`: the ray ends in the medium it started in.

use super::fresnel::{fresnel_dielectric, reflect_local};
use super::{BsdfSample, ShadingPoint};
use crate::math::Vec3;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;

/// `R'` at `|cos θi|` (both sides behave the same: Mitsuba evaluates `fresnel` at
/// `abs(cos_theta(wi))`).
#[inline]
pub fn reflectance(eta: f32, cos_theta_i: f32) -> f32 {
    let r = fresnel_dielectric(cos_theta_i.abs(), eta).0;
    r * (2.0 / (1.0 + r))
}

#[inline]
pub fn sample(
    eta: f32,
    specular_reflectance: &Texture,
    specular_transmittance: &Texture,
    sp: &ShadingPoint,
    wi: Vec3,
    u_lobe: f32,
) -> BsdfSample {
    let r = reflectance(eta, wi.z);
    let t = 1.0 - r;
    if u_lobe <= r {
        BsdfSample {
            wo: reflect_local(wi),
            pdf: r,
            weight: specular_reflectance.eval_at(sp.uv, &sp.attrs),
            delta: true,
            eta: 1.0,
        }
    } else {
        BsdfSample {
            wo: -wi,
            pdf: t,
            weight: specular_transmittance.eval_at(sp.uv, &sp.attrs),
            delta: true,
            eta: 1.0,
        }
    }
}

// ---------------------------------------------------------------- parameters

/// `thindielectric.cpp`'s parameters: the same parameters and defaults as `dielectric`.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    Ok(super::Bsdf::ThinDielectric {
        eta: super::dielectric::eta_param(p)?,
        specular_reflectance: b.texture_param(p, "specular_reflectance", 1.0)?,
        specular_transmittance: b.texture_param(p, "specular_transmittance", 1.0)?,
    })
}
