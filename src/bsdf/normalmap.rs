//! Mitsuba 3's `normalmap` adapter (`src/bsdfs/normalmap.cpp`): the texture's RGB encodes
//! the shading normal in the local shading frame as `(x + 1) / 2` per component (so a
//! texel of (0.5, 0.5, 1) changes nothing); the nested BSDF is evaluated in the frame of
//! `n' = normalize(2 · rgb − 1)` (Mitsuba's `eval_3`: the texture's raw RGB, which is why
//! normal maps are loaded with `raw = true`).
//!
//! The tangent is the local `s` axis (1, 0, 0) made orthogonal to `n'`, as Mitsuba 3.9.1
//! computes it (mitsuba3 PR #905, which replaced the older Gram–Schmidt of the world-space
//! `dp/du`; only anisotropic nested BSDFs can tell).

use super::ShadingPoint;
use super::perturbed::Perturbed;
use crate::math::{Frame, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;

/// The normal-mapped frame at `sp`.
#[inline]
pub fn frame(normals: &Texture, sp: &ShadingPoint) -> Perturbed {
    let c = normals.eval_at(sp.uv, &sp.attrs);
    let n = (c * 2.0 - Vec3::ONE).normalize();
    let s = (Vec3::X - n * n.x).normalize();
    Perturbed::new(
        Frame {
            s,
            t: n.cross(s),
            n,
        },
        sp,
    )
}

// ---------------------------------------------------------------- parameters

/// `normalmap.cpp`'s parameters: the texture `normalmap` (required) and one nested BSDF.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    if !p.has("normalmap") {
        return Err(p.err("the parameter \"normalmap\" (a texture) is required"));
    }
    let normals = b.texture_param(p, "normalmap", 0.0)?;
    let nested = super::perturbed::nested_bsdf(b, p)?;
    Ok(super::Bsdf::NormalMap {
        normals,
        nested: Box::new(nested),
    })
}
