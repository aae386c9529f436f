//! Mitsuba 3's `area` emitter (`src/emitters/area.cpp`) on triangle meshes and spheres.
//!
//! * Emission is one-sided: radiance leaves only on the side of the normal; a sample whose
//!   surface point faces away from the reference point (`dot(d, n) ≥ 0`) is invalid, and
//!   so is its pdf (Mitsuba's `dot(ds.d, ds.n) < 0` test in `sample_direction` and
//!   `pdf_direction`).
//! * Triangles (`mesh.cpp`): a triangle is chosen with probability ∝ area via the CDF,
//!   the re-used variate and `square_to_uniform_triangle` pick the point, the normal is
//!   the face normal `normalize(cross(p1 − p0, p2 − p0))`; solid-angle pdf
//!   `dist² / (|cos θ_light| · area)`.
//! * Spheres (`sphere.cpp`): from outside, the cone of directions subtended by the sphere
//!   is sampled uniformly (Akalin's construction, with Mitsuba's small-angle Taylor
//!   branch); from inside, a uniform point on the sphere (which always faces away from an
//!   inside point, so it is never valid for an outward-facing emitter).
//! * Cylinders (`cylinder.cpp`): a uniform point on the tube, `φ = 2π u₁`, `z = u₀ · length`,
//!   area pdf `1 / (2π r length)` converted to solid angle (`dist² / (|cos θ_light| · area)`).
//!   The normal is the world-space one the intersection reports (`cylinder.cpp`'s
//!   `sample_position` returns the object-space normal `(cos φ, sin φ, 0)` untransformed,
//!   which differs from it once `to_world` rotates the axis; ptlab uses the surface's own).

use super::distribution::{guide_table, sample_cdf_reuse, sample_cdf_reuse_guided};
use super::{AreaShape, EmitterSample};
use crate::math::{Frame, PI, Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::warp::{
    safe_sqrt, sin_cos, square_to_uniform_cone_pdf, square_to_uniform_sphere,
    square_to_uniform_triangle,
};

/// Mitsuba's `math::RayEpsilon<float>`.
const RAY_EPSILON: f32 = 89.0 * f32::EPSILON;

impl AreaShape {
    /// Builds the triangle list, the normalised area CDF (accumulated in f64, last entry
    /// exactly 1) and the total area.
    pub(super) fn build_triangles(positions: &[Vec3], indices: &[[u32; 3]]) -> AreaShape {
        let tris: Vec<[Vec3; 3]> = indices
            .iter()
            .map(|t| {
                [
                    positions[t[0] as usize],
                    positions[t[1] as usize],
                    positions[t[2] as usize],
                ]
            })
            .collect();
        let mut acc = 0.0f64;
        let running: Vec<f64> = tris
            .iter()
            .map(|t| {
                acc += triangle_area(t) as f64;
                acc
            })
            .collect();
        let mut cdf: Vec<f32> = running
            .iter()
            .map(|&c| if acc > 0.0 { (c / acc) as f32 } else { 0.0 })
            .collect();
        if acc > 0.0
            && let Some(last) = cdf.last_mut()
        {
            *last = 1.0;
        }
        let normals = tris
            .iter()
            .map(|[p0, p1, p2]| (*p1 - *p0).cross(*p2 - *p0).normalize())
            .collect();
        // Below 32 triangles a binary search is as short as the guided one.
        let guide = if cdf.len() < 32 {
            Vec::new()
        } else {
            guide_table(&cdf, cdf.len().div_ceil(4))
        };
        AreaShape::Triangles {
            tris,
            normals,
            cdf,
            guide,
            area: acc as f32,
        }
    }

    /// Total surface area.
    pub fn surface_area(&self) -> f32 {
        match self {
            AreaShape::Triangles { area, .. } => *area,
            AreaShape::Sphere { radius, .. } => 4.0 * PI * radius * radius,
            AreaShape::Cylinder { radius, length, .. } => 2.0 * PI * radius * length,
        }
    }
}

#[inline]
fn triangle_area(t: &[Vec3; 3]) -> f32 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
}

