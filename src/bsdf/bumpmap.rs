//! Mitsuba 3's `bumpmap` adapter (`src/bsdfs/bumpmap.cpp`): a height field `h` (a scalar
//! texture, Mitsuba's `eval_1`) displaces the surface along its shading normal, and the
//! nested BSDF is evaluated in the frame of the displaced surface, ignoring, as Mitsuba
//! and pbrt do, the texture-space derivative of the normal itself (Blinn 1978):
//!
//! ```text
//! ∇h = scale · (∂h/∂u, ∂h/∂v)                         (Texture::eval_1_grad)
//! dp/du' = dp/du + n (∂h/∂u − n·dp/du)     dp/dv' = dp/dv + n (∂h/∂v − n·dp/dv)
//! n' = normalize(dp/du' × dp/dv'), flipped to the side of the geometric normal
//! ```
//!
//! `n'` is taken into the local shading frame, and its tangent is `dp/du` made orthogonal
//! to it. That last step is reproduced **exactly as Mitsuba 3.9.1 writes it**: the
//! world-space `dp/du` is orthogonalised against the *local* `n'` (`bumpmap.cpp`,
//! `frame()`), so the tangent's rotation about `n'` is not the geometric one. It only
//! matters for anisotropic nested BSDFs, and matching Mitsuba's images is the point.
//! Because only the gradient enters, constant offsets of the height field change nothing.

use super::ShadingPoint;
use super::perturbed::Perturbed;
use crate::math::Frame;
use crate::scene::plugins::Builder;
use crate::scene::props::{Class, Props};
use crate::texture::Texture;

/// The bump-mapped frame at `sp`.
#[inline]
pub fn frame(height: &Texture, scale: f32, sp: &ShadingPoint) -> Perturbed {
    let grad = height.eval_1_grad(sp.uv) * scale;
    let n = sp.frame.n;
    let dp_du = sp.dp_du + n * (grad.x - n.dot(sp.dp_du));
    let dp_dv = sp.dp_dv + n * (grad.y - n.dot(sp.dp_dv));
    let mut nw = dp_du.cross(dp_dv).normalize();
    if sp.ng.dot(nw) < 0.0 {
        nw = -nw;
    }
    let nl = sp.frame.to_local(nw);
    // Mitsuba's Gram–Schmidt of the (world) `dp_du` against the (local) normal.
    let s = (sp.dp_du - nl * nl.dot(sp.dp_du)).normalize();
    Perturbed::new(
        Frame {
            s,
            t: nl.cross(s),
            n: nl,
        },
        sp,
    )
}

// ---------------------------------------------------------------- parameters

/// `bumpmap.cpp`'s parameters: one nested texture (any name; the height field) and one
/// nested BSDF, `scale` (default 1).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Bsdf> {
    let g = b.graph();
    let mut height = None;
    for prop in p.objects() {
        let c = g.resolve(prop)?.expect("object property");
        if g.objs[c].class != Class::Texture {
            continue;
        }
        p.consume(prop);
        if height.is_some() {
            return Err(p.err_at(prop, "only a single texture child object can be specified"));
        }
        height = Some(b.texture(c)?);
    }
    let nested = super::perturbed::nested_bsdf(b, p)?;
    let Some(height) = height else {
        return Err(p.err("exactly one texture child object must be specified"));
    };
    let scale = p.float_or("scale", 1.0)? as f32;
    Ok(super::Bsdf::BumpMap {
        height,
        scale,
        nested: Box::new(nested),
    })
}
