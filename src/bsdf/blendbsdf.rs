//! Mitsuba 3's `blendbsdf` (`src/bsdfs/blendbsdf.cpp`): a linear blend of two BSDFs by a
//! scalar `weight ∈ [0, 1]` (float or texture, Mitsuba's `eval_1`, clamped):
//! `f = (1 − w) f₀ + w f₁`, `pdf = (1 − w) p₀ + w p₁`.
//!
//! Sampling picks BSDF 1 when the lobe variate is `≤ w` (rescaled to `u / w`), BSDF 0
//! otherwise (rescaled to `(u − w) / (1 − w)`), and returns the **mixture's** sample, as
//! Mitsuba 3.9.1 does (measured with `scalar_rgb` `BlendBSDF.sample` against its children's
//! `sample`/`eval_pdf`, to float precision): with `i` the chosen child, `j` the other and
//! `wᵢ`, `wⱼ` their blend weights,
//!
//! `pdf = wᵢ·pdfᵢ(sample) + wⱼ·pⱼ(wo)`, `weight = (wᵢ·weightᵢ·pdfᵢ(sample) + wⱼ·fⱼ(wo)) / pdf`,
//!
//! the chosen child's value and pdf taken from its own sample, the other's from `eval_pdf`.
//! For smooth children that is the one-sample mixture estimator `f(wo) / pdf(wo)`
//! (unbiased, and its pdf is the one `eval_pdf` reports, so MIS is consistent). For a
//! **delta** child it adds the other child's density at the mirror direction to a discrete
//! probability: the delta lobe's expected contribution becomes
//! `wᵢ·(wᵢ F + wⱼ fⱼ)/(wᵢ + wⱼ pⱼ)` instead of `wᵢ F` — energy is lost (a 0.5 blend of
//! rough plastic and smooth gold renders 22 % darker than the children's average). ptlab
//! reproduces it, because the references are Mitsuba's; the `delta` flag and `eta` are the
//! chosen child's, as Mitsuba's `sampled_type`.

use super::{Bsdf, BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::{Class, Props};
use crate::texture::Texture;

#[inline]
fn weight(w: &Texture, sp: &ShadingPoint) -> f32 {
    w.eval_1_at(sp.uv, &sp.attrs).clamp(0.0, 1.0)
}

pub fn sample(
    w: &Texture,
    b: &[Bsdf; 2],
    sp: &ShadingPoint,
    wi: Vec3,
    u_lobe: f32,
    u: [f32; 2],
) -> Option<BsdfSample> {
    let w = weight(w, sp);
    // (chosen child, its blend weight, the other's, the rescaled lobe variate). `w > 0`
    // whenever child 1 is chosen with `u_lobe > 0`; a zero variate with `w = 0` (where
    // Mitsuba divides 0 by 0) takes child 0, whose weight is then 1.
    let (i, wi_w, u_child) = if u_lobe > w || w == 0.0 {
        (0, 1.0 - w, ((u_lobe - w) / (1.0 - w)).max(0.0))
    } else {
        (1, w, u_lobe / w)
    };
    let s = b[i].sample(sp, wi, u_child, u)?;
    let wj = 1.0 - wi_w;
    if wj == 0.0 {
        // The other child has no share: the mixture is the chosen child (exact).
        return Some(s);
    }
    let (fj, pj) = b[1 - i].eval_pdf(sp, wi, s.wo);
    let pdf = wi_w * s.pdf + wj * pj;
    if pdf.is_nan() || pdf <= 0.0 {
        return None;
    }
    let value = s.weight * (wi_w * s.pdf) + fj * wj;
    Some(BsdfSample {
        pdf,
        weight: value / pdf,
        ..s
    })
}

pub fn eval_pdf(w: &Texture, b: &[Bsdf; 2], sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
    let w = weight(w, sp);
    let (f0, p0) = b[0].eval_pdf(sp, wi, wo);
    let (f1, p1) = b[1].eval_pdf(sp, wi, wo);
    (f0 * (1.0 - w) + f1 * w, p0 * (1.0 - w) + p1 * w)
}

// ---------------------------------------------------------------- parameters

/// `blendbsdf.cpp`'s parameters: `weight` (float or texture, required — Mitsuba 3.9.1 has
/// no default) and exactly two nested BSDFs, in document order.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Bsdf> {
    let g = b.graph();
    if !p.has("weight") {
        return Err(p.err("the parameter \"weight\" (a float or texture in [0, 1]) is required"));
    }
    let weight = b.texture_param(p, "weight", 0.5)?;
    let mut nested = Vec::new();
    for prop in p.objects() {
        let c = g.resolve(prop)?.expect("object property");
        if g.objs[c].class != Class::Bsdf {
            continue;
        }
        p.consume(prop);
        if nested.len() == 2 {
            return Err(p.err_at(prop, "a blendbsdf takes exactly two child BSDFs"));
        }
        nested.push(b.bsdf(c)?);
    }
    let Ok(bsdfs) = <[Bsdf; 2]>::try_from(nested) else {
        return Err(p.err("two child BSDFs must be specified"));
    };
    Ok(Bsdf::Blend {
        weight,
        bsdfs: Box::new(bsdfs),
    })
}
