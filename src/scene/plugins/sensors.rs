//! Parameters of the sensors beside `perspective`/`thinlens`: Mitsuba 3's `orthographic`
//! (`src/sensors/orthographic.cpp`).

use super::{Builder, SensorDesc, f32_of};
use crate::math::Mat4;
use crate::scene::FilmDesc;
use crate::scene::SceneSamplerParams;
use crate::scene::camera::Camera;
use crate::scene::props::Props;

impl Builder<'_> {
    /// `orthographic`: `to_world` (scale allowed: it sets the visible extent, the camera
    /// space seeing `x ∈ [−1, 1]`), `near_clip` 0.01, `far_clip` 10000; no field of view.
    pub(super) fn orthographic_sensor(
        &mut self,
        p: &Props,
        to_world: Mat4,
        film: FilmDesc,
        spp: u32,
        sampler: String,
        sampler_params: SceneSamplerParams,
    ) -> crate::Result<()> {
        let near_clip = f32_of(p.float_or("near_clip", 1e-2)?);
        let far_clip = f32_of(p.float_or("far_clip", 1e4)?);
        if near_clip.is_nan() || near_clip <= 0.0 {
            return Err(p.err("the 'near_clip' parameter must be greater than zero"));
        }
        if near_clip >= far_clip {
            return Err(p.err("the 'near_clip' parameter must be smaller than 'far_clip'"));
        }
        // `ProjectiveCamera` reads it for every projective camera; only `thinlens` uses it.
        p.float("focus_distance")?;
        p.float("shutter_open")?;
        p.float("shutter_close")?;
        p.finish(self.g)?;
        self.sensor = Some(SensorDesc {
            camera: Camera {
                to_world,
                fov_x_deg: 0.0,
                near_clip,
                far_clip,
                width: film.width,
                height: film.height,
                lens: None,
                orthographic: true,
                fov_spec: None,
            },
            film,
            spp,
            sampler,
            sampler_params,
        });
        Ok(())
    }
}
