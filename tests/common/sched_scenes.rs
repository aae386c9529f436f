//! Programmatic scenes for the scheduler tests (it depends on nothing but the library): a
//! Cornell-like box with an area light, and spheres under a sky with a point light, whose
//! per-row cost varies strongly.
#![allow(dead_code)]

use ptlab::emitter::{AreaShape, Emitter};
use ptlab::math::Vec3;
use ptlab::scene::SceneDesc;
use ptlab::scene::builder::{diffuse, emitter, empty_scene, look_at, quad, quad_y, sphere};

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
        .push(sphere(Vec3::new(-0.35, 0.4, -0.2), 0.4, white, None));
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
    d.spheres
        .push(sphere(Vec3::new(-0.8, 0.5, 0.0), 0.5, blue, None));
    d.spheres
        .push(sphere(Vec3::new(0.5, 0.35, 0.5), 0.35, grey, None));
    d.spheres
        .push(sphere(Vec3::new(0.9, 0.8, -0.8), 0.8, blue, None));
    d
}
