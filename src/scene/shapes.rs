//! Mitsuba's built-in shapes as world-space triangle meshes (rectangle, cube, disk), the
//! analytic sphere's parameters, and the mesh post-processing Mitsuba applies to every mesh
//! (world transform, vertex normals).

use super::Mesh;
use super::transform;
use crate::math::{Mat3, Mat4, Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::plugins::registry::{Ctor, Registry};
use crate::scene::props::Props;

/// Segments of the disk's polygon. With the area-preserving radius of [`disk`] the polygon
/// deviates from the unit circle by at most ±5·10⁻⁵ radially.
pub const DISK_SEGMENTS: u32 = 256;

fn mesh(name: &str) -> Mesh {
    Mesh {
        name: name.to_string(),
        ..Mesh::default()
    }
}

/// Reverses the winding of every triangle (so the geometric normal flips).
fn reverse_winding(indices: &mut [[u32; 3]]) {
    for t in indices {
        t.swap(1, 2);
    }
}

/// Mitsuba's `rectangle` (`src/shapes/rectangle.cpp`): the square [−1, 1]² in the xy-plane
/// of object space, normal +Z, `uv = (x, y)·½ + ½`, mapped by `to_world`. Two triangles
/// reproduce it exactly (uv is linear in position). Mitsuba's normal is the transformed
/// normal `to_world⁻ᵀ·(0, 0, 1)`; for a mirroring `to_world` (negative determinant) that is
/// the opposite of the transformed winding's normal, so the winding is reversed there.
pub fn rectangle(to_world: &Mat4) -> Mesh {
    let mut m = mesh("rectangle");
    let local = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    for (x, y) in local {
        m.positions
            .push(transform::point(to_world, Vec3::new(x, y, 0.0)));
        m.uvs.push(Vec2::new(x * 0.5 + 0.5, y * 0.5 + 0.5));
    }
    m.indices = vec![[0, 1, 2], [0, 2, 3]];
    if transform::det3(to_world) < 0.0 {
        reverse_winding(&mut m.indices);
    }
    m
}

/// Mitsuba's `cube` (`src/shapes/cube.cpp`), which is itself a triangle mesh: [−1, 1]³,
/// 24 vertices (4 per face), 12 triangles wound outwards, per-face vertex normals and each
/// face's uv spanning [0, 1]². The tables are Mitsuba's, vertex for vertex.
pub fn cube(to_world: &Mat4) -> Mesh {
    const P: [[f32; 3]; 24] = [
        [1., -1., -1.],
        [1., -1., 1.],
        [-1., -1., 1.],
        [-1., -1., -1.],
        [1., 1., -1.],
        [-1., 1., -1.],
        [-1., 1., 1.],
        [1., 1., 1.],
        [1., -1., -1.],
        [1., 1., -1.],
        [1., 1., 1.],
        [1., -1., 1.],
        [1., -1., 1.],
        [1., 1., 1.],
        [-1., 1., 1.],
        [-1., -1., 1.],
        [-1., -1., 1.],
        [-1., 1., 1.],
        [-1., 1., -1.],
        [-1., -1., -1.],
        [1., 1., -1.],
        [1., -1., -1.],
        [-1., -1., -1.],
        [-1., 1., -1.],
    ];
    const N: [[f32; 3]; 6] = [
        [0., -1., 0.],
        [0., 1., 0.],
        [1., 0., 0.],
        [0., 0., 1.],
        [-1., 0., 0.],
        [0., 0., -1.],
    ];
    const UV: [[f32; 2]; 4] = [[0., 1.], [1., 1.], [1., 0.], [0., 0.]];
    let nm = transform::normal_matrix(to_world);
    let mut m = mesh("cube");
    for (i, p) in P.iter().enumerate() {
        m.positions.push(transform::point(to_world, Vec3::from(*p)));
        m.normals.push((nm * Vec3::from(N[i / 4])).normalize());
        m.uvs.push(Vec2::from(UV[i % 4]));
    }
    for f in 0..6u32 {
        let b = 4 * f;
        m.indices.push([b, b + 1, b + 2]);
        m.indices.push([b + 3, b, b + 2]);
    }
    m
}

/// Mitsuba's `disk` (`src/shapes/disk.cpp`): the unit disk in the xy-plane, normal +Z,
/// `uv = (r, φ/2π)`. Mitsuba intersects it analytically; here it is a fan of
/// [`DISK_SEGMENTS`] triangles whose rim radius `R = √(2π / (N·sin(2π/N)))` makes the
/// polygon's area exactly π (a circumscribed/inscribed compromise: area, hence emitted
/// power and sampling density, match Mitsuba; the outline is within ±5·10⁻⁵ of the circle).
/// Each segment has its own centre vertex (uv `(0, φ_mid/2π)`) and the seam duplicates the
/// rim vertex at φ = 2π (v = 1), so uv interpolates without wrapping. Winding is reversed for
/// mirroring transforms, as for [`rectangle`].
pub fn disk(to_world: &Mat4) -> Mesh {
    let n = DISK_SEGMENTS;
    let nf = n as f64;
    let step = std::f64::consts::TAU / nf;
    let r = (std::f64::consts::TAU / (nf * step.sin())).sqrt();
    let mut m = mesh("disk");
    // Rim vertices 0..=n, then centre vertices n+1..=2n.
    for i in 0..=n {
        let phi = step * i as f64;
        let p = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, 0.0);
        m.positions.push(transform::point(to_world, p));
        m.uvs.push(Vec2::new(1.0, i as f32 / n as f32));
    }
    let centre = transform::point(to_world, Vec3::ZERO);
    for i in 0..n {
        m.positions.push(centre);
        m.uvs.push(Vec2::new(0.0, (i as f32 + 0.5) / n as f32));
        m.indices.push([n + 1 + i, i, i + 1]);
    }
    if transform::det3(to_world) < 0.0 {
        reverse_winding(&mut m.indices);
    }
    m
}