/// Direction sample towards `p_light` with normal `n_light`, or `None` when it faces away
/// or degenerates. `pdf(cos, dist²)` is the solid-angle pdf given `|cos θ_light|` and the
/// squared distance. One square root and two divisions (`1 / dist` and the pdf); the
/// weight `radiance / pdf` is taken as `radiance · (1 / pdf)`.
#[inline]
fn finish(
    p: Vec3,
    p_light: Vec3,
    n_light: Vec3,
    pdf: impl Fn(f32, f32) -> f32,
    radiance: Rgb,
) -> Option<EmitterSample> {
    let v = p_light - p;
    let dist2 = v.length_squared();
    let dist = dist2.sqrt();
    if dist.is_nan() || dist <= 0.0 {
        return None;
    }
    let d = v * (1.0 / dist);
    let cos = d.dot(n_light);
    if cos >= 0.0 {
        return None;
    }
    let pdf = pdf(-cos, dist2);
    if !(pdf > 0.0 && pdf.is_finite()) {
        return None;
    }
    Some(EmitterSample {
        d,
        dist,
        pdf,
        weight: radiance * (1.0 / pdf),
        delta: false,
    })
}

/// The sphere cone is used when the reference point is outside the slightly shrunk sphere
/// (Mitsuba's `dc_2 > (r · (1 − RayEpsilon))²`); the same test decides the pdf, so that
/// `pdf_surface` always equals the density `sample_direction` used.
#[inline]
fn sphere_outside(p: Vec3, center: Vec3, radius: f32) -> bool {
    let r_adj = radius * (1.0 - RAY_EPSILON);
    (center - p).length_squared() > r_adj * r_adj
}

#[inline]
fn sphere_cone_cos_max(p: Vec3, center: Vec3, radius: f32) -> f32 {
    let sin_theta_max = radius / (center - p).length();
    safe_sqrt(1.0 - sin_theta_max * sin_theta_max)
}

#[inline]
pub fn sample_direction(
    radiance: Rgb,
    shape: &AreaShape,
    p: Vec3,
    u: [f32; 2],
) -> Option<EmitterSample> {
    match shape {
        AreaShape::Triangles { .. } => sample_triangles(radiance, shape, p, u),
        &AreaShape::Sphere { center, radius } => {
            let dc_v = center - p;
            let dc_2 = dc_v.length_squared();
            if sphere_outside(p, center, radius) {
                let inv_dc = 1.0 / dc_2.sqrt();
                let sin_theta_max = radius * inv_dc;
                let sin_theta_max_2 = sin_theta_max * sin_theta_max;
                let inv_sin_theta_max = 1.0 / sin_theta_max;
                let cos_theta_max = safe_sqrt(1.0 - sin_theta_max_2);
                // Taylor expansion below sin²(1.5°), where the direct form cancels.
                let sin_theta_2 = if sin_theta_max_2 > 0.000_685_23 {
                    let t = (cos_theta_max - 1.0) * u[0] + 1.0;
                    1.0 - t * t
                } else {
                    sin_theta_max_2 * u[0]
                };
                let cos_theta = safe_sqrt(1.0 - sin_theta_2);
                let cos_alpha = sin_theta_2 * inv_sin_theta_max
                    + cos_theta
                        * safe_sqrt(1.0 - sin_theta_2 * inv_sin_theta_max * inv_sin_theta_max);
                let sin_alpha = safe_sqrt(1.0 - cos_alpha * cos_alpha);
                let (sin_phi, cos_phi) = sin_cos(u[1] * 2.0 * PI);
                let frame = Frame::from_normal(dc_v * -inv_dc);
                let n = frame.to_world(Vec3::new(
                    cos_phi * sin_alpha,
                    sin_phi * sin_alpha,
                    cos_alpha,
                ));
                let p_light = n * radius + center;
                let pdf = square_to_uniform_cone_pdf(sphere_cone_cos_max(p, center, radius));
                finish(p, p_light, n, |_, _| pdf, radiance)
            } else {
                let n = square_to_uniform_sphere(u);
                let p_light = n * radius + center;
                let inv_area = 1.0 / shape.surface_area();
                finish(p, p_light, n, |cos, dist2| inv_area * dist2 / cos, radiance)
            }
        }
        &AreaShape::Cylinder {
            to_world,
            radius,
            length,
            flip_normals,
        } => {
            let (p_light, n) = cylinder_point(&to_world, radius, length, flip_normals, u);
            let area = shape.surface_area();
            finish(p, p_light, n, |cos, dist2| dist2 / (cos * area), radiance)
        }
    }
}

