//! Mitsuba 3's `directional` emitter (`src/emitters/directional.cpp`): light arriving from
//! infinitely far along the unit direction `d` (local +Z of `to_world`) with irradiance `E`
//! (W/m² on a surface perpendicular to `d`). A delta direction: the sample is `−d` with
//! discrete probability 1 and weight `E`; the light "position" is placed `2R` away, `R` the
//! radius of the scene's bounding sphere (`Emitter::set_scene`), which bounds the shadow ray.

use super::EmitterSample;
use crate::math::{Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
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

// ---------------------------------------------------------------- parameters

/// `directional.cpp`'s parameters: `irradiance` (default 1) and either `direction`
/// (Mitsuba builds `to_world` as `Transform::to_frame(Frame(normalize(d)))`, whose +Z is
/// `d`) or `to_world` (its +Z); the bounding sphere is fitted by `Scene::build`.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Emitter> {
    let direction = match p.point("direction")? {
        Some(d) => {
            if p.has("to_world") {
                return Err(p.err(
                    "only one of the parameters 'direction' and 'to_world' can be specified at the same time",
                ));
            }
            d.as_vec3()
        }
        None => Builder::to_world(p)?.transform_vector3(Vec3::Z),
    };
    let direction = direction.normalize();
    if !direction.is_finite() {
        return Err(p.err("directional: the direction must be a non-zero vector"));
    }
    let irradiance = b.color_param(p, "irradiance", 1.0)?;
    Ok(super::Emitter::Directional(Directional {
        direction,
        irradiance,
        bsphere_radius: 0.0,
    }))
}
