//! Mitsuba 3's `point` emitter (`src/emitters/point.cpp`): a delta position with intensity
//! `I` (W/sr); the direction sample has discrete probability 1 and weight `I / r²`.

use super::EmitterSample;
use crate::math::{Rgb, Vec3};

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
