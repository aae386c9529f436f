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
        },
        film: FilmDesc {
            width,
            height,
            filter: Filter::Box,
        },
        integrator: IntegratorDesc {
            max_depth,
            rr_depth: 5,
            hide_emitters: false,
        },
        spp: 16,
        sampler: "independent".into(),
        meshes: Vec::new(),
        spheres: Vec::new(),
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
