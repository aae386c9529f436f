//! Analytic sphere intersection (Mitsuba's `sphere` shape).

use crate::math::Vec3;

#[derive(Clone, Copy, Debug)]
pub struct SphereGeom {
    pub center: Vec3,
    pub radius: f32,
}

impl SphereGeom {
    /// Nearest root in `(0, tmax)`, solved in f64 relative to the centre (as Mitsuba's
    /// `sphere.cpp` does in double precision for scalar variants) so that small spheres far
    /// from the origin stay watertight.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<f32> {
        let oc = (o - self.center).as_dvec3();
        let d = d.as_dvec3();
        let a = d.length_squared();
        let b = 2.0 * oc.dot(d);
        let c = oc.length_squared() - (self.radius as f64) * (self.radius as f64);
        let (t0, t1) = crate::math::solve_quadratic(a, b, c)?;
        let tmax = tmax as f64;
        if t0 > 0.0 && t0 < tmax {
            Some(t0 as f32)
        } else if t1 > 0.0 && t1 < tmax {
            Some(t1 as f32)
        } else {
            None
        }
    }
}
