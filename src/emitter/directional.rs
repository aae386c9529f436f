//! Mitsuba 3's `directional` emitter (`src/emitters/directional.cpp`): light arriving from
//! infinitely far along the unit direction `d` (local +Z of `to_world`) with irradiance `E`
//! (W/m² on a surface perpendicular to `d`). A delta direction: the sample is `−d` with
//! discrete probability 1 and weight `E`; the light "position" is placed `2R` away, `R` the
//! radius of the scene's bounding sphere (`Emitter::set_scene`), which bounds the shadow ray.

use super::EmitterSample;
use crate::math::{Rgb, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Directional {
    /// Unit direction the light travels in.
    pub direction: Vec3,
    pub irradiance: Rgb,
    /// Scene bounding-sphere radius, set by `Scene::build` as Mitsuba's `set_scene`:
    /// `max(RayEpsilon, R · (1 + RayEpsilon))`.
    pub bsphere_radius: f32,
}

impl Directional {
    #[inline]
    pub fn sample_direction(&self) -> Option<EmitterSample> {
        Some(EmitterSample {
            d: -self.direction,
            dist: 2.0 * self.bsphere_radius,
            pdf: 1.0,
            weight: self.irradiance,
            delta: true,
        })
    }
}
