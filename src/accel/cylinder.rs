//! Analytic cylinder intersection (Mitsuba's `cylinder` shape, `src/shapes/cylinder.cpp`):
//! the open tube of radius `r` around the object-space segment z ∈ [0, length], without
//! end caps.

use crate::math::{Mat4, Vec3};

#[derive(Clone, Copy, Debug)]
pub struct CylinderGeom {
    /// World → object (rigid: `cylinder.cpp` removes the scale into `radius` and `length`).
    pub to_object: Mat4,
    pub radius: f32,
    pub length: f32,
}

impl CylinderGeom {
    /// World-space bounds: the smallest box around the two end circles (`cylinder.cpp`'s
    /// `bbox()`), with `to_world` the inverse of `to_object`.
    pub fn bounds(&self) -> [Vec3; 2] {
        let to_world = self.to_object.inverse();
        let x1 = to_world.transform_vector3(Vec3::new(self.radius, 0.0, 0.0));
        let x2 = to_world.transform_vector3(Vec3::new(0.0, self.radius, 0.0));
        let x = (x1 * x1 + x2 * x2).powf(0.5);
        let p0 = to_world.transform_point3(Vec3::ZERO);
        let p1 = to_world.transform_point3(Vec3::new(0.0, 0.0, self.length));
        [(p0 - x).min(p1 - x), (p0 + x).max(p1 + x)]
    }

    /// Nearest hit in `(0, tmax)` as `cylinder.cpp`'s `ray_intersect_preliminary` (in f64,
    /// as its scalar variants): the quadratic in the object-space xy plane; the near root
    /// if it lies within the tube's z range and in front of the origin, else the far root
    /// if it does and lies before `tmax`. A segment entirely inside the infinite tube
    /// (`near < 0` and `far > tmax`) misses, as there.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<f32> {
        let m = self.to_object.as_dmat4();
        let o = m.transform_point3(o.as_dvec3());
        let d = m.transform_vector3(d.as_dvec3());
        let (r, len, maxt) = (self.radius as f64, self.length as f64, tmax as f64);
        let a = d.x * d.x + d.y * d.y;
        let b = 2.0 * (d.x * o.x + d.y * o.y);
        let c = o.x * o.x + o.y * o.y - r * r;
        let (near, far) = crate::math::solve_quadratic(a, b, c)?;
        // `!(near <= maxt && far >= 0)`, NaN-aware as in Mitsuba.
        if !(near <= maxt && far >= 0.0) || (near < 0.0 && far > maxt) {
            return None;
        }
        let z_near = o.z + d.z * near;
        let z_far = o.z + d.z * far;
        let near_ok = z_near >= 0.0 && z_near <= len && near >= 0.0;
        let far_ok = z_far >= 0.0 && z_far <= len && far <= maxt;
        let t = if near_ok {
            near
        } else if far_ok {
            far
        } else {
            return None;
        };
        // ptlab's rays are open at both ends.
        (t > 0.0 && t < maxt).then_some(t as f32)
    }
}