/// [`sample_direction`] on a triangle mesh (`None` for any other shape): inlined into the
/// path loop by [`super::Emitter::sample_direction`], the common area light, while spheres
/// and cylinders stay behind the out-of-line `match`.
#[inline(always)]
pub fn sample_triangles(
    radiance: Rgb,
    shape: &AreaShape,
    p: Vec3,
    u: [f32; 2],
) -> Option<EmitterSample> {
    let AreaShape::Triangles {
        tris,
        normals,
        cdf,
        guide,
        area,
    } = shape
    else {
        return None;
    };
    if tris.is_empty() || area.is_nan() || *area <= 0.0 {
        return None;
    }
    // A guide pays off only on a long CDF; a few triangles are searched directly.
    let (i, u1) = if guide.is_empty() {
        sample_cdf_reuse(cdf, u[1])
    } else {
        sample_cdf_reuse_guided(cdf, guide, u[1])
    };
    let [p0, p1, p2] = tris[i];
    let (e0, e1) = (p1 - p0, p2 - p0);
    let b = square_to_uniform_triangle([u[0], u1]);
    let p_light = p0 + e0 * b.x + e1 * b.y;
    let area = *area;
    finish(
        p,
        p_light,
        normals[i],
        |cos, dist2| dist2 / (cos * area),
        radiance,
    )
}

/// The cylinder's point for `u` (`cylinder.cpp`'s `sample_position`: `φ = 2π u₁`,
/// `z = u₀ · length`) and its world normal, the intersection's `normalize(dp_du × dp_dv)`.
#[inline]
pub fn cylinder_point(
    to_world: &crate::math::Mat4,
    radius: f32,
    length: f32,
    flip_normals: bool,
    u: [f32; 2],
) -> (Vec3, Vec3) {
    let (sin_phi, cos_phi) = sin_cos(2.0 * PI * u[1]);
    let p = to_world.transform_point3(Vec3::new(cos_phi * radius, sin_phi * radius, u[0] * length));
    let dp_du = to_world.transform_vector3(Vec3::new(-sin_phi, cos_phi, 0.0));
    let dp_dv = to_world.transform_vector3(Vec3::Z);
    let n = dp_du.cross(dp_dv).normalize();
    (p, if flip_normals { -n } else { n })
}

pub fn pdf_surface(shape: &AreaShape, p: Vec3, n_light: Vec3, d: Vec3, dist: f32) -> f32 {
    if d.dot(n_light) >= 0.0 {
        return 0.0;
    }
    let pdf = match shape {
        AreaShape::Triangles { area, .. } => {
            if area.is_nan() || *area <= 0.0 {
                return 0.0;
            }
            dist * dist / (n_light.dot(d).abs() * area)
        }
        &AreaShape::Sphere { center, radius } => {
            if sphere_outside(p, center, radius) {
                square_to_uniform_cone_pdf(sphere_cone_cos_max(p, center, radius))
            } else {
                dist * dist / (shape.surface_area() * d.dot(n_light).abs())
            }
        }
        AreaShape::Cylinder { .. } => dist * dist / (n_light.dot(d).abs() * shape.surface_area()),
    };
    if pdf.is_finite() { pdf } else { 0.0 }
}

// ---------------------------------------------------------------- parameters

/// `area.cpp`'s parameters: `radiance` (default 1), no `to_world` of its own (the shape's
/// is used). Built by the shape it is nested in, which passes its geometry.
pub(crate) fn from_props(
    b: &mut Builder<'_>,
    p: &Props<'_>,
    shape: AreaShape,
) -> crate::Result<super::Emitter> {
    if p.has("to_world") {
        return Err(p.err(
            "found a 'to_world' transformation -- this is not allowed: the area light inherits it from its shape",
        ));
    }
    let radiance = b.color_param(p, "radiance", 1.0)?;
    Ok(super::Emitter::Area { radiance, shape })
}
