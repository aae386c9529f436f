//! Mitsuba 3's `mask` (`src/bsdfs/mask.cpp`): blends a nested BSDF with a *null* lobe (the
//! surface is absent) by `opacity ∈ [0, 1]` (a scalar texture, clamped; Mitsuba's
//! `eval_1`).
//!
//! The null lobe is a Dirac transmission straight through, `wo = −wi`, chosen with
//! probability `1 − opacity`, weight 1, on both sides. Mitsuba's `path` integrator gives it no
//! special treatment: it is a delta lobe (no emitter sampling from it, no MIS at the next
//! emitter hit) and it **counts as a bounce** for `max_depth` and Russian roulette. Shadow
//! rays see masked surfaces as opaque, as Mitsuba's `ray_test` does.
//!
//! `eval` and `pdf` are the nested ones times `opacity`. `sample` returns the nested sample
//! unchanged (its `pdf` *not* scaled by `opacity`), exactly as Mitsuba does; the weight
//! `eval / pdf` is the same either way. (The sampled density of directions is
//! `opacity · pdf_nested`, which is what `pdf` reports; the MIS weight that Mitsuba computes
//! from the unscaled sample pdf is reproduced on purpose, and it is exact wherever the opacity
//! is 0 or 1, the usual cut-out use.)

use super::{Bsdf, BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;

#[inline]
fn opacity(opacity: &Texture, sp: &ShadingPoint) -> f32 {
    opacity.eval_1_at(sp.uv, &sp.attrs).clamp(0.0, 1.0)
}

pub fn sample(
    op: &Texture,
    nested: &Bsdf,
    sp: &ShadingPoint,
    wi: Vec3,
    u_lobe: f32,
    u: [f32; 2],
) -> Option<BsdfSample> {
    let o = opacity(op, sp);
    if u_lobe < o {
        nested.sample(sp, wi, u_lobe / o, u)
    } else {
        Some(BsdfSample {
            wo: -wi,
            pdf: 1.0 - o,
            weight: Rgb::ONE,
            delta: true,
            eta: 1.0,
        })
    }
}

pub fn eval(op: &Texture, nested: &Bsdf, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
    nested.eval(sp, wi, wo) * opacity(op, sp)
}

pub fn pdf(op: &Texture, nested: &Bsdf, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> f32 {
    nested.pdf(sp, wi, wo) * opacity(op, sp)
}

pub fn eval_pdf(op: &Texture, nested: &Bsdf, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
    let (v, p) = nested.eval_pdf(sp, wi, wo);
    let o = opacity(op, sp);
    (v * o, p * o)
}

// ---------------------------------------------------------------- parameters

/// `mask.cpp`'s parameters: `opacity` (float or texture, default 0.5) and exactly one
/// nested BSDF.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Bsdf> {
    let opacity = b.texture_param(p, "opacity", 0.5)?;
    let nested = b.one_nested_bsdf(
        p,
        "cannot specify more than one child BSDF",
        "child BSDF not specified",
    )?;
    Ok(Bsdf::Mask {
        opacity,
        nested: Box::new(nested),
    })
}
