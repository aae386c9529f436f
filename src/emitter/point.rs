//! Mitsuba 3's `point` emitter (`src/emitters/point.cpp`): a delta position with intensity
//! `I` (W/sr); the direction sample has discrete probability 1 and weight `I / r²`.

use super::EmitterSample;
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

pub fn sample_direction(position: Vec3, intensity: Rgb, p: Vec3) -> Option<EmitterSample> {
    let v = position - p;
    let dist2 = v.length_squared();
    if dist2.is_nan() || dist2 <= 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    Some(EmitterSample {
        d: v / dist,
        dist,
        pdf: 1.0,
        weight: intensity / dist2,
        delta: true,
    })
}

// ---------------------------------------------------------------- parameters

/// `point.cpp`'s parameters: `position` or `to_world` (its origin; not both), `intensity`
/// (default 1).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Emitter> {
    let has_tw = p.has("to_world");
    let position = match p.point("position")? {
        Some(pos) => {
            if has_tw {
                return Err(
                    p.err("only one of the parameters 'position' and 'to_world' can be specified")
                );
            }
            pos.as_vec3()
        }
        None => Builder::to_world(p)?.transform_point3(Vec3::ZERO),
    };
    let intensity = b.color_param(p, "intensity", 1.0)?;
    Ok(super::Emitter::Point {
        position,
        intensity,
    })
}
