//! Mitsuba 3's `spot` emitter (`src/emitters/spot.cpp`): a point light at the origin of
//! `to_world` shining along its local +Z, with intensity `I` (W/sr) inside the cone
//! `cutoff_angle` and Mitsuba's falloff: 1 within `beam_width`, then *linear in the angle*
//! down to 0 at the cutoff, `(cutoff − θ) / (cutoff − beam_width)`. A delta position: the
//! direction sample has discrete probability 1 and weight `I · falloff(θ) / r²`.
//!
//! An optional spatially varying `texture` multiplies the intensity, looked up at
//! `spot.cpp`'s `direction_to_uv`: `uv = ½ + ½ (x, y) / (z · tan(cutoff))` for the local
//! direction `(x, y, z)`, so the texture's unit square spans the cone's circumscribed square.

use super::EmitterSample;
use crate::math::{Mat4, Rgb, Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Spot {
    pub position: Vec3,
    /// World → light frame for directions (inverse of `to_world`'s linear part).
    pub to_local: Mat4,
    pub intensity: Rgb,
    /// Radians.
    pub cutoff_angle: f32,
    pub cos_cutoff: f32,
    pub cos_beam_width: f32,
    /// `1 / (cutoff_angle − beam_width)`.
    pub inv_transition_width: f32,
    /// `tan(cutoff_angle)`: `direction_to_uv`'s scale.
    pub uv_factor: f32,
    /// Mitsuba's `texture` (spatially varying), boxed so that the `Emitter` enum stays small.
    pub texture: Option<Box<Texture>>,
}

impl Spot {
    /// From Mitsuba's parameters (angles in degrees, `beam_width ≤ cutoff_angle`; equal
    /// angles give a hard-edged cone, the transition branch is then never reached).
    pub fn new(to_world: Mat4, intensity: Rgb, cutoff_deg: f32, beam_width_deg: f32) -> Spot {
        let cutoff = cutoff_deg.to_radians();
        let beam = beam_width_deg.to_radians();
        Spot {
            position: to_world.transform_point3(Vec3::ZERO),
            to_local: to_world.inverse(),
            intensity,
            cutoff_angle: cutoff,
            cos_cutoff: cutoff.cos(),
            cos_beam_width: beam.cos(),
            inv_transition_width: 1.0 / (cutoff - beam),
            uv_factor: cutoff.tan(),
            texture: None,
        }
    }

    /// The spot with Mitsuba's projected `texture` (which `spot.cpp` requires to be
    /// spatially varying; the loader checks that).
    pub fn with_texture(mut self, texture: Texture) -> Spot {
        self.texture = Some(Box::new(texture));
        self
    }

    /// `spot.cpp`'s `direction_to_uv` for a direction in the light frame.
    #[inline]
    pub fn direction_to_uv(&self, d_local: Vec3) -> Vec2 {
        let s = 0.5 / (d_local.z * self.uv_factor);
        Vec2::new(0.5 + d_local.x * s, 0.5 + d_local.y * s)
    }

    /// Mitsuba's `falloff_curve` for a direction `d_local` in the light frame.
    #[inline]
    pub fn falloff(&self, d_local: Vec3) -> f32 {
        let cos_theta = d_local.normalize().z;
        if cos_theta <= self.cos_cutoff {
            return 0.0;
        }
        if cos_theta >= self.cos_beam_width {
            1.0
        } else {
            (self.cutoff_angle - cos_theta.acos()) * self.inv_transition_width
        }
    }

    #[inline]
    pub fn sample_direction(&self, p: Vec3) -> Option<EmitterSample> {
        let v = self.position - p;
        let dist2 = v.length_squared();
        if dist2.is_nan() || dist2 <= 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let d = v / dist;
        let d_local = self.to_local.transform_vector3(-d);
        let falloff = self.falloff(d_local);
        if falloff <= 0.0 {
            return None;
        }
        let intensity = match &self.texture {
            Some(t) => self.intensity * t.eval(self.direction_to_uv(d_local)),
            None => self.intensity,
        };
        Some(EmitterSample {
            d,
            dist,
            pdf: 1.0,
            weight: intensity * (falloff / dist2),
            delta: true,
        })
    }
}

// ---------------------------------------------------------------- parameters

/// `spot.cpp`'s parameters: `to_world` (position and +Z axis), `intensity` (default 1),
/// `cutoff_angle` (default 20°), `beam_width` (default ¾ of the cutoff) and the optional
/// projected `texture`, which must be spatially varying (as Mitsuba requires).
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Emitter> {
    let texture = if p.has("texture") {
        let t = b.texture_param(p, "texture", 1.0)?;
        if !t.is_spatially_varying() {
            return Err(p.err(
                "spot: the parameter 'texture' must be spatially varying (e.g. bitmap type)",
            ));
        }
        Some(t)
    } else {
        None
    };
    let to_world = Builder::to_world(p)?;
    let intensity = b.color_param(p, "intensity", 1.0)?;
    let cutoff = p.float_or("cutoff_angle", 20.0)?;
    let beam = p.float_or("beam_width", cutoff * 3.0 / 4.0)?;
    if !(cutoff > 0.0 && cutoff <= 180.0) {
        return Err(p.err(format!(
            "spot: cutoff_angle = {cutoff} must be in (0, 180] degrees"
        )));
    }
    if !(beam >= 0.0 && beam.is_finite()) {
        return Err(p.err(format!(
            "spot: beam_width = {beam} must be a non-negative angle in degrees"
        )));
    }
    // Mitsuba's `falloff_curve` zeroes everything beyond the cutoff first, so a beam
    // width at or past the cutoff is a hard-edged cone: the same as `beam = cutoff`.
    let spot = Spot::new(to_world, intensity, cutoff as f32, beam.min(cutoff) as f32);
    Ok(super::Emitter::Spot(match texture {
        Some(t) => spot.with_texture(t),
        None => spot,
    }))
}
