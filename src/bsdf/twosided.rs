//! Mitsuba 3's `twosided` adapter (`src/bsdfs/twosided.cpp`): `front` answers for
//! `wi.z > 0` with the directions as given; `back` answers for `wi.z < 0` with both `wi`
//! and `wo` mirrored through the tangent plane (`z → −z`), and a sampled `wo` is mirrored
//! back. `wi.z == 0` is black, as in Mitsuba's two-BSDF branch.

use super::{Bsdf, BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};

#[inline]
fn flip(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

pub fn sample(
    front: &Bsdf,
    back: &Bsdf,
    sp: &ShadingPoint,
    wi: Vec3,
    u_lobe: f32,
    u: [f32; 2],
) -> Option<BsdfSample> {
    if wi.z > 0.0 {
        front.sample(sp, wi, u_lobe, u)
    } else if wi.z < 0.0 {
        back.sample(sp, flip(wi), u_lobe, u).map(|mut s| {
            s.wo = flip(s.wo);
            s
        })
    } else {
        None
    }
}

pub fn eval(front: &Bsdf, back: &Bsdf, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> Rgb {
    if wi.z > 0.0 {
        front.eval(sp, wi, wo)
    } else if wi.z < 0.0 {
        back.eval(sp, flip(wi), flip(wo))
    } else {
        Rgb::ZERO
    }
}

pub fn pdf(front: &Bsdf, back: &Bsdf, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> f32 {
    if wi.z > 0.0 {
        front.pdf(sp, wi, wo)
    } else if wi.z < 0.0 {
        back.pdf(sp, flip(wi), flip(wo))
    } else {
        0.0
    }
}

pub fn eval_pdf(front: &Bsdf, back: &Bsdf, sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
    if wi.z > 0.0 {
        front.eval_pdf(sp, wi, wo)
    } else if wi.z < 0.0 {
        back.eval_pdf(sp, flip(wi), flip(wo))
    } else {
        (Rgb::ZERO, 0.0)
    }
}
