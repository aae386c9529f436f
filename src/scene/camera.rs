//! Mitsuba's `perspective` and `thinlens` sensors (`src/sensors/perspective.cpp`,
//! `src/sensors/thinlens.cpp`).
//!
//! Camera space is Mitsuba's: +Z looks forward, +Y is up and +X points to the *left* of the
//! image (its `lookat` builds `left = up × dir`), so film x grows towards camera −X.

use crate::math::{Mat4, Ray, Vec2, Vec3};
use crate::scene::plugins::registry::Registry;
use crate::scene::props::Props;
use crate::scene::transform;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Camera {
    pub to_world: Mat4,
    /// Horizontal field of view in degrees (already converted from `fov_axis`).
    pub fov_x_deg: f32,
    pub near_clip: f32,
    pub far_clip: f32,
    pub width: u32,
    pub height: u32,
    /// `thinlens`: a circular aperture focused on a plane; `None` is the pinhole
    /// `perspective` camera.
    pub lens: Option<ThinLens>,
    /// Mitsuba's `orthographic` (`src/sensors/orthographic.cpp`): parallel rays along the
    /// camera's +z, from the camera-space rectangle `x ∈ [−1, 1]`, `y ∈ [−1/a, 1/a]`
    /// (a = width / height) on the near plane, which `to_world` (scale allowed) places and
    /// sizes; `fov_x_deg` is unused.
    #[serde(default)]
    pub orthographic: bool,
    /// The `fov` as the scene gave it, along its `fov_axis`: `fov_x_deg` depends on the film's
    /// aspect for every axis but x, so a film-size override recomputes it from this
    /// ([`Camera::set_resolution`]), as Mitsuba does for a film of that size. `None` where
    /// the horizontal fov is given directly.
    #[serde(default)]
    pub fov_spec: Option<FovSpec>,
}

/// Mitsuba's `fov` parameter with its `fov_axis` (the focal length as its diagonal fov).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FovSpec {
    pub fov_deg: f32,
    pub axis: FovAxis,
}

/// Mitsuba's `thinlens` aperture and focus.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThinLens {
    /// Aperture radius in scene units (Mitsuba raises 0 to `dr::Epsilon`).
    pub aperture_radius: f32,
    /// Distance from the aperture to the plane in focus, along the view axis (Mitsuba's
    /// `ProjectiveCamera` default: `far_clip`).
    pub focus_distance: f32,
}

/// Which axis Mitsuba's `fov` parameter refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
    Smaller,
    Larger,
}

impl FovAxis {
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "x" => FovAxis::X,
            "y" => FovAxis::Y,
            "diagonal" => FovAxis::Diagonal,
            "smaller" => FovAxis::Smaller,
            "larger" => FovAxis::Larger,
            _ => return None,
        })
    }
}

/// Mitsuba's `parse_fov` (`include/mitsuba/render/sensor.h`): the horizontal field of view
/// in degrees for `fov` measured along `axis` on a film of aspect `width / height`.
pub fn fov_x_from_axis(fov_deg: f32, axis: FovAxis, aspect: f32) -> f32 {
    let axis = match axis {
        FovAxis::Smaller => {
            if aspect > 1.0 {
                FovAxis::Y
            } else {
                FovAxis::X
            }
        }
        FovAxis::Larger => {
            if aspect > 1.0 {
                FovAxis::X
            } else {
                FovAxis::Y
            }
        }
        a => a,
    };
    let half = (fov_deg as f64).to_radians() * 0.5;
    let a = aspect as f64;
    let fx = match axis {
        FovAxis::X => return fov_deg,
        FovAxis::Y => 2.0 * (half.tan() * a).atan(),
        FovAxis::Diagonal => {
            let diagonal = 2.0 * half.tan();
            let width = diagonal / (1.0 + 1.0 / (a * a)).sqrt();
            2.0 * (width * 0.5).atan()
        }
        _ => unreachable!("smaller/larger were resolved above"),
    };
    fx.to_degrees() as f32
}

