//! The numeric domain of every scene parameter, checked as the XML parser reads the
//! property (so every plugin, including ones added later, gets the check with the
//! property's own `file:line`).
//!
//! Two rules:
//! * every number — floats, integers used as floats, RGB components, constant spectra,
//!   points, vectors and transform entries — must be finite **in single precision**, the
//!   precision ptlab (like Mitsuba's `scalar_rgb`) renders in: `1e39` parses as a double but
//!   is `inf` as an `f32`, and an infinite radiance turns every sample into NaN;
//! * the parameters listed in [`domain`] must lie in their physical domain.
//!
//! Mitsuba 3.9.1 itself checks few of these (it loads a negative roughness, an IOR of 0, a
//! negative radius or radiance without complaint); ptlab refuses them, since none renders
//! anything meaningful. Where Mitsuba *clamps* a value that is inside the domain, ptlab
//! clamps the same way, later, in the plugin:
//! * microfacet `alpha`, `alpha_u`, `alpha_v` below 1e-4 become 1e-4
//!   (`MicrofacetDistribution::configure`, `include/mitsuba/render/microfacet.h`;
//!   `bsdf::microfacet`) — Mitsuba applies the same `max` to a negative alpha, which ptlab
//!   refuses instead;
//! * `thinlens` `aperture_radius` 0 becomes 2⁻²⁴ (`thinlens.cpp`);
//! * `spot` `beam_width` above `cutoff_angle` acts as the cutoff (`spot.cpp`'s falloff
//!   curve).
//!
//! Relations between parameters (near < far clip, int_ior ≠ ext_ior for rough dielectrics,
//! the horizontal field of view after `fov_axis`) stay in the plugins.

use super::props::Class;
use std::fmt;

/// A set of admissible values. Every domain also requires the value to be finite as an
/// `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Domain {
    /// Any finite number.
    Finite,
    /// `v ≥ 0`.
    NonNegative,
    /// `v > 0`.
    Positive,
    /// `lo ≤ v ≤ hi`.
    Closed(f64, f64),
    /// `lo < v < hi`.
    Open(f64, f64),
    /// `lo < v ≤ hi`.
    LeftOpen(f64, f64),
}

impl Domain {
    pub fn contains(self, v: f64) -> bool {
        // NaN fails every comparison below, and `as f32` rounds values past f32::MAX to inf.
        if !(v as f32).is_finite() {
            return false;
        }
        match self {
            Domain::Finite => true,
            Domain::NonNegative => v >= 0.0,
            Domain::Positive => v > 0.0,
            Domain::Closed(lo, hi) => lo <= v && v <= hi,
            Domain::Open(lo, hi) => lo < v && v < hi,
            Domain::LeftOpen(lo, hi) => lo < v && v <= hi,
        }
    }
}

impl fmt::Display for Domain {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            Domain::Finite => write!(f, "a finite number"),
            Domain::NonNegative => write!(f, "a finite number ≥ 0"),
            Domain::Positive => write!(f, "a finite number > 0"),
            Domain::Closed(lo, hi) => write!(f, "a number in [{lo}, {hi}]"),
            Domain::Open(lo, hi) => write!(f, "a number in ({lo}, {hi})"),
            Domain::LeftOpen(lo, hi) => write!(f, "a number in ({lo}, {hi}]"),
        }
    }
}

/// The domain of parameter `name` of a `class` object of plugin `ty` (Mitsuba 3's parameter
/// names; `Finite` for everything not listed).
pub fn domain(class: Class, ty: &str, name: &str) -> Domain {
    use Domain::*;
    match (class, name) {
        // Shapes: a sphere's radius (Mitsuba would flip the normals of a negative one
        // rather than refuse it; ptlab refuses).
        (Class::Shape, "radius") => Positive,
        // BSDFs. Roughness: clamped to 1e-4 from below by the microfacet distribution.
        (Class::Bsdf, "alpha" | "alpha_u" | "alpha_v") => NonNegative,
        // Indices of refraction given as numbers (names of materials are strings). An IOR
        // of 0 makes η = int/ext 0 or infinite.
        (Class::Bsdf, "int_ior" | "ext_ior") => Positive,
        // Complex IOR of conductors: η = 0, k = 1 is the default perfect mirror.
        (Class::Bsdf, "eta" | "k") => NonNegative,
        // Reflectances and transmittances (the parser additionally holds an <rgb> to
        // [0, 1], as Mitsuba's `srgb` texture does; a <float> may exceed 1 there too).
        (
            Class::Bsdf,
            "reflectance"
            | "diffuse_reflectance"
            | "specular_reflectance"
            | "specular_transmittance",
        ) => NonNegative,
        (Class::Bsdf, "opacity") if ty == "mask" => Closed(0.0, 1.0),
        (Class::Texture, "color0" | "color1") => NonNegative,
        // Emitters: emitted quantities and the envmap's scale are non-negative (Mitsuba's
        // RGB variants upsample an emitter's RGB with `srgb_d65`, meaningless below 0).
        (Class::Emitter, "radiance" | "intensity" | "irradiance" | "scale") => NonNegative,
        // Spot cone angles in degrees (`spot.cpp`).
        (Class::Emitter, "cutoff_angle") => LeftOpen(0.0, 180.0),
        (Class::Emitter, "beam_width") => Closed(0.0, 180.0),
        // Sensors: the field of view in degrees along `fov_axis`, clip distances and the
        // thin lens (`perspective.cpp`, `thinlens.cpp`, `sensor.cpp`).
        (Class::Sensor, "fov") => Open(0.0, 180.0),
        (Class::Sensor, "near_clip" | "far_clip" | "focus_distance") => Positive,
        (Class::Sensor, "aperture_radius") => NonNegative,
        // Reconstruction filters: a tent's radius and a gaussian's standard deviation (the
        // plugin also bounds them by 64 pixels).
        (Class::RFilter, "radius" | "stddev") => Positive,
        _ => Finite,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Membership at and around each bound, and the single-precision finiteness rule.
    #[test]
    fn domains_hold_their_bounds() {
        assert!(Domain::NonNegative.contains(0.0));
        assert!(!Domain::NonNegative.contains(-1e-30));
        assert!(!Domain::Positive.contains(0.0));
        assert!(Domain::Positive.contains(1e-30));
        assert!(Domain::Open(0.0, 180.0).contains(179.9));
        assert!(!Domain::Open(0.0, 180.0).contains(180.0));
        assert!(Domain::LeftOpen(0.0, 180.0).contains(180.0));
        assert!(!Domain::LeftOpen(0.0, 180.0).contains(0.0));
        assert!(Domain::Closed(0.0, 1.0).contains(1.0));
        for d in [Domain::Finite, Domain::NonNegative, Domain::Positive] {
            assert!(!d.contains(f64::NAN), "{d}");
            assert!(!d.contains(f64::INFINITY), "{d}");
            // Finite as a double, infinite as a float.
            assert!(!d.contains(1e39), "{d}");
            assert!(d.contains(f32::MAX as f64), "{d}");
        }
        assert!(!Domain::Finite.contains(-1e39));
        assert_eq!(
            domain(Class::Bsdf, "roughconductor", "alpha"),
            Domain::NonNegative
        );
        assert_eq!(domain(Class::Bsdf, "diffuse", "opacity"), Domain::Finite);
        assert_eq!(domain(Class::Shape, "sphere", "center"), Domain::Finite);
    }
}