/// Mitsuba's `sphere` (`src/shapes/sphere.cpp`) reduced to centre, radius and orientation:
/// `T = to_world · translate(center) · scale(radius)`, `radius = |T·(1,0,0)|`, `center = T·0`,
/// `rotation` = the linear part of `T` / radius (orthogonal; a reflection when `T` mirrors:
/// Mitsuba's object-space uv is `T⁻¹·p` with the mirror, checked against Mitsuba 3.9.1 in
/// the tests); a mirroring transform flips the normals (Mitsuba: `S[0][0] <= 0`). Mitsuba only warns
/// about non-uniform scale or shear and then renders a sphere of the x-axis radius; ptlab
/// refuses such transforms (`Err` with the reason) rather than guess.
pub fn sphere(
    to_world: &Mat4,
    center: Vec3,
    radius: f32,
) -> Result<(Vec3, f32, Mat3, bool), String> {
    let t = *to_world * Mat4::from_translation(center) * Mat4::from_scale(Vec3::splat(radius));
    let c = t.transform_point3(Vec3::ZERO);
    let ax = t.transform_vector3(Vec3::X);
    let ay = t.transform_vector3(Vec3::Y);
    let az = t.transform_vector3(Vec3::Z);
    let r = ax.length();
    let tol = 1e-4 * r.max(f32::MIN_POSITIVE);
    let uniform = (ay.length() - r).abs() <= tol && (az.length() - r).abs() <= tol;
    let orthogonal =
        ax.dot(ay).abs() <= tol * r && ax.dot(az).abs() <= tol * r && ay.dot(az).abs() <= tol * r;
    if !(r > 0.0 && r.is_finite() && c.is_finite()) {
        return Err(format!("degenerate sphere (radius {r})"));
    }
    if !uniform || !orthogonal {
        return Err(
            "to_world contains non-uniform scaling or shear, which a sphere cannot represent"
                .into(),
        );
    }
    let flip = transform::det3(&t) < 0.0;
    let rotation = Mat3::from_cols(ax / r, ay / r, az / r);
    Ok((c, r, rotation, flip))
}

/// Applies `to_world` to a mesh read in object space and settles its normals as Mitsuba's
/// mesh loaders do (`src/shapes/obj.cpp`, `ply.cpp`): positions are transformed as points,
/// file normals with the inverse transpose and renormalised; with `face_normals` all vertex
/// normals are dropped (the geometric normal shades); without file normals, smooth normals
/// are computed from the world-space positions ([`vertex_normals`]). Fails on non-finite
/// transformed data, as Mitsuba does.
pub fn finish_mesh(mesh: &mut Mesh, to_world: &Mat4, face_normals: bool) -> Result<(), String> {
    for (i, p) in mesh.positions.iter_mut().enumerate() {
        let file = *p;
        *p = transform::point(to_world, file);
        if !p.is_finite() {
            return Err(format!(
                "mesh contains invalid (non-finite) vertex positions: vertex {i} is {file} \
                 ({} after to_world); expected finite coordinates",
                *p
            ));
        }
    }
    if let Some(i) = mesh.uvs.iter().position(|uv| !uv.is_finite()) {
        return Err(format!(
            "mesh contains invalid (non-finite) texture coordinates: vertex {i} has uv {}; \
             expected finite values",
            mesh.uvs[i]
        ));
    }
    // Some degenerate triangles are harmless (they are never hit); a mesh made only of
    // them is a broken file, and as an emitter it would have zero area.
    if !mesh.indices.is_empty()
        && mesh.indices.iter().all(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            (b - a).cross(c - a).length_squared() <= 0.0
        })
    {
        return Err(format!(
            "all {} triangles are degenerate (zero area); expected a mesh with surface",
            mesh.indices.len()
        ));
    }
    if face_normals {
        mesh.normals.clear();
    } else if mesh.normals.is_empty() {
        mesh.normals = vertex_normals(&mesh.positions, &mesh.indices);
    } else {
        let nm = transform::normal_matrix(to_world);
        for n in &mut mesh.normals {
            *n = (nm * *n).normalize();
            if !n.is_finite() {
                return Err("mesh contains invalid (zero or non-finite) vertex normals".into());
            }
        }
    }
    Ok(())
}

