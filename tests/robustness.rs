//! Numerical robustness of ray spawning and intersection (issue #10, item 6).
//!
//! Light transport is scale-invariant: scaling a scene (camera and clip planes included)
//! or translating it leaves the image unchanged in exact arithmetic, and with the same
//! sampler seed every path draws the same numbers. So an image that changes beyond the
//! sampling noise under scaling or translation measures a floating-point defect —
//! self-intersection ("acne") when spawn offsets are too small for the hit's magnitude,
//! light leaking or lost contact when they are too large for the scene's size — and a
//! closed mesh with a light inside must look perfectly black from outside, however a
//! ray grazes its shared edges.

use ptlab::emitter::{AreaShape, Emitter};
use ptlab::film::Film;
use ptlab::math::Vec3;
use ptlab::sampler::Independent;
use ptlab::scene::builder::{diffuse, emitter, empty_scene, look_at, quad, sphere};
use ptlab::scene::{Mesh, Scene, SceneDesc};
use ptlab::sched::{DynamicRows, RenderJob, Scheduler};

const RES: u32 = 48;
const SPP: u32 = 32;

fn render(desc: SceneDesc, seed: u64) -> Film {
    let scene = Scene::build(desc).unwrap();
    let sampler = Independent::new(seed);
    let mut film = Film::new(RES, RES);
    let job = RenderJob::new(&scene, &sampler, 0..SPP, 2);
    DynamicRows::default().render(&job, &mut film).unwrap();
    film
}

/// A closed cube `[-h, h]³` with 8 shared vertices (every edge shared by two triangles),
/// outward-facing.
fn closed_cube(h: f32, bsdf: u32) -> Mesh {
    let p: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            )
        })
        .collect();
    // Faces as quads (a b c d), counter-clockwise seen from outside.
    let faces = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let mut indices = Vec::new();
    for [a, b, c, d] in faces {
        indices.push([a, b, c]);
        indices.push([a, c, d]);
    }
    Mesh {
        name: "closed cube".into(),
        positions: p,
        indices,
        bsdf,
        ..Default::default()
    }
}

/// A closed room `[-1, 1]³` (inward-facing walls, two of them coloured), an emitting
/// sphere under the ceiling and a closed cube on the floor, seen from inside, so every
/// pixel sees a lit surface. All geometry goes through `x ↦ s·x + o`.
fn room(s: f32, o: Vec3) -> SceneDesc {
    let tf = |p: Vec3| p * s + o;
    let cam = look_at(
        tf(Vec3::new(0.0, 0.1, 0.95)),
        tf(Vec3::new(0.0, -0.3, -1.0)),
        Vec3::Y,
    );
    let mut d = empty_scene(RES, RES, cam, 75.0, 6);
    d.camera.near_clip *= s;
    d.camera.far_clip *= s;
    let white = diffuse(&mut d, Vec3::splat(0.7));
    let red = diffuse(&mut d, Vec3::new(0.7, 0.1, 0.1));
    let green = diffuse(&mut d, Vec3::new(0.1, 0.7, 0.1));
    let c = |x: f32, y: f32, z: f32| tf(Vec3::new(x, y, z));
    // Counter-clockwise seen from inside the room.
    let walls = [
        (
            [
                c(-1., -1., -1.),
                c(-1., -1., 1.),
                c(1., -1., 1.),
                c(1., -1., -1.),
            ],
            white,
        ), // floor
        (
            [
                c(-1., 1., -1.),
                c(1., 1., -1.),
                c(1., 1., 1.),
                c(-1., 1., 1.),
            ],
            white,
        ), // ceiling
        (
            [
                c(-1., -1., -1.),
                c(1., -1., -1.),
                c(1., 1., -1.),
                c(-1., 1., -1.),
            ],
            white,
        ), // back
        (
            [
                c(-1., -1., 1.),
                c(-1., 1., 1.),
                c(1., 1., 1.),
                c(1., -1., 1.),
            ],
            white,
        ), // front
        (
            [
                c(-1., -1., -1.),
                c(-1., 1., -1.),
                c(-1., 1., 1.),
                c(-1., -1., 1.),
            ],
            red,
        ), // left
        (
            [
                c(1., -1., -1.),
                c(1., -1., 1.),
                c(1., 1., 1.),
                c(1., 1., -1.),
            ],
            green,
        ), // right
    ];
    for (p, b) in walls {
        d.meshes.push(quad(p, b, None));
    }
    let light_center = c(0.0, 0.75, -0.2);
    let light_radius = 0.15 * s;
    let l = emitter(
        &mut d,
        Emitter::Area {
            radiance: Vec3::splat(8.0),
            shape: AreaShape::Sphere {
                center: light_center,
                radius: light_radius,
            },
        },
    );
    d.spheres
        .push(sphere(light_center, light_radius, white, Some(l)));
    let mut cube = closed_cube(0.3 * s, white);
    for p in &mut cube.positions {
        *p += c(0.2, -0.7, -0.3);
    }
    d.meshes.push(cube);
    d
}

