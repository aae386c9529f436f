//! Mitsuba 3 transforms (`include/mitsuba/core/transform.h`, the `<transform>` handling of
//! `src/core/xml.cpp`).
//!
//! The XML parser composes transforms in double precision (`Properties::Float` is `double`
//! in Mitsuba 3), so do we: every operation is a [`DMat4`] and each nested element
//! left-multiplies the accumulated transform (`T = op · T`, Mitsuba's
//! `ctx.transform = op * ctx.transform`). Plugins then cast to single precision, as
//! Mitsuba's `ScalarTransform4f` does; [`to_f32`] is that cast.

use glam::{DMat3, DMat4, DVec3, DVec4, Mat3, Mat4, Vec3};

/// `Transform4f::translate(v)`.
pub fn translate(v: DVec3) -> DMat4 {
    DMat4::from_translation(v)
}

/// `Transform4f::scale(v)`.
pub fn scale(v: DVec3) -> DMat4 {
    DMat4::from_scale(v)
}

/// `Transform4f::rotate(axis, angle)`: a right-handed rotation by `angle_deg` degrees about
/// the (normalised) `axis` (Rodrigues' formula, as Dr.Jit's `rotate`). `None` for a zero axis.
pub fn rotate(axis: DVec3, angle_deg: f64) -> Option<DMat4> {
    let len = axis.length();
    if len == 0.0 || !len.is_finite() {
        return None;
    }
    let a = axis / len;
    let (s, c) = angle_deg.to_radians().sin_cos();
    let m = 1.0 - c;
    // Row-major entries of the rotation matrix, written out as Mitsuba does.
    let r = [
        [
            a.x * a.x * m + c,
            a.x * a.y * m - a.z * s,
            a.x * a.z * m + a.y * s,
        ],
        [
            a.x * a.y * m + a.z * s,
            a.y * a.y * m + c,
            a.y * a.z * m - a.x * s,
        ],
        [
            a.x * a.z * m - a.y * s,
            a.y * a.z * m + a.x * s,
            a.z * a.z * m + c,
        ],
    ];
    Some(DMat4::from_cols(
        DVec4::new(r[0][0], r[1][0], r[2][0], 0.0),
        DVec4::new(r[0][1], r[1][1], r[2][1], 0.0),
        DVec4::new(r[0][2], r[1][2], r[2][2], 0.0),
        DVec4::W,
    ))
}

/// `Transform4f::look_at(origin, target, up)`: camera-to-world with columns
/// `(left, new_up, dir, origin)` where `dir = normalize(target − origin)`,
/// `left = normalize(up × dir)`, `new_up = dir × left`. A zero `up` is replaced by the first
/// vector of `coordinate_system(dir)`, as the XML parser does. `None` when the result is
/// not finite (Mitsuba: "invalid lookat transformation"), e.g. `up` parallel to the view.
pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - origin).normalize();
    let up = if up.length_squared() == 0.0 {
        coordinate_system(dir).0
    } else {
        up
    };
    let left = up.cross(dir).normalize();
    let new_up = dir.cross(left);
    let m = DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    );
    if m.is_finite() { Some(m) } else { None }
}