/// Mitsuba's `Mesh::recompute_vertex_normals` (`src/render/mesh.cpp`): each face's unit
/// normal is added to its three vertices weighted by the face's interior angle at that
/// vertex (Thürmer & Wüthrich 1998, "Computing Vertex Normals from Polygonal Facets"), then
/// normalised. Degenerate faces contribute nothing; a vertex left with a zero sum gets
/// Mitsuba's placeholder (1, 0, 0).
pub fn vertex_normals(positions: &[Vec3], indices: &[[u32; 3]]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in indices {
        let v = [
            positions[t[0] as usize],
            positions[t[1] as usize],
            positions[t[2] as usize],
        ];
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let len2 = n.length_squared();
        if len2.is_nan() || len2 <= 0.0 {
            continue;
        }
        let n = n / len2.sqrt();
        for j in 0..3 {
            let d0 = (v[(j + 1) % 3] - v[j]).normalize();
            let d1 = (v[(j + 2) % 3] - v[j]).normalize();
            let angle = unit_angle(d0, d1);
            if angle.is_finite() {
                acc[t[j] as usize] += n * angle;
            }
        }
    }
    acc.into_iter()
        .map(|n| {
            let l = n.length();
            if l != 0.0 && l.is_finite() {
                n / l
            } else {
                Vec3::X
            }
        })
        .collect()
}

/// Angle between two unit vectors, accurate near 0 and π (Mitsuba's `unit_angle`:
/// `2·asin(½·|b − sign(a·b)·a|)`, mirrored for obtuse angles).
fn unit_angle(a: Vec3, b: Vec3) -> f32 {
    let dot = a.dot(b);
    let a_signed = if dot >= 0.0 { a } else { -a };
    let temp = 2.0 * (0.5 * (b - a_signed).length()).min(1.0).asin();
    if dot >= 0.0 {
        temp
    } else {
        std::f32::consts::PI - temp
    }
}

