//! Mitsuba 3's `constant` environment (`src/emitters/constant.cpp`): uniform radiance from
//! every direction, sampled uniformly over the sphere (`square_to_uniform_sphere`, pdf 1/4π).

use super::EmitterSample;
use crate::math::Rgb;
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::warp::{square_to_uniform_sphere, square_to_uniform_sphere_pdf};

pub fn sample_direction(radiance: Rgb, u: [f32; 2]) -> Option<EmitterSample> {
    let d = square_to_uniform_sphere(u);
    let pdf = square_to_uniform_sphere_pdf();
    Some(EmitterSample {
        d,
        dist: f32::INFINITY,
        pdf,
        weight: radiance / pdf,
        delta: false,
    })
}

// ---------------------------------------------------------------- parameters

/// `constant.cpp`'s parameters: `radiance` (default 1).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Emitter> {
    let radiance = b.color_param(p, "radiance", 1.0)?;
    Ok(super::Emitter::Constant { radiance })
}
