//! Fresnel reflectance of conductors, exactly as Mitsuba 3's `fresnel_conductor`
//! (`include/mitsuba/render/fresnel.h`, "modified from *Optics* by K. D. Moeller, 1988").

use crate::math::{Rgb, Vec3};
use crate::warp::safe_sqrt;

/// Unpolarised reflectance at a conductor with complex relative IOR `eta_r + i·eta_i`,
/// for `cos_theta_i > 0` (light arriving from outside the conductor, as Mitsuba assumes).
#[inline]
pub fn fresnel_conductor_1(cos_theta_i: f32, eta_r: f32, eta_i: f32) -> f32 {
    let cos_theta_i_2 = cos_theta_i * cos_theta_i;
    let sin_theta_i_2 = 1.0 - cos_theta_i_2;
    let sin_theta_i_4 = sin_theta_i_2 * sin_theta_i_2;

    let temp_1 = eta_r * eta_r - eta_i * eta_i - sin_theta_i_2;
    let a_2_pb_2 = safe_sqrt(temp_1 * temp_1 + 4.0 * eta_i * eta_i * eta_r * eta_r);
    let a = safe_sqrt(0.5 * (a_2_pb_2 + temp_1));

    let term_1 = a_2_pb_2 + cos_theta_i_2;
    let term_2 = 2.0 * cos_theta_i * a;
    let r_s = (term_1 - term_2) / (term_1 + term_2);

    let term_3 = a_2_pb_2 * cos_theta_i_2 + sin_theta_i_4;
    let term_4 = term_2 * sin_theta_i_2;
    let r_p = r_s * (term_3 - term_4) / (term_3 + term_4);

    0.5 * (r_s + r_p)
}

/// [`fresnel_conductor_1`] per RGB channel (Mitsuba's `*_rgb` variants evaluate the
/// formula on each channel of `eta` and `k`).
#[inline]
pub fn fresnel_conductor(cos_theta_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    Vec3::new(
        fresnel_conductor_1(cos_theta_i, eta.x, k.x),
        fresnel_conductor_1(cos_theta_i, eta.y, k.y),
        fresnel_conductor_1(cos_theta_i, eta.z, k.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Normal incidence reduces to `((n−1)² + k²) / ((n+1)² + k²)`; for gold-ish
    /// `n = 0.143, k = 3.983` (the bunny scene's red channel) that is
    /// `(0.734449 + 15.864289) / (1.306449 + 15.864289) = 0.966688…`.
    #[test]
    fn normal_incidence_matches_hand_value() {
        let f = fresnel_conductor_1(1.0, 0.143, 3.983);
        let expected =
            (0.857f64.powi(2) + 3.983f64.powi(2)) / (1.143f64.powi(2) + 3.983f64.powi(2));
        assert!((f as f64 - expected).abs() < 1e-6, "{f} vs {expected}");
    }

    /// At 60° with `n = 1.5, k = 0` the conductor formula must reduce to the dielectric
    /// Fresnel equations: cos θt = √(1 − sin²θ/n²) = 0.8164966,
    /// r_s = ((0.5 − 1.2247449)/(0.5 + 1.2247449))² = 0.1765715,
    /// r_p = ((0.75 − 0.8164966)/(0.75 + 0.8164966))² = 0.0018019 → F = 0.0891867.
    #[test]
    fn real_ior_reduces_to_dielectric_hand_value() {
        let f = fresnel_conductor_1(0.5, 1.5, 0.0);
        assert!((f - 0.089_186_7).abs() < 2e-6, "{f}");
    }

    /// `eta = 0` (Mitsuba's default `roughconductor`, eta 0 / k 1) is a perfect mirror.
    #[test]
    fn zero_eta_is_a_perfect_mirror() {
        for c in [1.0, 0.7, 0.3, 0.01] {
            assert_eq!(fresnel_conductor_1(c, 0.0, 1.0), 1.0);
        }
    }
}