/// Total area of a triangle mesh.
pub fn area(positions: &[Vec3], indices: &[[u32; 3]]) -> f64 {
    indices
        .iter()
        .map(|t| {
            let a = positions[t[0] as usize].as_dvec3();
            let b = positions[t[1] as usize].as_dvec3();
            let c = positions[t[2] as usize].as_dvec3();
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

/// Mitsuba's `cylinder` (`src/shapes/cylinder.cpp`): `to_world · translate(p0) ·
/// to_frame(Frame(normalize(p1 − p0))) · scale(radius, radius, |p1 − p0|)`, then split as
/// its `update()` does into a rigid transform (rotation and translation) and the radius
/// (the scale of local x and y) and length (of local z). Returns (rigid `to_world`,
/// radius, length). Mitsuba only warns about shear or unequal x/y scales, which a cylinder
/// cannot represent; ptlab refuses them.
pub fn cylinder(
    to_world: &Mat4,
    p0: Vec3,
    p1: Vec3,
    radius: f32,
) -> Result<(Mat4, f32, f32), String> {
    let d = p1 - p0;
    let len = d.length();
    if !(len > 0.0 && len.is_finite()) {
        return Err(format!(
            "p0 = {p0} and p1 = {p1} must be distinct finite points"
        ));
    }
    if !(radius > 0.0 && radius.is_finite()) {
        return Err(format!("radius = {radius} must be positive"));
    }
    let f = crate::math::Frame::from_normal(d / len);
    let frame = Mat4::from_cols(
        f.s.extend(0.0),
        f.t.extend(0.0),
        f.n.extend(0.0),
        glam::Vec4::W,
    );
    let t = *to_world
        * Mat4::from_translation(p0)
        * frame
        * Mat4::from_scale(Vec3::new(radius, radius, len));
    let (ax, ay, az) = (
        t.transform_vector3(Vec3::X),
        t.transform_vector3(Vec3::Y),
        t.transform_vector3(Vec3::Z),
    );
    let (r, ry, l) = (ax.length(), ay.length(), az.length());
    let origin = t.transform_point3(Vec3::ZERO);
    if !(r > 0.0 && r.is_finite() && l > 0.0 && l.is_finite() && origin.is_finite()) {
        return Err(format!("degenerate cylinder (radius {r}, length {l})"));
    }
    let tol = 1e-4;
    let orthogonal = ax.dot(ay).abs() <= tol * r * ry
        && ax.dot(az).abs() <= tol * r * l
        && ay.dot(az).abs() <= tol * ry * l;
    if (ry - r).abs() > tol * r || !orthogonal {
        return Err(
            "to_world contains shear or non-uniform scaling across the axis, which a cylinder \
             cannot represent"
                .into(),
        );
    }
    let rigid = Mat4::from_cols(
        (ax / r).extend(0.0),
        (ay / ry).extend(0.0),
        (az / l).extend(0.0),
        origin.extend(1.0),
    );
    Ok((rigid, r, l))
}

// ---------------------------------------------------------------- parameters

/// What a shape plugin's own parameters describe; the graph walk adds what Mitsuba's
/// `Shape`/`Mesh` base classes read for every shape (`to_world`, `flip_normals`, the
/// nested BSDF and area emitter) and reads a file plugin's `filename`.
pub(crate) enum Geometry {
    /// `obj` or `ply`.
    File {
        obj: bool,
        face_normals: bool,
        flip_tex: bool,
    },
    Serialized {
        face_normals: bool,
        shape_index: u32,
    },
    Rectangle,
    Disk,
    Cube {
        face_normals: bool,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
    Cylinder {
        p0: Vec3,
        p1: Vec3,
        radius: f32,
    },
}

/// Mitsuba's shape plugins by name, each constructor beside its implementation (the
/// order of the unsupported-plugin error's list; `shapegroup` and `instance` are the
/// graph walk's own).
pub(crate) static PLUGINS: Registry<Ctor<Geometry>> = Registry {
    kind: "shape",
    plugins: &[
        ("obj", super::obj::from_props),
        ("ply", super::ply::from_props),
        ("serialized", super::serialized::from_props),
        ("rectangle", rectangle_from_props),
        ("cube", cube_from_props),
        ("disk", disk_from_props),
        ("sphere", sphere_from_props),
        ("cylinder", cylinder_from_props),
    ],
    first: &[],
    also: &["shapegroup", "instance"],
};

/// `rectangle.cpp`: no parameters of its own.
fn rectangle_from_props(_: &mut Builder<'_>, _: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::Rectangle)
}

/// `disk.cpp`: no parameters of its own.
fn disk_from_props(_: &mut Builder<'_>, _: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::Disk)
}

/// `cube.cpp`: `face_normals` false.
fn cube_from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::Cube {
        face_normals: p.bool_or("face_normals", false)?,
    })
}

/// `sphere.cpp`: `center` (0, 0, 0), `radius` 1.
fn sphere_from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::Sphere {
        center: p.point("center")?.unwrap_or_default().as_vec3(),
        radius: p.float_or("radius", 1.0)? as f32,
    })
}