impl Camera {
    /// Renders at `width × height`: with a [`FovSpec`] the horizontal fov is recomputed for
    /// the new aspect (Mitsuba's `parse_fov` on the new film), so an `fov_axis` of y,
    /// smaller, larger or diagonal keeps its meaning — the image is the one Mitsuba renders
    /// on a film of that size, not the old projection stretched to it.
    pub fn set_resolution(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        if let Some(f) = self.fov_spec {
            self.fov_x_deg = fov_x_from_axis(f.fov_deg, f.axis, width as f32 / height as f32);
        }
    }

    /// Whether rays use the lens dimensions (`kernel::dims::LENS`).
    #[inline]
    pub fn has_lens(&self) -> bool {
        self.lens.is_some()
    }

    /// Primary ray through continuous film position `film` (pixels; x right, y down) and,
    /// for a thin lens, aperture sample `lens ∈ [0,1)²` (ignored by the pinhole).
    /// Like Mitsuba, the ray starts on the near plane and ends on the far plane.
    #[inline]
    pub fn generate_ray(&self, film: Vec2, lens: [f32; 2]) -> Ray {
        self.ray_gen().generate_ray(film, lens)
    }

    /// The camera's per-ray constants, computed once for many rays (see [`RayGen`]).
    #[inline]
    pub fn ray_gen(&self) -> RayGen<'_> {
        RayGen {
            cam: self,
            aspect: self.width as f32 / self.height as f32,
            tan_half: (self.fov_x_deg.to_radians() * 0.5).tan(),
            pinhole_origin: self.to_world.transform_point3(Vec3::ZERO),
        }
    }
}

/// A [`Camera`] with the terms that do not depend on the film position computed once
/// (`tan(fov/2)`, the aspect ratio, the pinhole's world origin), as Mitsuba's
/// `PerspectiveCamera` precomputes its `m_sample_to_camera` when the sensor is built:
/// the kernel makes one per rect of pixels and generates their rays from it (issue #15:
/// the `tanf` call alone cost ~60 instructions a sample). The rays are bit for bit
/// [`Camera::generate_ray`]'s, which goes through it too. Borrowing the camera (rather
/// than caching the constants in it) keeps them from going stale when a caller changes
/// `fov_x_deg` or the resolution.
#[derive(Clone, Copy, Debug)]
pub struct RayGen<'a> {
    cam: &'a Camera,
    aspect: f32,
    tan_half: f32,
    pinhole_origin: Vec3,
}

