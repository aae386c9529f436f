//! Mitsuba 3's `twosided` adapter (`src/bsdfs/twosided.cpp`): `front` answers for
//! `wi.z > 0` with the directions as given; `back` answers for `wi.z < 0` with both `wi`
//! and `wo` mirrored through the tangent plane (`z → −z`), and a sampled `wo` is mirrored
//! back. `wi.z == 0` is black, as in Mitsuba's two-BSDF branch.

use super::{Bsdf, BsdfSample, ShadingPoint};
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::{Class, Props};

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

// ---------------------------------------------------------------- parameters

/// `twosided.cpp`'s parameters: one nested BSDF for both sides, or two (front, back),
/// neither transmissive nor itself `twosided`.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Bsdf> {
    let g = b.graph();
    let mut sides = Vec::new();
    for prop in p.objects() {
        let c = g.resolve(prop)?.expect("object property");
        if g.objs[c].class != Class::Bsdf {
            continue;
        }
        p.consume(prop);
        if sides.len() == 2 {
            return Err(p.err_at(prop, "cannot take more than two nested BSDFs"));
        }
        if g.objs[c].ty == "twosided" {
            return Err(p.err_at(prop, "a twosided BSDF cannot contain another twosided BSDF"));
        }
        let side = b.bsdf(c)?;
        // `twosided.cpp`: "Only materials without a transmission component can
        // be nested!"
        if side.has_transmission() {
            return Err(p.err_at(
                prop,
                "only materials without a transmission component can be nested in a twosided BSDF",
            ));
        }
        sides.push(side);
    }
    match sides.len() {
        0 => Err(p.err("needs a nested BSDF")),
        1 => {
            let f = Box::new(sides.pop().expect("one side"));
            Ok(Bsdf::TwoSided {
                front: f.clone(),
                back: f,
            })
        }
        _ => {
            let back = Box::new(sides.pop().expect("two sides"));
            let front = Box::new(sides.pop().expect("two sides"));
            Ok(Bsdf::TwoSided { front, back })
        }
    }
}
