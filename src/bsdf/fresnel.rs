//! Fresnel equations exactly as Mitsuba 3's `include/mitsuba/render/fresnel.h`: the
//! unpolarised dielectric `fresnel` (with the refracted cosine and the two relative IORs it
//! returns), `fresnel_conductor` ("modified from *Optics* by K. D. Moeller, 1988"), and the
//! local-frame `reflect`/`refract` helpers the smooth dielectrics use.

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

/// Mitsuba's `fresnel(cos_theta_i, eta)` for a dielectric interface with relative IOR
/// `eta` (interior over exterior; the normal points to the exterior). Returns
/// `(F, cos_theta_t, eta_it, eta_ti)`: the unpolarised reflectance, the signed cosine of the
/// refracted direction (opposite side to `cos_theta_i`; 0 under total internal reflection,
/// where `F = 1`), the relative IOR in the direction of travel and its reciprocal (the
/// factor on the tangential components of the refracted direction).
///
/// `cos_theta_i < 0` means light arrives from inside, so the roles of the two media swap.
/// Index-matched interfaces (`eta == 1`) reflect nothing and grazing incidence reflects
/// everything, as Mitsuba special-cases them.
#[inline]
pub fn fresnel_dielectric(cos_theta_i: f32, eta: f32) -> (f32, f32, f32, f32) {
    let outside = cos_theta_i >= 0.0;
    let rcp_eta = 1.0 / eta;
    let (eta_it, eta_ti) = if outside {
        (eta, rcp_eta)
    } else {
        (rcp_eta, eta)
    };
    // Snell's law: cos²θt = 1 − (1 − cos²θi) · η_ti² (Mitsuba's nested fnmadd).
    let cos_theta_t_sqr =
        (-((-cos_theta_i).mul_add(cos_theta_i, 1.0))).mul_add(eta_ti * eta_ti, 1.0);
    let cos_theta_i_abs = cos_theta_i.abs();
    let cos_theta_t_abs = safe_sqrt(cos_theta_t_sqr);
    let index_matched = eta == 1.0;
    let special_case = index_matched || cos_theta_i_abs == 0.0;
    // Amplitudes of the reflected s- and p-polarised waves.
    let a_s = (-eta_it).mul_add(cos_theta_t_abs, cos_theta_i_abs)
        / eta_it.mul_add(cos_theta_t_abs, cos_theta_i_abs);
    let a_p = (-eta_it).mul_add(cos_theta_i_abs, cos_theta_t_abs)
        / eta_it.mul_add(cos_theta_i_abs, cos_theta_t_abs);
    let r = if special_case {
        if index_matched { 0.0 } else { 1.0 }
    } else {
        0.5 * (a_s * a_s + a_p * a_p)
    };
    // Mitsuba's `mulsign_neg(cos_theta_t_abs, cos_theta_i)`: the opposite sign of θi.
    let cos_theta_t = -cos_theta_t_abs.copysign(cos_theta_i);
    (r, cos_theta_t, eta_it, eta_ti)
}

/// Mitsuba's `fresnel_diffuse_reflectance(eta)` ("Fdr"): the fraction of uniformly diffuse
/// illumination a dielectric boundary with relative IOR `eta` reflects. Mitsuba's fast
/// fits: Egan and Hilgeman (1973) for `eta < 1`, d'Eon and Irving (2011) otherwise.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    if eta < 1.0 {
        -1.4399 * (eta * eta) + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let inv = 1.0 / eta;
        let inv2 = inv * inv;
        let inv3 = inv2 * inv;
        let inv4 = inv3 * inv;
        let inv5 = inv4 * inv;
        0.919317 - 3.4793 * inv + 6.75335 * inv2 - 7.80989 * inv3 + 4.98554 * inv4 - 1.36881 * inv5
    }
}

/// Mirror reflection in the local frame (Mitsuba's `reflect(wi)`).
#[inline]
pub fn reflect_local(wi: Vec3) -> Vec3 {
    Vec3::new(-wi.x, -wi.y, wi.z)
}

/// Refraction in the local frame (Mitsuba's `refract(wi, cos_theta_t, eta_ti)`), with
/// `cos_theta_t` and `eta_ti` from [`fresnel_dielectric`].
#[inline]
pub fn refract_local(wi: Vec3, cos_theta_t: f32, eta_ti: f32) -> Vec3 {
    Vec3::new(-eta_ti * wi.x, -eta_ti * wi.y, cos_theta_t)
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

    /// The dielectric `fresnel` at 60° with η = 1.5 is the same hand value as above
    /// (0.0891867), with cos θt = 0.8164966 on the far side; from inside the roles swap
    /// (η_it = 1/1.5) and beyond the critical angle (sin θc = 1/1.5) it reflects totally.
    #[test]
    fn dielectric_hand_values_and_total_internal_reflection() {
        let (r, ct, eta_it, eta_ti) = fresnel_dielectric(0.5, 1.5);
        assert!((r - 0.089_186_7).abs() < 2e-6, "{r}");
        assert!((ct + 0.816_496_6).abs() < 1e-6, "{ct}");
        assert_eq!((eta_it, eta_ti), (1.5, 1.0 / 1.5));
        // Inside, at the refracted angle: reciprocity of the Fresnel reflectance.
        let (r2, ct2, eta_it2, eta_ti2) = fresnel_dielectric(-0.816_496_6, 1.5);
        assert!((r2 - r).abs() < 1e-5, "{r2}");
        assert!((ct2 - 0.5).abs() < 1e-5, "{ct2}");
        assert_eq!((eta_it2, eta_ti2), (1.0 / 1.5, 1.5));
        // Total internal reflection: cos θi = 0.6 from inside, sin θi = 0.8 > 1/1.5.
        let (r3, ct3, _, _) = fresnel_dielectric(-0.6, 1.5);
        assert_eq!((r3, ct3), (1.0, 0.0));
        assert_eq!(fresnel_dielectric(0.3, 1.0).0, 0.0);
        assert_eq!(fresnel_dielectric(0.0, 1.5).0, 1.0);
    }

    /// Mitsuba 3.9.1 prints `fdr_int = 0.590479, fdr_ext = 0.090239` for the default
    /// `plastic` (η = 1.49 / 1.000277 = 1.48959); `fdr_int` is Fdr(1/η).
    #[test]
    fn diffuse_reflectance_matches_mitsuba_plastic() {
        let eta = 1.49f32 / 1.000_277;
        assert!((fresnel_diffuse_reflectance(1.0 / eta) - 0.590_479).abs() < 2e-6);
        assert!((fresnel_diffuse_reflectance(eta) - 0.090_239).abs() < 2e-6);
    }

    /// `eta = 0` (Mitsuba's default `roughconductor`, eta 0 / k 1) is a perfect mirror.
    #[test]
    fn zero_eta_is_a_perfect_mirror() {
        for c in [1.0, 0.7, 0.3, 0.01] {
            assert_eq!(fresnel_conductor_1(c, 0.0, 1.0), 1.0);
        }
    }
}
