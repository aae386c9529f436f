//! Mitsuba 3's `dielectric` (`src/bsdfs/dielectric.cpp`): a smooth interface between two
//! dielectrics with relative IOR `eta = int_ior / ext_ior` (the normal points to the
//! exterior). Two Dirac lobes, reflection and refraction, chosen with the probabilities of
//! the unpolarised Fresnel reflectance `R` and transmittance `1 − R`, so the sample weight
//! is just the `specular_*` factor — times `η_ti²` for refraction: in radiance transport
//! (Mitsuba's `TransportMode::Radiance`, the only mode ptlab's path tracer uses) radiance
//! is compressed into the narrower solid angle when entering the denser medium, so it
//! scales by `(1/η_it)²`. The path tracer multiplies `BsdfSample::eta` into its running
//! `eta` and Russian roulette uses `throughput · η²`, which undoes this factor for the
//! survival probability exactly as Mitsuba's `path` integrator does.
//!
//! Both sides scatter (`wi.z < 0` is light from inside); `eval` and `pdf` are zero for
//! every finite `wo`, and there is no smooth lobe, so no emitter sampling happens here.

use super::fresnel::{fresnel_dielectric, reflect_local, refract_local};
use super::ior::ior_param;
use super::{BsdfSample, ShadingPoint};
use crate::math::Vec3;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;

/// Reflection when `u_lobe <= R` (Mitsuba's `sample1 <= r_i`), refraction otherwise; the
/// returned `pdf` is the discrete probability of the chosen lobe.
#[inline]
pub fn sample(
    eta: f32,
    specular_reflectance: &Texture,
    specular_transmittance: &Texture,
    sp: &ShadingPoint,
    wi: Vec3,
    u_lobe: f32,
) -> BsdfSample {
    let cos_theta_i = wi.z;
    let (r_i, cos_theta_t, eta_it, eta_ti) = fresnel_dielectric(cos_theta_i, eta);
    let t_i = 1.0 - r_i;
    if u_lobe <= r_i {
        BsdfSample {
            wo: reflect_local(wi),
            pdf: r_i,
            weight: specular_reflectance.eval_at(sp.uv, &sp.attrs),
            delta: true,
            eta: 1.0,
        }
    } else {
        BsdfSample {
            wo: refract_local(wi, cos_theta_t, eta_ti),
            pdf: t_i,
            weight: specular_transmittance.eval_at(sp.uv, &sp.attrs) * (eta_ti * eta_ti),
            delta: true,
            eta: eta_it,
        }
    }
}

// ---------------------------------------------------------------- parameters

/// `dielectric.cpp`'s parameters: `int_ior`/`ext_ior` ([`eta_param`]);
/// `specular_reflectance` and `specular_transmittance` default to 1 (Mitsuba leaves the
/// texture unset and uses 1).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    Ok(super::Bsdf::Dielectric {
        eta: eta_param(p)?,
        specular_reflectance: b.texture_param(p, "specular_reflectance", 1.0)?,
        specular_transmittance: b.texture_param(p, "specular_transmittance", 1.0)?,
    })
}

/// `eta = int_ior / ext_ior` of `dielectric`/`thindielectric` with Mitsuba's defaults
/// `int_ior` = "bk7" (1.5046) and `ext_ior` = "air" (1.000277) (`dielectric.cpp`,
/// `thindielectric.cpp` constructors), and their check that both are non-negative.
pub(crate) fn eta_param(p: &Props<'_>) -> crate::Result<f32> {
    let int_ior = ior_param(p, "int_ior", "bk7")?;
    let ext_ior = ior_param(p, "ext_ior", "air")?;
    if int_ior < 0.0 || ext_ior < 0.0 {
        return Err(p.err("the interior and exterior indices of refraction must be positive"));
    }
    Ok(int_ior / ext_ior)
}
