//! Mitsuba 3's `diffuse` (`src/bsdfs/diffuse.cpp`): Lambertian reflection, one-sided,
//! cosine-weighted hemisphere sampling.

use super::{BsdfSample, ShadingPoint};
use crate::math::{INV_PI, Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use crate::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};

/// `wo` from `square_to_cosine_hemisphere`, so the weight `eval / pdf` is the reflectance.
#[inline]
pub fn sample(
    reflectance: &Texture,
    sp: &ShadingPoint,
    wi: Vec3,
    u: [f32; 2],
) -> Option<BsdfSample> {
    if wi.z <= 0.0 {
        return None;
    }
    let wo = square_to_cosine_hemisphere(u);
    let pdf = square_to_cosine_hemisphere_pdf(wo);
    if pdf <= 0.0 {
        return None;
    }
    Some(BsdfSample {
        wo,
        pdf,
        weight: reflectance.eval_at(sp.uv, &sp.attrs),
        delta: false,
        eta: 1.0,
    })
}

/// `reflectance / π · cos θo` on the front side, zero elsewhere.
#[inline]
pub fn eval(reflectance: &Texture, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return Rgb::ZERO;
    }
    reflectance.eval_at(sp.uv, &sp.attrs) * (INV_PI * wo.z)
}

#[inline]
pub fn pdf(wi: Vec3, wo: Vec3) -> f32 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return 0.0;
    }
    square_to_cosine_hemisphere_pdf(wo)
}

// ---------------------------------------------------------------- parameters

/// `diffuse.cpp`'s parameters: `reflectance` (float, spectrum or texture; default 0.5).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    Ok(super::Bsdf::Diffuse {
        reflectance: b.texture_param(p, "reflectance", 0.5)?,
    })
}