/// Mitsuba's `coordinate_system(n)` (Duff et al. 2017): two unit vectors completing `n` to
/// an orthonormal basis.
pub fn coordinate_system(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(n.x * n.x * a * sign + 1.0, b * sign, -n.x * sign),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// `<matrix value="…">` with 16 values in row-major order.
pub fn from_row_major_4x4(v: &[f64; 16]) -> DMat4 {
    DMat4::from_cols_array(v).transpose()
}

/// `<matrix value="…">` with 9 values (row-major 3×3): Mitsuba stores it as a 4×4 matrix
/// with the identity's last row and column.
pub fn from_row_major_3x3(v: &[f64; 9]) -> DMat4 {
    DMat4::from_mat3(DMat3::from_cols_array(v).transpose())
}

/// Single-precision copy, as the plugins see it.
pub fn to_f32(m: &DMat4) -> Mat4 {
    m.as_mat4()
}

/// Mitsuba's `Transform4f::extract()` used for `to_uv`: the 2×2 upper-left block plus the
/// x/y translation, as a 2D homogeneous 3×3 matrix (`uv' = M · (u, v, 1)`).
pub fn to_uv(m: &DMat4) -> Mat3 {
    let c = m.to_cols_array_2d(); // c[col][row]
    Mat3::from_cols(
        Vec3::new(c[0][0] as f32, c[0][1] as f32, 0.0),
        Vec3::new(c[1][0] as f32, c[1][1] as f32, 0.0),
        Vec3::new(c[3][0] as f32, c[3][1] as f32, 1.0),
    )
}

/// `Transform::has_scale()`: `M·Mᵀ` differs from the identity by more than 1e-3 in some
/// entry of the linear part (the perspective sensor refuses such `to_world`).
pub fn has_scale(m: &Mat4) -> bool {
    let l = Mat3::from_mat4(*m);
    let p = l * l.transpose();
    let id = Mat3::IDENTITY;
    (0..3).any(|c| (0..3).any(|r| (p.col(c)[r] - id.col(c)[r]).abs() > 1e-3))
}

/// Transforms a point (`Transform::transform_affine` on a point: no projective divide).
#[inline]
pub fn point(m: &Mat4, p: Vec3) -> Vec3 {
    m.transform_point3(p)
}

/// The matrix that transforms normals: the inverse transpose of the linear part, as
/// Mitsuba's `Transform` stores alongside the matrix.
pub fn normal_matrix(m: &Mat4) -> Mat3 {
    Mat3::from_mat4(*m).inverse().transpose()
}

/// Determinant of the linear part: negative transforms mirror, which flips the winding of
/// transformed triangles relative to transformed normals.
pub fn det3(m: &Mat4) -> f32 {
    Mat3::from_mat4(*m).determinant()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &DMat4, b: &DMat4) -> bool {
        a.abs_diff_eq(*b, 1e-12)
    }

    #[test]
    fn rotate_about_z_by_90_maps_x_to_y() {
        let r = rotate(DVec3::Z, 90.0).unwrap();
        let p = r.transform_point3(DVec3::X);
        assert!((p - DVec3::Y).length() < 1e-12);
        // Non-normalised axes are normalised.
        let r2 = rotate(DVec3::new(0.0, 0.0, 5.0), 90.0).unwrap();
        assert!(close(&r, &r2));
        assert!(rotate(DVec3::ZERO, 10.0).is_none());
    }

    #[test]
    fn rotate_about_x_by_minus_90_maps_y_to_minus_z() {
        // The bunny scene's floor: rotate x=1 angle=-90 turns the rectangle's +Z normal to +Y.
        let r = rotate(DVec3::X, -90.0).unwrap();
        assert!((r.transform_vector3(DVec3::Z) - DVec3::Y).length() < 1e-12);
        assert!((r.transform_vector3(DVec3::Y) + DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn look_at_columns_are_left_up_dir_origin() {
        let m = look_at(
            DVec3::new(278.0, 273.0, -800.0),
            DVec3::new(278.0, 273.0, -799.0),
            DVec3::Y,
        )
        .unwrap();
        // dir = +Z, left = up × dir = Y × Z = +X, new_up = Z × X = +Y.
        let expected = DMat4::from_cols(
            DVec4::new(1.0, 0.0, 0.0, 0.0),
            DVec4::new(0.0, 1.0, 0.0, 0.0),
            DVec4::new(0.0, 0.0, 1.0, 0.0),
            DVec4::new(278.0, 273.0, -800.0, 1.0),
        );
        assert!(close(&m, &expected), "{m}");
        // Up parallel to the view direction is invalid.
        assert!(look_at(DVec3::ZERO, DVec3::Y, DVec3::Y).is_none());
        // Zero up picks a perpendicular vector.
        let z = look_at(DVec3::ZERO, DVec3::Z, DVec3::ZERO).unwrap();
        assert!(z.is_finite());
    }

    #[test]
    fn matrices_are_row_major() {
        let m = from_row_major_4x4(&[
            1.0, 0.0, 0.0, 5.0, 0.0, 1.0, 0.0, 6.0, 0.0, 0.0, 1.0, 7.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        assert_eq!(m.transform_point3(DVec3::ZERO), DVec3::new(5.0, 6.0, 7.0));
        let m3 = from_row_major_3x3(&[0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((m3.transform_point3(DVec3::X) - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn to_uv_keeps_translation() {
        let m = translate(DVec3::new(0.5, 0.25, 9.0)) * scale(DVec3::new(2.0, 3.0, 1.0));
        let uv = to_uv(&m);
        let p = uv * Vec3::new(1.0, 1.0, 1.0);
        assert!((p - Vec3::new(2.5, 3.25, 1.0)).length() < 1e-6);
    }

    #[test]
    fn has_scale_detects_scaling_only() {
        assert!(!has_scale(&Mat4::from_rotation_y(0.3)));
        assert!(has_scale(&Mat4::from_scale(Vec3::splat(2.0))));
        let n = normal_matrix(&Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0)));
        assert!((n * Vec3::X - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-6);
    }
}
