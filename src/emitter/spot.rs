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
