//! Mitsuba 3's `projector` emitter (`src/emitters/projector.cpp`): the reciprocal of a
//! perspective camera. A delta position at the origin of `to_world` projects the
//! `irradiance` texture along its local +Z through the same pixel-to-direction mapping as
//! the `perspective` sensor (horizontal field of view `fov`, aspect ratio of the texture's
//! resolution, 1 for a constant).
//!
//! A point `p_l` in the light frame (z > 0) maps to the texture coordinate of Mitsuba's
//! `perspective_projection(size, size, 0, fov_x, …)`:
//! `u = ½ − ½ cot(fov_x/2) x/z`, `v = ½ − ½ aspect cot(fov_x/2) y/z`; points outside
//! `[0, 1]²` are unlit. As `sample_direction` there, the weight of the (probability 1)
//! direction sample is `E(uv) · π · scale / (z² · (−n·d))`, with `n` the light's +Z in
//! world space and `d` the unit direction towards the light: since `dist² cos³θ = z² cosθ`,
//! a constant `E` projected onto the plane z = 1 gives the same irradiance `π · scale · E`
//! everywhere on the image (the "inverse camera importance" factor of Mitsuba's docs).

use super::EmitterSample;
use crate::math::{Mat4, Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Texture;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Projector {
    pub position: Vec3,
    /// World → light frame for points (inverse of `to_world`).
    pub to_local: Mat4,
    /// `to_world · (0, 0, 1)`: the optical axis in world space (Mitsuba's `ds.n`, not
    /// renormalised, as there).
    pub axis: Vec3,
    /// `cot(fov_x / 2)`.
    pub cot_half_fov: f32,
    /// Texture width / height.
    pub aspect: f32,
    pub scale: f32,
    /// Boxed so that the `Emitter` enum stays small.
    pub irradiance: Box<Texture>,
}

impl Projector {
    /// From Mitsuba's parameters: `fov_x_deg` is the horizontal field of view (after
    /// `fov_axis`, with the texture's aspect ratio).
    pub fn new(to_world: Mat4, irradiance: Texture, fov_x_deg: f32, scale: f32) -> Projector {
        let (w, h) = irradiance.resolution();
        Projector {
            position: to_world.transform_point3(Vec3::ZERO),
            to_local: to_world.inverse(),
            axis: to_world.transform_vector3(Vec3::Z),
            cot_half_fov: 1.0 / (fov_x_deg.to_radians() * 0.5).tan(),
            aspect: w as f32 / h as f32,
            scale,
            irradiance: Box::new(irradiance),
        }
    }

    /// The texture coordinate a light-frame point projects to, `None` behind the projector
    /// or outside the image.
    #[inline]
    pub fn local_to_uv(&self, p_local: Vec3) -> Option<Vec2> {
        if p_local.z.is_nan() || p_local.z <= 0.0 {
            return None;
        }
        let k = 0.5 * self.cot_half_fov / p_local.z;
        let uv = Vec2::new(0.5 - k * p_local.x, 0.5 - k * self.aspect * p_local.y);
        (uv.x >= 0.0 && uv.x <= 1.0 && uv.y >= 0.0 && uv.y <= 1.0).then_some(uv)
    }

    #[inline]
    pub fn sample_direction(&self, p: Vec3) -> Option<EmitterSample> {
        let local = self.to_local.transform_point3(p);
        let uv = self.local_to_uv(local)?;
        let v = self.position - p;
        let dist = v.length();
        if dist.is_nan() || dist <= 0.0 {
            return None;
        }
        let d = v / dist;
        let cos = -self.axis.dot(d);
        let weight = self.irradiance.eval(uv)
            * (std::f32::consts::PI * self.scale / (local.z * local.z * cos));
        if cos.is_nan() || cos <= 0.0 || !weight.is_finite() || weight.max_element() <= 0.0 {
            return None;
        }
        Some(EmitterSample {
            d,
            dist,
            pdf: 1.0,
            weight,
            delta: true,
        })
    }
}

// ---------------------------------------------------------------- parameters

/// `projector.cpp`'s parameters: `irradiance` (a texture or constant, required), `scale`
/// (default 1), `to_world`, and the field of view as the `perspective` sensor's
/// (`fov`/`fov_axis`/`focal_length`, [`crate::scene::camera::fov_x_param`]) on an image of
/// the texture's aspect ratio.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Emitter> {
    if !p.has("irradiance") {
        return Err(p.err("projector: the parameter 'irradiance' has not been specified"));
    }
    let irradiance = b.texture_param(p, "irradiance", 1.0)?;
    let scale = p.float_or("scale", 1.0)? as f32;
    if scale.is_nan() || scale < 0.0 {
        return Err(p.err(format!("projector: scale = {scale} must be non-negative")));
    }
    let to_world = Builder::to_world(p)?;
    let (w, h) = irradiance.resolution();
    let fov_x = crate::scene::camera::fov_x_param(p, w as f64 / h as f64)?;
    if !(fov_x > 0.0 && fov_x < 180.0) {
        return Err(p.err(format!(
            "projector: the horizontal field of view ({fov_x}°) must be in the range (0, 180)"
        )));
    }
    Ok(super::Emitter::Projector(Projector::new(
        to_world, irradiance, fov_x, scale,
    )))
}
