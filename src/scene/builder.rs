//! Programmatic scenes for tests, benchmarks and experiments: the few constructors a
//! hand-built [`SceneDesc`] needs (Mitsuba-convention look-at, diffuse BSDFs, quads,
//! spheres), so callers do not each grow their own copy.

use super::{Camera, FilmDesc, Filter, IntegratorDesc, Mesh, SceneDesc, Sphere};
use crate::bsdf::Bsdf;
use crate::emitter::Emitter;
use crate::math::{Mat4, Vec3};
use crate::texture::Texture;

/// Mitsuba's look-at transform (`left = up × dir`, columns left, up', dir, origin).
pub fn look_at(origin: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let dir = (target - origin).normalize();
    let left = up.cross(dir).normalize();
    let new_up = dir.cross(left);
    Mat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    )
}

pub fn empty_scene(width: u32, height: u32, cam: Mat4, fov_x: f32, max_depth: i32) -> SceneDesc {
    SceneDesc {
        source: None,
        content_hash: 0,
        camera: Camera {
            to_world: cam,
            fov_x_deg: fov_x,
            near_clip: 1e-3,
            far_clip: 1e4,
            width,
            height,
            lens: None,
            orthographic: false,
            fov_spec: None,
        },
        film: FilmDesc {
            width,
            height,
            filter: Filter::Box,
        },
        integrator: IntegratorDesc {
            kind: Default::default(),
            max_depth,
            rr_depth: 5,
            hide_emitters: false,
            disable_mis: false,
            aov: None,
        },
        spp: 16,
        sampler: "independent".into(),
        sampler_params: Default::default(),
        warnings: Vec::new(),
        meshes: Vec::new(),
        spheres: Vec::new(),
        cylinders: Vec::new(),
        attribute_names: Vec::new(),
        bsdfs: Vec::new(),
        emitters: Vec::new(),
    }
}

pub fn diffuse(desc: &mut SceneDesc, rgb: Vec3) -> u32 {
    desc.bsdfs.push(Bsdf::Diffuse {
        reflectance: Texture::Constant(rgb),
    });
    desc.bsdfs.len() as u32 - 1
}

pub fn emitter(desc: &mut SceneDesc, e: Emitter) -> u32 {
    desc.emitters.push(e);
    desc.emitters.len() as u32 - 1
}

/// An axis-aligned quad in the plane y = `y`, facing +Y, `[x0,x1]×[z0,z1]`.
pub fn quad_y(y: f32, x0: f32, x1: f32, z0: f32, z1: f32, bsdf: u32, up: bool) -> Mesh {
    let p = vec![
        Vec3::new(x0, y, z0),
        Vec3::new(x1, y, z0),
        Vec3::new(x1, y, z1),
        Vec3::new(x0, y, z1),
    ];
    // (p1−p0) × (p2−p0) = +x × +z = −y, so reverse for an upward normal.
    let indices = if up {
        vec![[0, 2, 1], [0, 3, 2]]
    } else {
        vec![[0, 1, 2], [0, 2, 3]]
    };
    Mesh {
        name: "quad".into(),
        positions: p,
        indices,
        bsdf,
        ..Default::default()
    }
}

pub fn sphere(center: Vec3, radius: f32, bsdf: u32, emitter: Option<u32>) -> Sphere {
    Sphere {
        center,
        radius,
        rotation: crate::math::Mat3::IDENTITY,
        bsdf,
        emitter,
        flip_normals: false,
    }
}

/// A quad `p0 p1 p2 p3` (counter-clockwise seen from the side its normal points to).
pub fn quad(p: [Vec3; 4], bsdf: u32, emitter: Option<u32>) -> Mesh {
    Mesh {
        name: "quad".into(),
        positions: p.to_vec(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        bsdf,
        emitter,
        ..Default::default()
    }
}

/// A height field `y = height(x, z)` over `[-half, half]²`, tessellated into `n × n` cells
/// of two triangles each (`2n²` triangles, `(n+1)²` vertices), facing +Y; no shading
/// normals, so the geometric normal shades. Sampling one smooth `height` at several `n`
/// gives the same surface at different triangle counts, which is what a render-time vs
/// triangle-count sweep needs.
pub fn heightfield(n: u32, half: f32, height: impl Fn(f32, f32) -> f32, bsdf: u32) -> Mesh {
    assert!(n >= 1, "a height field needs at least one cell");
    let side = n + 1;
    let step = 2.0 * half / n as f32;
    let mut positions = Vec::with_capacity((side * side) as usize);
    for j in 0..side {
        let z = -half + j as f32 * step;
        for i in 0..side {
            let x = -half + i as f32 * step;
            positions.push(Vec3::new(x, height(x, z), z));
        }
    }
    let mut indices = Vec::with_capacity(2 * (n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * side + i;
            let (b, c, d) = (a + 1, a + side, a + side + 1);
            // (c−a) × (b−a) = +z × +x = +y: counter-clockwise seen from above.
            indices.push([a, c, b]);
            indices.push([b, c, d]);
        }
    }
    Mesh {
        name: format!("heightfield {n}x{n}"),
        positions,
        indices,
        bsdf,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sweep bench relies on `2n²` triangles tiling the square once, all facing +Y
    /// (Mitsuba's diffuse is one-sided, so a flipped triangle would render black).
    #[test]
    fn heightfield_tiles_the_square_facing_up() {
        let n = 7;
        let m = heightfield(n, 2.0, |x, z| 0.1 * x * z, 0);
        assert_eq!(m.indices.len(), 2 * (n * n) as usize);
        assert_eq!(m.positions.len(), ((n + 1) * (n + 1)) as usize);
        let mut area_xz = 0.0f64;
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let normal = (b - a).cross(c - a);
            assert!(normal.y > 0.0, "triangle {t:?} faces down");
            area_xz += 0.5 * normal.y as f64;
        }
        assert!(
            (area_xz - 16.0).abs() < 1e-4,
            "projected area {area_xz} != 4²"
        );
    }
}