impl<'a> RayGen<'a> {
    /// The camera the constants are of.
    #[inline]
    pub fn camera(&self) -> &'a Camera {
        self.cam
    }

    /// [`Camera::generate_ray`].
    #[inline]
    pub fn generate_ray(&self, film: Vec2, lens: [f32; 2]) -> Ray {
        if self.cam.orthographic {
            return self.orthographic_ray(film);
        }
        match self.cam.lens {
            None => self.pinhole_ray(film),
            Some(l) => self.thin_lens_ray(film, lens, l),
        }
    }

    /// Camera-space point on the `z = 1` plane seen through film position `film`.
    #[inline]
    fn film_to_plane(&self, film: Vec2) -> Vec3 {
        let c = self.cam;
        let sx = film.x / c.width as f32;
        let sy = film.y / c.height as f32;
        Vec3::new(
            (1.0 - 2.0 * sx) * self.tan_half,
            (1.0 - 2.0 * sy) * self.tan_half / self.aspect,
            1.0,
        )
    }

    /// Mitsuba's `ThinLensCamera::sample_ray`: the aperture point is
    /// `r · square_to_uniform_disk_concentric(lens)` on the camera's `z = 0` plane, the ray
    /// aims at the point of the focal plane (`z = focus_distance`) that the pinhole ray
    /// through `film` reaches, and starts where it crosses the near plane.
    #[inline]
    fn thin_lens_ray(&self, film: Vec2, lens: [f32; 2], l: ThinLens) -> Ray {
        let c = self.cam;
        let focus_p = self.film_to_plane(film) * l.focus_distance;
        let a = crate::warp::square_to_uniform_disk_concentric(lens) * l.aperture_radius;
        let aperture_p = Vec3::new(a.x, a.y, 0.0);
        let d_local = (focus_p - aperture_p).normalize();
        let d = c.to_world.transform_vector3(d_local).normalize();
        let o = c.to_world.transform_point3(aperture_p);
        let inv_z = 1.0 / d_local.z;
        let t_near = c.near_clip * inv_z;
        let t_far = c.far_clip * inv_z;
        Ray::new(o + d * t_near, d, t_far - t_near)
    }

    /// Mitsuba's `OrthographicCamera::sample_ray`: origin `to_world(x, y, near_clip)`,
    /// direction `normalize(to_world · (0, 0, 1))`, length `far_clip − near_clip`.
    #[inline]
    fn orthographic_ray(&self, film: Vec2) -> Ray {
        let c = self.cam;
        let sx = film.x / c.width as f32;
        let sy = film.y / c.height as f32;
        let local = Vec3::new(1.0 - 2.0 * sx, (1.0 - 2.0 * sy) / self.aspect, c.near_clip);
        let o = c.to_world.transform_point3(local);
        let d = c.to_world.transform_vector3(Vec3::Z).normalize();
        Ray::new(o, d, c.far_clip - c.near_clip)
    }

    /// Whether [`RayGen::generate_ray`] is the pinhole's, the case
    /// [`RayGen::pinhole_rays`] computes in vector form.
    #[inline]
    pub fn is_pinhole(&self) -> bool {
        !self.cam.orthographic && self.cam.lens.is_none()
    }

    /// [`RayGen::generate_ray`] of a pinhole camera for each of `film` (at most
    /// [`RAY_LANES`]) into `out`, bit for bit, computed across the rays in vector form:
    /// [`RayGen::pinhole_ray`]'s operations in its order, lane by lane (IEEE division and
    /// square root are exact in every vector width; no FMA). Its six divisions a ray made
    /// camera rays about a tenth of `bunny_envmap`'s render (issue #15); sixteen lanes
    /// share each vector division.
    pub fn pinhole_rays(&self, film: &[Vec2], out: &mut [Ray]) {
        debug_assert!(self.is_pinhole() && film.len() <= RAY_LANES && out.len() >= film.len());
        let mut v = PinholeLanes::default();
        for (k, f) in film.iter().enumerate() {
            (v.fx[k], v.fy[k]) = (f.x, f.y);
        }
        let c = PinholeConsts::of(self);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the feature was detected just above.
                unsafe { pinhole_lanes_avx512(&c, &mut v) };
            } else if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                unsafe { pinhole_lanes_avx2(&c, &mut v) };
            } else {
                pinhole_lanes(&c, &mut v);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        pinhole_lanes(&c, &mut v);
        for (k, r) in out[..film.len()].iter_mut().enumerate() {
            *r = Ray::new(
                Vec3::new(v.ox[k], v.oy[k], v.oz[k]),
                Vec3::new(v.dx[k], v.dy[k], v.dz[k]),
                v.tmax[k],
            );
        }
    }

    #[inline]
    fn pinhole_ray(&self, film: Vec2) -> Ray {
        let c = self.cam;
        let local = self.film_to_plane(film);
        let inv_len = 1.0 / local.length();
        let d_local = local * inv_len;
        let d = c.to_world.transform_vector3(d_local).normalize();
        let o = self.pinhole_origin;
        // Near/far planes are perpendicular to the view axis: distances along the ray are
        // clip / cos θ = clip · |local| (local.z == 1).
        let t_near = c.near_clip / inv_len;
        let t_far = c.far_clip / inv_len;
        Ray::new(o + d * t_near, d, t_far - t_near)
    }
}

// ---------------------------------------------------------------- parameters

