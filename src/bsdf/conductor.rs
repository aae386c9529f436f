//! Mitsuba 3's `conductor` (`src/bsdfs/conductor.cpp`): a smooth mirror whose reflectance
//! is the conductor Fresnel term. A Dirac delta: `eval` and `pdf` are zero for every
//! finite `wo`, `sample` returns the mirror direction with discrete probability 1.

use super::fresnel::fresnel_conductor;
use super::named_conductors::NAMED_CONDUCTORS;
use super::{BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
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

// ---------------------------------------------------------------- parameters

/// `conductor.cpp`'s parameters: `eta`/`k`/`material` ([`ior_params`]) and
/// `specular_reflectance` (default 1).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let (eta, k) = ior_params(b, p)?;
    Ok(super::Bsdf::Conductor {
        eta,
        k,
        specular_reflectance: b.texture_param(p, "specular_reflectance", 1.0)?,
    })
}

/// `eta`, `k` and `material` of `conductor`/`roughconductor` (`conductor.cpp`): the
/// default material is `none`, a perfect mirror with η = 0, k = 1; explicit `eta`
/// requires `material` to stay `none`; other names take Mitsuba's RGB values from
/// [`NAMED_CONDUCTORS`] (every name Mitsuba 3.9.1 ships spectra for, case-sensitive as
/// its file lookup).
pub(crate) fn ior_params(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<(Rgb, Rgb)> {
    let material = p.string("material")?;
    let name = material.map(|m| m.0).unwrap_or("none");
    if p.has("eta") || name == "none" {
        let eta = b.color_param(p, "eta", 0.0)?;
        let k = b.color_param(p, "k", 1.0)?;
        if name != "none" {
            return Err(p.err("should specify either (eta, k) or material, not both"));
        }
        Ok((eta, k))
    } else {
        let prop = material.expect("named material").1;
        if p.has("k") {
            return Err(p.err("should specify either (eta, k) or material, not both"));
        }
        match NAMED_CONDUCTORS.iter().find(|(n, _, _)| *n == name) {
            Some((_, eta, k)) => Ok((Rgb::from_array(*eta), Rgb::from_array(*k))),
            None => Err(p.err_at(
                prop,
                format!(
                    "unknown conductor material \"{name}\"; valid choices are: none, {}",
                    NAMED_CONDUCTORS
                        .iter()
                        .map(|(n, _, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }
}
