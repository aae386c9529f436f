//! Mitsuba 3's `blendbsdf` (`src/bsdfs/blendbsdf.cpp`): a linear blend of two BSDFs by a
//! scalar `weight ∈ [0, 1]` (float or texture, Mitsuba's `eval_1`, clamped):
//! `f = (1 − w) f₀ + w f₁`, `pdf = (1 − w) p₀ + w p₁`.
//!
//! Sampling picks BSDF 1 when the lobe variate is `≤ w` (rescaled to `u / w`), BSDF 0
//! otherwise (rescaled to `(u − w) / (1 − w)`), and — exactly as Mitsuba, like `mask` —
//! returns the chosen BSDF's own sample (its pdf and its `eval / pdf` weight), not the
//! blend's. The expected contribution is the blend's either way; the MIS weight Mitsuba
//! computes from that pdf is reproduced on purpose (exact where `w` is 0 or 1).

use super::{Bsdf, BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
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
    if u_lobe > w {
        b[0].sample(sp, wi, (u_lobe - w) / (1.0 - w), u)
    } else {
        b[1].sample(sp, wi, u_lobe / w, u)
    }
}

pub fn eval_pdf(w: &Texture, b: &[Bsdf; 2], sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
    let w = weight(w, sp);
    let (f0, p0) = b[0].eval_pdf(sp, wi, wo);
    let (f1, p1) = b[1].eval_pdf(sp, wi, wo);
    (f0 * (1.0 - w) + f1 * w, p0 * (1.0 - w) + p1 * w)
}