/// Mean over pixels and channels of `(a − b)² / (b² + 0.01)` (relMSE, as the metrics use).
fn relmse(a: &Film, b: &Film) -> f64 {
    let (ra, rb) = (a.to_rgb(), b.to_rgb());
    let mut s = 0.0;
    for (x, y) in ra.iter().zip(&rb) {
        for c in 0..3 {
            let (x, y) = (x[c] as f64, y[c] as f64);
            s += (x - y) * (x - y) / (y * y + 0.01);
        }
    }
    s / (3 * ra.len()) as f64
}

fn mean(f: &Film) -> f64 {
    let rgb = f.to_rgb();
    rgb.iter().flatten().map(|&v| v as f64).sum::<f64>() / (3 * rgb.len()) as f64
}

/// No non-finite sample was dropped, and no pixel is black (every pixel sees a lit wall).
fn assert_clean(name: &str, f: &Film) {
    let dropped: u64 = f.pixels.iter().map(|p| p.dropped as u64).sum();
    assert_eq!(dropped, 0, "{name}: {dropped} non-finite samples");
    let black = f
        .to_rgb()
        .iter()
        .filter(|p| p.iter().all(|&v| v == 0.0))
        .count();
    assert_eq!(black, 0, "{name}: {black} black pixels");
}

/// The room at 1e-4 and 1e5 units (and at 1) with one seed: the scaled images differ from
/// the unit one by far less than the sampling noise (two seeds at unit scale), and their
/// means agree within 1 %.
#[test]
fn scaled_scenes_render_the_same_image() {
    let unit = render(room(1.0, Vec3::ZERO), 1);
    assert_clean("unit", &unit);
    let noise = relmse(&render(room(1.0, Vec3::ZERO), 2), &unit);
    for s in [1e-4f32, 1e5] {
        let img = render(room(s, Vec3::ZERO), 1);
        let name = format!("scale {s:e}");
        assert_clean(&name, &img);
        let e = relmse(&img, &unit);
        let ratio = mean(&img) / mean(&unit);
        eprintln!(
            "{name}: relMSE vs unit {e:.3e} (noise floor {noise:.3e}), mean ratio {ratio:.5}"
        );
        assert!(
            e < 0.1 * noise,
            "{name}: relMSE {e:.3e} vs noise {noise:.3e}"
        );
        assert!((ratio - 1.0).abs() < 0.01, "{name}: mean ratio {ratio}");
    }
}

/// Self-intersection at large magnitude: the room (500 units across) translated 1e5 units
/// from the origin, against the same room at the origin. Acne would darken it (lost
/// light from rays hitting their own surface); held as for the scaled scenes.
#[test]
fn far_from_origin_has_no_acne() {
    let at_origin = render(room(500.0, Vec3::ZERO), 1);
    assert_clean("origin", &at_origin);
    let noise = relmse(&render(room(500.0, Vec3::ZERO), 2), &at_origin);
    let far = render(room(500.0, Vec3::splat(1e5)), 1);
    assert_clean("offset 1e5", &far);
    let e = relmse(&far, &at_origin);
    let ratio = mean(&far) / mean(&at_origin);
    eprintln!("offset 1e5: relMSE {e:.3e} (noise floor {noise:.3e}), mean ratio {ratio:.5}");
    assert!(e < 0.5 * noise, "relMSE {e:.3e} vs noise {noise:.3e}");
    assert!((ratio - 1.0).abs() < 0.01, "mean ratio {ratio}");
}

/// A closed cube (shared edges) with a light inside, seen edge-on from outside — the
/// camera looks straight down the vertical edge at x = z = 1 and across the face
/// diagonals — with no other light: every sample must be exactly black, at the origin
/// and 1e5 units away. The control, the same cube without its +x face, is not black, so
/// a leak would be seen.
#[test]
fn closed_mesh_seen_edge_on_leaks_no_light() {
    let scene = |o: Vec3, open: bool| {
        let cam = look_at(Vec3::new(4.0, 0.0, 4.0) + o, o, Vec3::Y);
        let mut d = empty_scene(RES, RES, cam, 40.0, 4);
        let white = diffuse(&mut d, Vec3::splat(0.8));
        let l = emitter(
            &mut d,
            Emitter::Area {
                radiance: Vec3::splat(50.0),
                shape: AreaShape::Sphere {
                    center: o,
                    radius: 0.3,
                },
            },
        );
        d.spheres.push(sphere(o, 0.3, white, Some(l)));
        let mut cube = closed_cube(1.0, white);
        for p in &mut cube.positions {
            *p += o;
        }
        if open {
            cube.indices.truncate(10); // drop the +x face
        }
        d.meshes.push(cube);
        d
    };
    for o in [Vec3::ZERO, Vec3::new(1e5, -1e5, 1e5)] {
        let img = render(scene(o, false), 3);
        let lit = img
            .pixels
            .iter()
            .filter(|p| p.sum.iter().any(|&s| s != 0.0))
            .count();
        assert_eq!(
            lit, 0,
            "offset {o}: {lit} pixels see light through the closed cube"
        );
        let open = render(scene(o, true), 3);
        assert!(mean(&open) > 0.0, "offset {o}: the open control is black");
    }
}