/// Mitsuba's `parse_fov` (`sensor.h`), shared by `perspective`/`thinlens` and
/// `projector`: `fov` along `fov_axis` (default x) or `focal_length` (default 50mm, a
/// diagonal fov on 36×24 mm film); the horizontal field of view in degrees for an image
/// of aspect `width / height`.
pub(crate) fn fov_x_param(p: &Props, aspect: f64) -> crate::Result<f32> {
    let f = fov_param(p)?;
    Ok(fov_x_from_axis(f.fov_deg, f.axis, aspect as f32))
}

/// The `fov` and its axis as given (a `focal_length` as its diagonal fov), before the
/// film's aspect turns them into a horizontal fov.
pub(crate) fn fov_param(p: &Props) -> crate::Result<FovSpec> {
    if p.has("fov") && p.has("focal_length") {
        return Err(
            p.err("specify either a focal length ('focal_length') or a field of view ('fov')")
        );
    }
    let (fov, axis) = match p.float("fov")? {
        Some(f) => {
            let axis = match p.string("fov_axis")? {
                None => FovAxis::X,
                Some((a, prop)) => FovAxis::parse(&a.to_ascii_lowercase()).ok_or_else(|| {
                    p.err_at(
                        prop,
                        format!("fov_axis \"{a}\" must be one of 'smaller', 'larger', 'diagonal', 'x' or 'y'"),
                    )
                })?,
            };
            (f, axis)
        }
        None => {
            let f = p.string("focal_length")?;
            let text = f.map(|f| f.0).unwrap_or("50mm");
            let num = text.strip_suffix("mm").unwrap_or(text);
            let mm = super::mitsuba::parse_float(num)
                .filter(|v| *v > 0.0)
                .ok_or_else(|| {
                    p.err(format!(
                        "could not parse the focal length \"{text}\" (must be of the form <x>mm)"
                    ))
                })?;
            let diag = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt();
            (
                2.0 * (diag / (2.0 * mm)).atan().to_degrees(),
                FovAxis::Diagonal,
            )
        }
    };
    Ok(FovSpec {
        fov_deg: fov as f32,
        axis,
    })
}

/// What the graph walk gives a sensor plugin, read before the sensor's own parameters:
/// its `to_world` and its film's size.
pub(crate) struct SensorBase {
    pub to_world: Mat4,
    pub width: u32,
    pub height: u32,
}

