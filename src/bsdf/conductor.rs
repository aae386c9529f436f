//! Mitsuba 3's `conductor` (`src/bsdfs/conductor.cpp`): a smooth mirror whose reflectance
//! is the conductor Fresnel term. A Dirac delta: `eval` and `pdf` are zero for every
//! finite `wo`, `sample` returns the mirror direction with discrete probability 1.

use super::fresnel::fresnel_conductor;
use super::{BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::texture::Texture;

#[inline]
pub fn sample(
    eta: Rgb,
    k: Rgb,
    specular_reflectance: &Texture,
    sp: &ShadingPoint,
    wi: Vec3,
) -> Option<BsdfSample> {
    let cos_theta_i = wi.z;
    if cos_theta_i <= 0.0 {
        return None;
    }
    let weight =
        specular_reflectance.eval_at(sp.uv, &sp.attrs) * fresnel_conductor(cos_theta_i, eta, k);
    Some(BsdfSample {
        wo: Vec3::new(-wi.x, -wi.y, wi.z),
        pdf: 1.0,
        weight,
        delta: true,
        eta: 1.0,
    })
}