/// `cylinder.cpp`: `p0` (0, 0, 0), `p1` (0, 0, 1), `radius` 1.
fn cylinder_from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::Cylinder {
        p0: p.point("p0")?.unwrap_or_default().as_vec3(),
        p1: p.point("p1")?.map_or(Vec3::Z, |v| v.as_vec3()),
        radius: p.float_or("radius", 1.0)? as f32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geo_normal(m: &Mesh, t: usize) -> Vec3 {
        let [a, b, c] = m.indices[t].map(|i| m.positions[i as usize]);
        (b - a).cross(c - a).normalize()
    }

    #[test]
    fn rectangle_is_two_triangles_facing_z_with_mitsuba_uv() {
        let m = rectangle(&Mat4::IDENTITY);
        assert_eq!(m.indices.len(), 2);
        assert!((area(&m.positions, &m.indices) - 4.0).abs() < 1e-9);
        for t in 0..2 {
            assert!((geo_normal(&m, t) - Vec3::Z).length() < 1e-6);
        }
        assert_eq!(m.uvs[0], Vec2::new(0.0, 0.0));
        assert_eq!(m.uvs[2], Vec2::new(1.0, 1.0));
        assert!(m.normals.is_empty());
        // A mirror keeps Mitsuba's transformed normal (−Z for scale z=−1).
        let mirrored = rectangle(&Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)));
        assert!((geo_normal(&mirrored, 0) + Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn cube_normals_point_outwards() {
        let m = cube(&Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0)));
        assert_eq!(m.indices.len(), 12);
        assert_eq!(m.positions.len(), 24);
        assert!((area(&m.positions, &m.indices) - (4.0 * 8.0 + 2.0 * 4.0)).abs() < 1e-4);
        for t in 0..12 {
            let g = geo_normal(&m, t);
            let centroid = m.indices[t]
                .iter()
                .map(|&i| m.positions[i as usize])
                .sum::<Vec3>()
                / 3.0;
            assert!(g.dot(centroid) > 0.0, "triangle {t} faces inwards");
            let n = m.normals[m.indices[t][0] as usize];
            assert!((n - g).length() < 1e-6, "vertex normal differs from face");
        }
    }

    #[test]
    fn disk_area_is_pi_and_faces_z() {
        let m = disk(&Mat4::IDENTITY);
        assert_eq!(m.indices.len(), DISK_SEGMENTS as usize);
        let a = area(&m.positions, &m.indices);
        assert!((a - std::f64::consts::PI).abs() < 1e-5, "area {a}");
        for t in 0..m.indices.len() {
            assert!(geo_normal(&m, t).z > 0.999);
        }
        let rim_max = m.positions.iter().map(|p| p.length()).fold(0.0, f32::max);
        assert!((rim_max - 1.0).abs() < 1e-4);
        let scaled = disk(&Mat4::from_scale(Vec3::new(2.0, 3.0, 1.0)));
        let a = area(&scaled.positions, &scaled.indices);
        assert!((a - 6.0 * std::f64::consts::PI).abs() < 1e-4);
    }

    #[test]
    fn sphere_from_to_world() {
        let tw =
            Mat4::from_translation(Vec3::new(1.0, 0.0, 0.0)) * Mat4::from_scale(Vec3::splat(2.0));
        let (c, r, rot, flip) = sphere(&tw, Vec3::ZERO, 1.0).unwrap();
        assert!((c - Vec3::X).length() < 1e-6 && (r - 2.0).abs() < 1e-6 && !flip);
        assert!(rot.abs_diff_eq(Mat3::IDENTITY, 1e-6));
        let (c, r, _, _) = sphere(&tw, Vec3::new(0.0, 1.0, 0.0), 0.5).unwrap();
        assert!((c - Vec3::new(1.0, 2.0, 0.0)).length() < 1e-6 && (r - 1.0).abs() < 1e-6);
        assert!(sphere(&Mat4::from_scale(Vec3::new(1.0, 2.0, 1.0)), Vec3::ZERO, 1.0).is_err());
        let (_, _, rot, flip) =
            sphere(&Mat4::from_scale(Vec3::splat(-1.0)), Vec3::ZERO, 1.0).unwrap();
        assert!(flip && rot.abs_diff_eq(-Mat3::IDENTITY, 1e-6));
    }

    #[test]
    fn vertex_normals_are_angle_weighted() {
        // Vertex 0 is shared by two perpendicular faces, with a 90° angle in each: equal
        // weights, so its normal bisects the two face normals.
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        // Face in the xy-plane (normal +Z) and face in the xz-plane wound to face +Y.
        let idx = vec![[0, 1, 2], [0, 3, 1]];
        let n = vertex_normals(&p, &idx);
        let expected = (Vec3::Z + Vec3::Y).normalize();
        assert!((n[0] - expected).length() < 1e-6, "{:?}", n[0]);
        // Vertex 2 only touches the first face.
        assert!((n[2] - Vec3::Z).length() < 1e-6);
        // Unreferenced vertices get Mitsuba's placeholder.
        let n = vertex_normals(&[Vec3::ZERO; 3], &[]);
        assert_eq!(n[0], Vec3::X);
    }

    #[test]
    fn finish_mesh_transforms_normals_with_inverse_transpose() {
        let mut m = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::new(1.0, 1.0, 0.0).normalize(); 3],
            indices: vec![[0, 1, 2]],
            ..Mesh::default()
        };
        finish_mesh(&mut m, &Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0)), false).unwrap();
        assert_eq!(m.positions[1], Vec3::new(2.0, 0.0, 0.0));
        let expected = Vec3::new(0.5, 1.0, 0.0).normalize();
        assert!((m.normals[0] - expected).length() < 1e-6);
        finish_mesh(&mut m, &Mat4::IDENTITY, true).unwrap();
        assert!(m.normals.is_empty());
    }
}