/// A sensor plugin's constructor (its parameters need no nested objects).
pub(crate) type SensorCtor = fn(&Props<'_>, SensorBase) -> crate::Result<Camera>;

/// Mitsuba's sensor plugins by name (the order of the unsupported-plugin error's list).
pub(crate) static SENSORS: Registry<SensorCtor> = Registry {
    kind: "sensor",
    plugins: &[
        ("perspective", perspective_from_props),
        ("thinlens", thinlens_from_props),
        ("orthographic", orthographic_from_props),
    ],
    first: &[],
    also: &[],
};

/// `perspective` (`src/sensors/perspective.cpp`, `src/render/sensor.cpp`): `fov` with
/// `fov_axis` (default x) or `focal_length` (default 50mm, a diagonal fov on 36×24 mm
/// film), `near_clip` 0.01, `far_clip` 10000, `to_world` without scale.
fn perspective_from_props(p: &Props<'_>, base: SensorBase) -> crate::Result<Camera> {
    projective_from_props(p, base, false)
}

/// `thinlens` (`src/sensors/thinlens.cpp`): the parameters of `perspective` plus
/// `aperture_radius` and `focus_distance` ([`thin_lens_param`]).
fn thinlens_from_props(p: &Props<'_>, base: SensorBase) -> crate::Result<Camera> {
    projective_from_props(p, base, true)
}

fn projective_from_props(p: &Props<'_>, base: SensorBase, thin: bool) -> crate::Result<Camera> {
    let SensorBase {
        to_world,
        width,
        height,
    } = base;
    if transform::has_scale(&to_world) {
        return Err(p.err("scale factors in the camera-to-world transformation are not allowed"));
    }
    let aspect = width as f64 / height as f64;
    let fov_spec = fov_param(p)?;
    let fov_x = fov_x_from_axis(fov_spec.fov_deg, fov_spec.axis, aspect as f32);
    if !(fov_x > 0.0 && fov_x < 180.0) {
        return Err(p.err(format!(
            "the horizontal field of view ({fov_x}°) must be in the range (0, 180)"
        )));
    }
    let near_clip = p.float_or("near_clip", 1e-2)? as f32;
    let far_clip = p.float_or("far_clip", 1e4)? as f32;
    if near_clip.is_nan() || near_clip <= 0.0 {
        return Err(p.err("the 'near_clip' parameter must be greater than zero"));
    }
    if near_clip >= far_clip {
        return Err(p.err("the 'near_clip' parameter must be smaller than 'far_clip'"));
    }
    // `ProjectiveCamera` reads `focus_distance` (default `far_clip`) for every projective
    // camera; only `thinlens` uses it. Shutter times only matter for motion.
    let focus_distance = p.float_or("focus_distance", far_clip as f64)? as f32;
    let lens = if thin {
        Some(thin_lens_param(p, focus_distance)?)
    } else {
        None
    };
    p.float("shutter_open")?;
    p.float("shutter_close")?;
    for name in ["principal_point_offset_x", "principal_point_offset_y"] {
        if p.float(name)?.unwrap_or(0.0) != 0.0 {
            return Err(p.err(format!("{name} is not supported (only 0)")));
        }
    }
    Ok(Camera {
        to_world,
        fov_x_deg: fov_x,
        near_clip,
        far_clip,
        width,
        height,
        lens,
        orthographic: false,
        fov_spec: Some(fov_spec),
    })
}

/// `thinlens` (`src/sensors/thinlens.cpp`): `aperture_radius` is required (Mitsuba's
/// `props.get` without default) and 0 becomes `dr::Epsilon<float>` (2⁻²⁴), as there.
fn thin_lens_param(p: &Props<'_>, focus_distance: f32) -> crate::Result<ThinLens> {
    let Some(r) = p.float("aperture_radius")? else {
        return Err(p.err("thinlens: the parameter \"aperture_radius\" is required"));
    };
    if !(r.is_finite() && r >= 0.0) {
        return Err(p.err(format!(
            "thinlens: aperture_radius = {r} must be finite and non-negative"
        )));
    }
    if !(focus_distance.is_finite() && focus_distance > 0.0) {
        return Err(p.err(format!(
            "thinlens: focus_distance = {focus_distance} must be positive"
        )));
    }
    let aperture_radius = if r == 0.0 {
        f32::EPSILON / 2.0
    } else {
        r as f32
    };
    Ok(ThinLens {
        aperture_radius,
        focus_distance,
    })
}

/// `orthographic` (`src/sensors/orthographic.cpp`): `to_world` (scale allowed: it sets
/// the visible extent, the camera space seeing `x ∈ [−1, 1]`), `near_clip` 0.01,
/// `far_clip` 10000; no field of view.
fn orthographic_from_props(p: &Props<'_>, base: SensorBase) -> crate::Result<Camera> {
    let near_clip = p.float_or("near_clip", 1e-2)? as f32;
    let far_clip = p.float_or("far_clip", 1e4)? as f32;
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
    Ok(Camera {
        to_world: base.to_world,
        fov_x_deg: 0.0,
        near_clip,
        far_clip,
        width: base.width,
        height: base.height,
        lens: None,
        orthographic: true,
        fov_spec: None,
    })
}

/// Rays per call of [`RayGen::pinhole_rays`].
pub const RAY_LANES: usize = 16;

/// [`RayGen::pinhole_ray`]'s inputs and outputs as structure-of-arrays lanes.
#[derive(Default)]
struct PinholeLanes {
    fx: [f32; RAY_LANES],
    fy: [f32; RAY_LANES],
    ox: [f32; RAY_LANES],
    oy: [f32; RAY_LANES],
    oz: [f32; RAY_LANES],
    dx: [f32; RAY_LANES],
    dy: [f32; RAY_LANES],
    dz: [f32; RAY_LANES],
    tmax: [f32; RAY_LANES],
}

/// The per-camera values [`RayGen::pinhole_ray`] reads.
struct PinholeConsts {
    width: f32,
    height: f32,
    tan_half: f32,
    aspect: f32,
    /// `to_world`'s first three columns (x, y, z of each).
    axes: [[f32; 3]; 3],
    origin: [f32; 3],
    near: f32,
    far: f32,
}

impl PinholeConsts {
    fn of(g: &RayGen<'_>) -> PinholeConsts {
        let c = g.cam;
        let m = &c.to_world;
        PinholeConsts {
            width: c.width as f32,
            height: c.height as f32,
            tan_half: g.tan_half,
            aspect: g.aspect,
            axes: [
                m.x_axis.truncate().to_array(),
                m.y_axis.truncate().to_array(),
                m.z_axis.truncate().to_array(),
            ],
            origin: g.pinhole_origin.to_array(),
            near: c.near_clip,
            far: c.far_clip,
        }
    }
}

/// The lanes of [`RayGen::pinhole_rays`]: `film_to_plane`, `1 / |local|`, glam's
/// `transform_vector3` (`x·X + y·Y + z·Z`, in that order) and `normalize` (`v · (1 / |v|)`,
/// `|v| = √((x² + y²) + z²)`), the clip distances and the origin, as the scalar code.
#[inline(always)]
fn pinhole_lanes(c: &PinholeConsts, v: &mut PinholeLanes) {
    for k in 0..RAY_LANES {
        let sx = v.fx[k] / c.width;
        let sy = v.fy[k] / c.height;
        let lx = (1.0 - 2.0 * sx) * c.tan_half;
        let ly = (1.0 - 2.0 * sy) * c.tan_half / c.aspect;
        let lz = 1.0f32;
        let inv_len = 1.0 / ((lx * lx + ly * ly) + lz * lz).sqrt();
        let (ax, ay, az) = (lx * inv_len, ly * inv_len, lz * inv_len);
        let [x, y, z] = c.axes;
        let wx = (x[0] * ax + y[0] * ay) + z[0] * az;
        let wy = (x[1] * ax + y[1] * ay) + z[1] * az;
        let wz = (x[2] * ax + y[2] * ay) + z[2] * az;
        let r = 1.0 / ((wx * wx + wy * wy) + wz * wz).sqrt();
        let (dx, dy, dz) = (wx * r, wy * r, wz * r);
        let t_near = c.near / inv_len;
        let t_far = c.far / inv_len;
        v.ox[k] = c.origin[0] + dx * t_near;
        v.oy[k] = c.origin[1] + dy * t_near;
        v.oz[k] = c.origin[2] + dz * t_near;
        (v.dx[k], v.dy[k], v.dz[k]) = (dx, dy, dz);
        v.tmax[k] = t_far - t_near;
    }
}

/// [`pinhole_lanes`] compiled for AVX-512 (one vector per 16 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pinhole_lanes_avx512(c: &PinholeConsts, v: &mut PinholeLanes) {
    pinhole_lanes(c, v)
}

