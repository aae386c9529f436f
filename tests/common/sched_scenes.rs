//! Programmatic scenes for the scheduler tests and `sched-bench` (included by `#[path]`
//! from both, so it depends on nothing but the library): a Cornell-like box with an area
//! light, and spheres under a sky with a point light, whose per-row cost varies strongly.
#![allow(dead_code)]

use ptlab::bsdf::Bsdf;
use ptlab::emitter::{AreaShape, Emitter};
use ptlab::math::{Mat4, Vec3};
use ptlab::scene::{Camera, FilmDesc, Filter, IntegratorDesc, Mesh, SceneDesc, Sphere};
use ptlab::texture::Texture;

/// A Mitsuba-style look-at camera (`left = up × dir`; columns left, up', dir, origin).
fn look_at(origin: Vec3, target: Vec3, up: Vec3) -> Mat4 {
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

fn empty_scene(width: u32, height: u32, cam: Mat4, fov_x: f32, max_depth: i32) -> SceneDesc {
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

fn diffuse(desc: &mut SceneDesc, rgb: Vec3) -> u32 {
    desc.bsdfs.push(Bsdf::Diffuse {
        reflectance: Texture::Constant(rgb),
    });
    desc.bsdfs.len() as u32 - 1
}

fn emitter(desc: &mut SceneDesc, e: Emitter) -> u32 {
    desc.emitters.push(e);
    desc.emitters.len() as u32 - 1
}

fn sphere(center: Vec3, radius: f32, bsdf: u32) -> Sphere {
    Sphere {
        center,
        radius,
        bsdf,
        emitter: None,
        flip_normals: false,
    }
}

/// A horizontal quad at height `y` over `[x0,x1]×[z0,z1]`, normal up or down.
fn quad_y(y: f32, x0: f32, x1: f32, z0: f32, z1: f32, bsdf: u32, up: bool) -> Mesh {
    let p = [
        Vec3::new(x0, y, z0),
        Vec3::new(x0, y, z1),
        Vec3::new(x1, y, z1),
        Vec3::new(x1, y, z0),
    ];
    // (p1−p0) × (p2−p0) = +z × (+x,+z) = +y: counter-clockwise seen from above.
    if up {
        quad(p, bsdf, None)
    } else {
        quad([p[0], p[3], p[2], p[1]], bsdf, None)
    }
}

/// A quad `p0 p1 p2 p3` (counter-clockwise seen from the side its normal points to).
fn quad(p: [Vec3; 4], bsdf: u32, emitter: Option<u32>) -> Mesh {
    Mesh {
        name: "quad".into(),
        positions: p.to_vec(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        bsdf,
        emitter,
        ..Default::default()
    }
}

/// A small Cornell box: five diffuse walls (red left, green right), a diffuse sphere and an
/// area light under the ceiling. Indirect light everywhere, cost varies with depth.
pub fn box_scene(w: u32, h: u32) -> SceneDesc {
    let cam = look_at(Vec3::new(0.0, 1.0, 3.4), Vec3::new(0.0, 1.0, 0.0), Vec3::Y);
    let mut d = empty_scene(w, h, cam, 45.0, 6);
    let white = diffuse(&mut d, Vec3::splat(0.75));
    let red = diffuse(&mut d, Vec3::new(0.7, 0.1, 0.1));
    let green = diffuse(&mut d, Vec3::new(0.1, 0.7, 0.1));
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    d.meshes
        .push(quad_y(0.0, -1.0, 1.0, -1.0, 1.0, white, true));
    d.meshes
        .push(quad_y(2.0, -1.0, 1.0, -1.0, 1.0, white, false));
    // Back wall z = −1 facing +z; left x = −1 facing +x; right x = 1 facing −x.
    d.meshes.push(quad(
        [
            v(-1., 0., -1.),
            v(1., 0., -1.),
            v(1., 2., -1.),
            v(-1., 2., -1.),
        ],
        white,
        None,
    ));
    d.meshes.push(quad(
        [
            v(-1., 0., 1.),
            v(-1., 0., -1.),
            v(-1., 2., -1.),
            v(-1., 2., 1.),
        ],
        red,
        None,
    ));
    d.meshes.push(quad(
        [v(1., 0., -1.), v(1., 0., 1.), v(1., 2., 1.), v(1., 2., -1.)],
        green,
        None,
    ));
    // Light: a quad just below the ceiling, wound to face down (−y).
    let light_pos = [
        v(-0.3, 1.98, -0.3),
        v(0.3, 1.98, -0.3),
        v(0.3, 1.98, 0.3),
        v(-0.3, 1.98, 0.3),
    ];
    let e = emitter(
        &mut d,
        Emitter::Area {
            radiance: Vec3::splat(12.0),
            shape: AreaShape::triangles(&light_pos, &[[0, 1, 2], [0, 2, 3]]),
        },
    );
    d.meshes.push(quad(light_pos, white, Some(e)));
    d.spheres
        .push(sphere(Vec3::new(-0.35, 0.4, -0.2), 0.4, white));
    d
}

/// Spheres on a ground plane under a constant sky and a point light: half the image is
/// cheap sky, so per-row cost varies strongly (what `balanced-rows` is for).
pub fn spheres_scene(w: u32, h: u32) -> SceneDesc {
    let cam = look_at(Vec3::new(0.0, 1.2, 4.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y);
    let mut d = empty_scene(w, h, cam, 50.0, 5);
    let grey = diffuse(&mut d, Vec3::splat(0.5));
    let blue = diffuse(&mut d, Vec3::new(0.2, 0.3, 0.8));
    emitter(
        &mut d,
        Emitter::Constant {
            radiance: Vec3::new(0.4, 0.5, 0.7),
        },
    );
    emitter(
        &mut d,
        Emitter::Point {
            position: Vec3::new(1.0, 3.0, 1.0),
            intensity: Vec3::splat(8.0),
        },
    );
    d.meshes.push(quad_y(0.0, -4.0, 4.0, -4.0, 4.0, grey, true));
    d.spheres.push(sphere(Vec3::new(-0.8, 0.5, 0.0), 0.5, blue));
    d.spheres
        .push(sphere(Vec3::new(0.5, 0.35, 0.5), 0.35, grey));
    d.spheres.push(sphere(Vec3::new(0.9, 0.8, -0.8), 0.8, blue));
    d
}