/// [`pinhole_lanes`] compiled for AVX2 (two vectors per 16 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pinhole_lanes_avx2(c: &PinholeConsts, v: &mut PinholeLanes) {
    pinhole_lanes(c, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector pinhole rays are the scalar ones bit for bit (the stream kernel's camera
    /// rays rest on it): a rotated, translated, non-square camera with odd clip planes, film
    /// positions over the whole film and its edges, every batch length up to 16.
    #[test]
    fn pinhole_rays_equal_scalar_rays_bit_for_bit() {
        use rand::{RngExt, SeedableRng, rngs::SmallRng};
        let cam = Camera {
            to_world: Mat4::from_translation(Vec3::new(0.3, -2.0, 7.5))
                * Mat4::from_rotation_y(2.1)
                * Mat4::from_rotation_x(-0.4),
            fov_x_deg: 37.3,
            near_clip: 0.013,
            far_clip: 977.0,
            width: 301,
            height: 173,
            lens: None,
            orthographic: false,
            fov_spec: None,
        };
        let g = cam.ray_gen();
        assert!(g.is_pinhole());
        let mut rng = SmallRng::seed_from_u64(3);
        let mut films: Vec<Vec2> = (0..400)
            .map(|_| Vec2::new(rng.random::<f32>() * 301.0, rng.random::<f32>() * 173.0))
            .collect();
        films.extend([
            Vec2::ZERO,
            Vec2::new(300.999_98, 172.999_98),
            Vec2::new(150.5, 86.5),
        ]);
        let bits = |r: &Ray| {
            (
                r.o.to_array().map(f32::to_bits),
                r.d.to_array().map(f32::to_bits),
                r.tmax.to_bits(),
            )
        };
        for n in 0..=RAY_LANES {
            for chunk in films.chunks(n.max(1)) {
                let chunk = &chunk[..n.min(chunk.len())];
                let mut out = [Ray::new(Vec3::ZERO, Vec3::Z, 0.0); RAY_LANES];
                g.pinhole_rays(chunk, &mut out);
                for (f, r) in chunk.iter().zip(&out) {
                    assert_eq!(bits(r), bits(&g.generate_ray(*f, [0.5; 2])), "film {f:?}");
                }
            }
        }
    }

    #[test]
    fn fov_axis_conversions_match_mitsuba() {
        // Square film: every axis but diagonal is the same angle.
        for a in [FovAxis::X, FovAxis::Y, FovAxis::Smaller, FovAxis::Larger] {
            assert!((fov_x_from_axis(40.0, a, 1.0) - 40.0).abs() < 1e-4);
        }
        // 2:1 film, 90° vertical: tan(fx/2) = 2·tan(45°) = 2.
        let fx = fov_x_from_axis(90.0, FovAxis::Y, 2.0);
        assert!((fx - 2.0 * 2f32.atan().to_degrees()).abs() < 1e-3);
        assert_eq!(fov_x_from_axis(90.0, FovAxis::Smaller, 2.0), fx);
        // Diagonal of a square film: tan(fx/2) = tan(fd/2)/√2.
        let fd = fov_x_from_axis(90.0, FovAxis::Diagonal, 1.0);
        assert!((fd - 2.0 * (1.0f32 / 2f32.sqrt()).atan().to_degrees()).abs() < 1e-3);
    }

    /// Property: a film-size override keeps the `fov_axis` meaning, as Mitsuba renders a
    /// film of that size. `smaller` on 768×512 is a vertical fov; at 64×43 (the docs suite's
    /// reduced size, aspect 1.488 instead of 1.5) the top-edge ray keeps that vertical angle,
    /// where the horizontal fov computed for the old aspect (what `--res` used to keep)
    /// tilts it by ~0.8 % of the half-height.
    #[test]
    fn resolution_override_recomputes_the_fov_for_the_new_aspect() {
        let spec = FovSpec {
            fov_deg: 28.0,
            axis: FovAxis::Smaller,
        };
        let mut cam = Camera {
            to_world: Mat4::IDENTITY,
            fov_x_deg: fov_x_from_axis(28.0, FovAxis::Smaller, 1.5),
            near_clip: 0.01,
            far_clip: 1000.0,
            width: 768,
            height: 512,
            lens: None,
            orthographic: false,
            fov_spec: Some(spec),
        };
        let top_angle = |c: &Camera| {
            let r = c.generate_ray(Vec2::new(c.width as f32 * 0.5, 0.0), [0.5; 2]);
            r.d.y.atan2(r.d.z).to_degrees()
        };
        assert!((top_angle(&cam) - 14.0).abs() < 1e-3);
        let stale = Camera {
            width: 64,
            height: 43,
            ..cam
        };
        assert!((top_angle(&stale) - 14.0).abs() > 0.05);
        cam.set_resolution(64, 43);
        assert!((top_angle(&cam) - 14.0).abs() < 1e-3, "{}", top_angle(&cam));
        assert_eq!(
            cam.fov_x_deg,
            fov_x_from_axis(28.0, FovAxis::Smaller, 64.0 / 43.0)
        );
    }

    #[test]
    fn centre_ray_looks_forward_and_left_is_plus_x() {
        let cam = Camera {
            to_world: Mat4::IDENTITY,
            fov_x_deg: 90.0,
            near_clip: 0.01,
            far_clip: 1000.0,
            width: 64,
            height: 64,
            lens: None,
            orthographic: false,
            fov_spec: None,
        };
        let r = cam.generate_ray(Vec2::new(32.0, 32.0), [0.5; 2]);
        assert!((r.d - Vec3::Z).length() < 1e-6);
        let left = cam.generate_ray(Vec2::new(0.0, 32.0), [0.5; 2]);
        assert!(left.d.x > 0.0, "film left edge must map to camera +X");
        let top = cam.generate_ray(Vec2::new(32.0, 0.0), [0.5; 2]);
        assert!(top.d.y > 0.0);
        // 90° horizontal fov: the left edge ray is at 45°.
        assert!((left.d.x - left.d.z).abs() < 1e-6);
    }

    /// Thin lens (Mitsuba's `thinlens.cpp`): every lens sample's ray through one film
    /// position passes through the same point of the focal plane — the point the pinhole
    /// ray through that position reaches at depth `focus_distance` — and starts on the near
    /// plane, displaced from the axis by at most the aperture radius.
    #[test]
    fn thin_lens_rays_meet_on_the_focal_plane() {
        let to_world =
            Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)) * Mat4::from_rotation_y(0.4);
        let pinhole = Camera {
            to_world,
            fov_x_deg: 50.0,
            near_clip: 0.1,
            far_clip: 100.0,
            width: 40,
            height: 30,
            lens: None,
            orthographic: false,
            fov_spec: None,
        };
        let lens = ThinLens {
            aperture_radius: 0.2,
            focus_distance: 4.0,
        };
        let cam = Camera {
            lens: Some(lens),
            ..pinhole
        };
        let inv = to_world.inverse();
        for film in [
            Vec2::new(20.0, 15.0),
            Vec2::new(3.5, 27.25),
            Vec2::new(39.0, 1.0),
        ] {
            let p = pinhole.generate_ray(film, [0.5; 2]);
            let pd = inv.transform_vector3(p.d);
            let focus =
                inv.transform_point3(p.o) + pd * ((4.0 - inv.transform_point3(p.o).z) / pd.z);
            for u in [[0.5, 0.5], [0.0, 0.3], [0.9, 0.99], [0.25, 0.7]] {
                let r = cam.generate_ray(film, u);
                let (o, d) = (inv.transform_point3(r.o), inv.transform_vector3(r.d));
                assert!((o.z - 0.1).abs() < 1e-5, "starts on the near plane: {o:?}");
                let at_focus = o + d * ((4.0 - o.z) / d.z);
                assert!(
                    (at_focus - focus).length() < 1e-4,
                    "{at_focus:?} vs {focus:?}"
                );
                let aperture = o - d * (o.z / d.z);
                assert!(aperture.truncate().length() <= 0.2 + 1e-5, "{aperture:?}");
                // The far end is on the far plane.
                assert!(((o + d * r.tmax).z - 100.0).abs() < 1e-2);
            }
        }
        // The lens centre reproduces the pinhole ray.
        let (a, b) = (
            cam.generate_ray(Vec2::new(7.0, 9.0), [0.5, 0.5]),
            pinhole.generate_ray(Vec2::new(7.0, 9.0), [0.5, 0.5]),
        );
        assert!((a.d - b.d).length() < 1e-5 && (a.o - b.o).length() < 1e-5);
    }
}
