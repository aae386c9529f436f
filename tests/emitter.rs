//! Emitter properties: direction sampling matches the pdf (χ²), weights are
//! `radiance / pdf`, `pdf_surface` / `pdf_environment` equal the sampler's density, the
//! envmap lookup convention and bilinear filter match Mitsuba's formulas, EXR loading.

mod common;

use common::chi2::{Chi2Test, Domain};
use common::{close, rng, u2};
use ptlab::emitter::{AreaShape, Emitter, Envmap};
use ptlab::math::{Mat4, PI, Rgb, Vec3};

const N_CHI2: usize = 6;

/// Nearest hit of a ray with a triangle list: (distance, normal of the triangle).
fn hit_triangles(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> Option<(f32, Vec3)> {
    let mut best: Option<(f32, Vec3)> = None;
    for t in tris {
        let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let s = o - t[0];
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let dist = e2.dot(q) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && dist > 0.0 && best.is_none_or(|b| dist < b.0) {
            best = Some((dist, e1.cross(e2).normalize()));
        }
    }
    best
}

fn hit_sphere(c: Vec3, r: f32, o: Vec3, d: Vec3) -> Option<(f32, Vec3)> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    let t = if t > 0.0 { t } else { -b + disc.sqrt() };
    (t > 0.0).then(|| (t, (o + d * t - c) / r))
}

fn quad() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    // An irregular quad (two triangles of different area) facing −y, above the origin.
    let p = vec![
        Vec3::new(-1.0, 2.0, -0.5),
        Vec3::new(1.5, 2.0, -1.0),
        Vec3::new(1.0, 2.3, 1.0),
        Vec3::new(-0.7, 2.1, 0.8),
    ];
    (p, vec![[0, 1, 2], [0, 2, 3]])
}

/// The builder sums areas and normalises the CDF.
#[test]
fn triangle_area_cdf() {
    let (p, i) = quad();
    let AreaShape::Triangles {
        tris, cdf, area, ..
    } = AreaShape::triangles(&p, &i)
    else {
        panic!()
    };
    let a0 = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
    let a1 = 0.5 * (p[2] - p[0]).cross(p[3] - p[0]).length();
    assert_eq!(tris.len(), 2);
    assert!(close(area, a0 + a1, 1e-6, 0.0));
    assert!(close(cdf[0], a0 / (a0 + a1), 1e-6, 0.0) && cdf[1] == 1.0);
}

/// Area light on triangles: the sampled directions follow `pdf_surface` (evaluated at the
/// point the direction hits), and each sample's pdf and weight equal `pdf_surface` and
/// `radiance / pdf`.
#[test]
fn area_triangles() {
    let (p, i) = quad();
    let shape = AreaShape::triangles(&p, &i);
    let AreaShape::Triangles { tris, .. } = shape.clone() else {
        panic!()
    };
    let e = Emitter::Area {
        radiance: Rgb::new(1.0, 2.0, 3.0),
        shape,
    };
    let o = Vec3::new(0.1, 0.0, 0.2);
    let mut r = rng(11);
    for _ in 0..10_000 {
        let s = e
            .sample_direction(o, u2(&mut r))
            .expect("quad faces the point");
        let (dist, n) = hit_triangles(&tris, o, s.d).unwrap();
        assert!(close(dist, s.dist, 1e-4, 0.0));
        let pdf = e.pdf_surface(o, o + s.d * dist, n, s.d, dist);
        assert!(close(s.pdf, pdf, 1e-3, 0.0), "{} vs {pdf}", s.pdf);
        assert!(
            (s.weight * s.pdf - Rgb::new(1.0, 2.0, 3.0))
                .abs()
                .max_element()
                < 1e-4
        );
        assert!(!s.delta);
        assert_eq!(e.eval_surface(n, -s.d), Rgb::new(1.0, 2.0, 3.0));
        assert_eq!(e.eval_surface(n, s.d), Rgb::ZERO);
    }
    // From behind (above the quad), nothing is emitted towards the point.
    let behind = Vec3::new(0.0, 5.0, 0.0);
    assert!(e.sample_direction(behind, [0.3, 0.6]).is_none());
    let t = Chi2Test::new("area triangles", Domain::cap(Vec3::Y, 0.5), N_CHI2);
    t.run(
        |u| e.sample_direction(o, u).map(|s| s.d),
        |d| {
            hit_triangles(&tris, o, d).map_or(0.0, |(dist, n)| {
                e.pdf_surface(o, o + d * dist, n, d, dist) as f64
            })
        },
        &mut r,
    )
    .unwrap();
}

/// Area light on a sphere seen from outside: uniform in the visible cone (Mitsuba's
/// `sphere.cpp`), pdf `1 / (2π (1 − cos θmax))` for every visible point.
#[test]
fn area_sphere_outside() {
    let (c, rad) = (Vec3::new(0.5, 3.0, -0.5), 1.2);
    let e = Emitter::Area {
        radiance: Rgb::splat(2.0),
        shape: AreaShape::Sphere {
            center: c,
            radius: rad,
        },
    };
    let o = Vec3::ZERO;
    let cos_max = (1.0 - (rad / c.length()).powi(2)).sqrt();
    let mut r = rng(12);
    for _ in 0..10_000 {
        let s = e.sample_direction(o, u2(&mut r)).unwrap();
        let (dist, n) = hit_sphere(c, rad, o, s.d).expect("direction misses the sphere");
        assert!(close(dist, s.dist, 1e-3, 0.0));
        let pdf = e.pdf_surface(o, o + s.d * dist, n, s.d, dist);
        assert!(close(s.pdf, pdf, 1e-5, 0.0));
        assert!(close(pdf, 1.0 / (2.0 * PI * (1.0 - cos_max)), 1e-4, 0.0));
        assert!(close(s.weight.x, 2.0 / s.pdf, 1e-5, 0.0));
    }
    let t = Chi2Test::new(
        "area sphere outside",
        Domain::cap(c, cos_max as f64 - 1e-5),
        N_CHI2,
    );
    t.run(
        |u| e.sample_direction(o, u).map(|s| s.d),
        |d| {
            hit_sphere(c, rad, o, d).map_or(0.0, |(dist, n)| {
                e.pdf_surface(o, o + d * dist, n, d, dist) as f64
            })
        },
        &mut r,
    )
    .unwrap();
    // From inside, an outward-facing sphere emits nothing towards the point.
    assert!(e.sample_direction(c + Vec3::X * 0.3, [0.2, 0.7]).is_none());
}

/// Point light: delta, pdf 1, weight `I / r²`.
#[test]
fn point_light() {
    let e = Emitter::Point {
        position: Vec3::new(0.0, 2.0, 0.0),
        intensity: Rgb::splat(8.0),
    };
    let s = e.sample_direction(Vec3::ZERO, [0.1, 0.2]).unwrap();
    assert!(s.delta && s.pdf == 1.0 && s.dist == 2.0 && s.d == Vec3::Y);
    assert_eq!(s.weight, Rgb::splat(2.0));
    assert!(!e.is_environment());
}

/// Spot light (`src/emitters/spot.cpp`): delta position, pdf 1, weight
/// `I · falloff(θ) / r²`, where the falloff values are those Mitsuba 3.9.1 returns
/// (`mi.load_dict({'type': 'spot', 'cutoff_angle': 20})`, `sample_direction` from a point
/// at unit distance and angle θ off the axis, scalar_rgb): 1 inside the beam width
/// (default ¾ · 20° = 15°), then linear in θ (not smoothstep) to 0 at the cutoff. The light
/// frame comes from `to_world` (here the axis is rotated to −Y).
#[test]
fn spot_light() {
    use ptlab::emitter::spot::Spot;
    let pos = Vec3::new(0.5, 3.0, -1.0);
    // Axis +Z rotated to −Y: rotation about +X by +90°.
    let to_world = Mat4::from_translation(pos) * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    let e = Emitter::Spot(Spot::new(to_world, Rgb::new(2.0, 3.0, 4.0), 20.0, 15.0));
    let axis = Vec3::new(0.0, -1.0, 0.0);
    for (deg, mitsuba) in [
        (0.0, 1.0),
        (10.0, 1.0),
        (14.0, 1.0),
        (16.0, 0.800_000_07),
        (17.0, 0.600_003_7),
        (18.0, 0.400_000_87),
        (19.0, 0.199_998_9),
        (19.9, 0.019_999_82),
        (20.5, 0.0),
    ] {
        let t = (deg as f32).to_radians();
        // A point at distance 2 from the light, θ off the axis (tilted towards +X).
        let dir = axis * t.cos() + Vec3::X * t.sin();
        let p = pos + dir * 2.0;
        match e.sample_direction(p, [0.3, 0.6]) {
            None => assert_eq!(mitsuba, 0.0, "{deg}°: no sample"),
            Some(s) => {
                assert!(s.delta && s.pdf == 1.0, "{deg}°");
                assert!(close(s.dist, 2.0, 1e-5, 0.0) && (s.d + dir).length() < 1e-5);
                for (c, i) in [(s.weight.x, 2.0), (s.weight.y, 3.0), (s.weight.z, 4.0)] {
                    let want = i * mitsuba as f32 / 4.0;
                    assert!(close(c, want, 1e-4, 1e-6), "{deg}°: {c} vs Mitsuba {want}");
                }
            }
        }
    }
    assert!(!e.is_environment());
    assert_eq!(e.eval_environment(axis), Rgb::ZERO);
}

/// Directional light (`src/emitters/directional.cpp`): delta direction, pdf 1, weight `E`
/// (irradiance), direction `−d` for every reference point, and the shadow-ray distance
/// `2R`, R the radius of the scene's bounding sphere as `Scene::build` fits it (Mitsuba's
/// `set_scene`: `BoundingBox::bounding_sphere`, enlarged by `RayEpsilon`).
#[test]
fn directional_light() {
    use ptlab::emitter::directional::Directional;
    let cam = common::look_at(Vec3::new(0.0, 1.0, 5.0), Vec3::ZERO, Vec3::Y);
    let mut d = common::empty_scene(8, 8, cam, 40.0, 2);
    let b = common::diffuse(&mut d, Vec3::splat(0.5));
    // A quad spanning [−3, 1] × [−2, 2] at y = 0: bounding-box half diagonal √(2² + 2²).
    d.meshes
        .push(common::quad_y(0.0, -3.0, 1.0, -2.0, 2.0, b, true));
    let dir = Vec3::new(0.3, -1.0, 0.2).normalize();
    common::emitter(
        &mut d,
        Emitter::Directional(Directional {
            direction: dir,
            irradiance: Rgb::new(1.0, 2.0, 3.0),
            bsphere_radius: 0.0,
        }),
    );
    let scene = ptlab::scene::Scene::build(d).unwrap();
    let e = &scene.desc.emitters[0];
    let r = 8f32.sqrt();
    for p in [
        Vec3::ZERO,
        Vec3::new(-2.0, 0.0, 1.5),
        Vec3::new(0.7, 0.0, -1.9),
    ] {
        let s = e.sample_direction(p, [0.9, 0.1]).unwrap();
        assert!(s.delta && s.pdf == 1.0 && s.d == -dir);
        assert_eq!(s.weight, Rgb::new(1.0, 2.0, 3.0));
        assert!(
            close(s.dist, 2.0 * r, 1e-5, 0.0),
            "{} vs {}",
            s.dist,
            2.0 * r
        );
    }
    assert!(!e.is_environment());
}

/// Constant environment: uniform sphere, pdf 1/4π, weight `4π L`, infinite distance.
#[test]
fn constant_environment() {
    let e = Emitter::Constant {
        radiance: Rgb::splat(0.5),
    };
    let mut r = rng(13);
    let s = e.sample_direction(Vec3::ZERO, [0.3, 0.4]).unwrap();
    assert!(s.dist.is_infinite() && close(s.pdf, 1.0 / (4.0 * PI), 1e-6, 0.0));
    assert!(close(s.weight.x, 0.5 * 4.0 * PI, 1e-6, 0.0));
    assert_eq!(e.eval_environment(Vec3::X), Rgb::splat(0.5));
    assert!(e.is_environment());
    Chi2Test::new("constant", Domain::sphere(), N_CHI2)
        .run(
            |u| e.sample_direction(Vec3::ZERO, u).map(|s| s.d),
            |d| e.pdf_environment(d) as f64,
            &mut r,
        )
        .unwrap();
}

/// A 16×8 synthetic map: a smooth gradient plus one very bright "sun" texel.
fn synthetic(w: u32, h: u32) -> Vec<Rgb> {
    let mut px = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let g = 0.2 + 0.8 * (x as f32 / w as f32) * (1.0 - y as f32 / h as f32);
            px.push(Rgb::new(g, 0.5 * g, 0.1 + 0.05 * y as f32));
        }
    }
    px[(2 * w + 11) as usize] = Rgb::new(500.0, 450.0, 400.0);
    px
}

/// Envmap importance sampling: directions follow `pdf_environment` (solid angle), with a
/// rotated `to_world`; weights are `eval / pdf` and the sample's pdf equals
/// `pdf_environment` of its direction.
#[test]
fn envmap_sampling() {
    let to_world = Mat4::from_rotation_y(0.7) * Mat4::from_rotation_x(0.3);
    let e = Emitter::Envmap(Envmap::from_rgb(16, 8, synthetic(16, 8), 1.5, to_world));
    let mut r = rng(14);
    for _ in 0..20_000 {
        let s = e.sample_direction(Vec3::ZERO, u2(&mut r)).unwrap();
        assert!(s.dist.is_infinite() && !s.delta);
        let pdf = e.pdf_environment(s.d);
        assert!(close(s.pdf, pdf, 2e-3, 1e-3), "{} vs {pdf}", s.pdf);
        let w = e.eval_environment(s.d) / s.pdf;
        assert!((s.weight - w).abs().max_element() <= 2e-3 * w.max_element().max(1e-3));
    }
    let up = to_world.transform_vector3(Vec3::Y);
    Chi2Test::new("envmap", Domain::cap(up, -1.0), N_CHI2)
        .run(
            |u| e.sample_direction(Vec3::ZERO, u).map(|s| s.d),
            |d| e.pdf_environment(d) as f64,
            &mut r,
        )
        .unwrap();
}

/// Mitsuba's direction of texel `(x, y)` of a `w × h` map: `u = (x + ½)/w`, `v = y/(h − 1)`,
/// `θ = π v`, `φ = 2π u`, `d = (sin φ sin θ, cos θ, −cos φ sin θ)`.
fn texel_dir(x: f32, y: f32, w: u32, h: u32) -> Vec3 {
    let (u, v) = ((x + 0.5) / w as f32, y / (h - 1) as f32);
    let (t, p) = (PI * v, 2.0 * PI * u);
    Vec3::new(p.sin() * t.sin(), t.cos(), -p.cos() * t.sin())
}

/// Lookup convention: a map bright at one texel only is bright (exactly that value ×
/// scale) along the direction Mitsuba's formula gives for that texel, half as bright half a
/// texel away (bilinear), and wraps across u = 0 through the periodic column; `to_world`
/// rotates the map (`local = to_world⁻¹ · world`).
#[test]
fn envmap_lookup_convention() {
    let (w, h) = (8u32, 5u32);
    let mut px = vec![Rgb::ZERO; (w * h) as usize];
    px[(2 * w + 3) as usize] = Rgb::new(4.0, 2.0, 1.0);
    let e = Emitter::Envmap(Envmap::from_rgb(w, h, px.clone(), 0.5, Mat4::IDENTITY));
    let at = |d: Vec3| e.eval_environment(d);
    assert!(
        (at(texel_dir(3.0, 2.0, w, h)) - Rgb::new(2.0, 1.0, 0.5))
            .abs()
            .max_element()
            < 1e-5
    );
    // Half a texel to the right in u, and half a row down in v: bilinear weights ½.
    assert!(
        (at(texel_dir(3.5, 2.0, w, h)) - Rgb::new(1.0, 0.5, 0.25))
            .abs()
            .max_element()
            < 1e-5
    );
    assert!(
        (at(texel_dir(3.0, 2.5, w, h)) - Rgb::new(1.0, 0.5, 0.25))
            .abs()
            .max_element()
            < 1e-5
    );
    // A quarter texel both ways: (¾)² of the value.
    assert!(
        (at(texel_dir(3.25, 2.25, w, h)) - Rgb::new(2.0, 1.0, 0.5) * 0.5625)
            .abs()
            .max_element()
            < 1e-5
    );
    assert_eq!(at(texel_dir(5.0, 2.0, w, h)), Rgb::ZERO);
    assert_eq!(at(texel_dir(3.0, 4.0, w, h)), Rgb::ZERO);
    // Row 0 is the +Y pole.
    let mut top = vec![Rgb::ZERO; (w * h) as usize];
    top[..w as usize].fill(Rgb::ONE);
    let t = Emitter::Envmap(Envmap::from_rgb(w, h, top, 1.0, Mat4::IDENTITY));
    assert_eq!(t.eval_environment(Vec3::Y), Rgb::ONE);
    // Just off −Y the last row (zero) is read. Exactly at −Y, v = 1 and Mitsuba's
    // `uv -= floor(uv)` wraps it to v = 0, the top row — a measure-zero quirk we share.
    assert_eq!(
        t.eval_environment(Vec3::new(1e-3, -1.0, 0.0).normalize()),
        Rgb::ZERO
    );
    assert_eq!(t.eval_environment(-Vec3::Y), Rgb::ONE);
    // Wrap: bright column 0 only; φ = 0 (u = 0) is halfway between column w−1 and the
    // periodic copy of column 0.
    let mut col = vec![Rgb::ZERO; (w * h) as usize];
    for y in 0..h as usize {
        col[y * w as usize] = Rgb::ONE;
    }
    let c = Emitter::Envmap(Envmap::from_rgb(w, h, col, 1.0, Mat4::IDENTITY));
    let phi0 = Vec3::new(0.0, 0.3f32.cos(), -(0.3f32.sin()));
    assert!(
        (c.eval_environment(phi0) - Rgb::splat(0.5))
            .abs()
            .max_element()
            < 1e-5
    );
    // to_world rotates: a 90° rotation about +Y maps the texel's local direction to R·d.
    let rot = Mat4::from_rotation_y(PI / 2.0);
    let er = Emitter::Envmap(Envmap::from_rgb(w, h, px, 0.5, rot));
    let dw = rot.transform_vector3(texel_dir(3.0, 2.0, w, h));
    assert!(
        (er.eval_environment(dw) - Rgb::new(2.0, 1.0, 0.5))
            .abs()
            .max_element()
            < 1e-5
    );
}

/// EXR loading: RGBA f32 and RGB f16 files written by the `exr` crate load with the same
/// texels (checked at texel centres); NaN and negative texels and missing files are errors
/// naming the file.
#[test]
fn envmap_exr_load() {
    let dir = std::env::temp_dir().join(format!("ptlab-envmap-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (6usize, 4usize);
    let val = |x: usize, y: usize| {
        Rgb::new(
            x as f32 * 0.25,
            y as f32 * 0.5 + 0.125,
            1.0 + (x + y) as f32,
        )
    };
    let p32 = dir.join("rgba32.exr");
    exr::prelude::write_rgba_file(&p32, w, h, |x, y| {
        let v = val(x, y);
        (v.x, v.y, v.z, 1.0f32)
    })
    .unwrap();
    let p16 = dir.join("rgb16.exr");
    exr::prelude::write_rgb_file(&p16, w, h, |x, y| {
        let v = val(x, y);
        (
            half::f16::from_f32(v.x),
            half::f16::from_f32(v.y),
            half::f16::from_f32(v.z),
        )
    })
    .unwrap();
    for p in [&p32, &p16] {
        let e = Emitter::Envmap(Envmap::load(p, 2.0, Mat4::IDENTITY).unwrap());
        // Rows 0 and h − 1 lie on the poles, where φ (and so the column) is undefined.
        for y in 1..h - 1 {
            for x in 0..w {
                let got = e.eval_environment(texel_dir(x as f32, y as f32, w as u32, h as u32));
                assert!(
                    (got - val(x, y) * 2.0).abs().max_element() < 1e-4,
                    "{p:?} ({x},{y}): {got:?}"
                );
            }
        }
    }
    let bad = dir.join("nan.exr");
    exr::prelude::write_rgb_file(&bad, w, h, |x, y| {
        if (x, y) == (2, 1) {
            (f32::NAN, 0.0, 0.0)
        } else {
            (1.0f32, 1.0, 1.0)
        }
    })
    .unwrap();
    let msg = Envmap::load(&bad, 1.0, Mat4::IDENTITY)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("nan.exr") && msg.contains("(2, 1)"), "{msg}");
    let neg = dir.join("neg.exr");
    exr::prelude::write_rgb_file(&neg, w, h, |_, _| (1.0f32, -1.0f32, 1.0f32)).unwrap();
    assert!(
        Envmap::load(&neg, 1.0, Mat4::IDENTITY)
            .unwrap_err()
            .to_string()
            .contains("neg.exr")
    );
    let missing = dir.join("missing.exr");
    assert!(
        Envmap::load(&missing, 1.0, Mat4::IDENTITY)
            .unwrap_err()
            .to_string()
            .contains("missing.exr")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The real map of the bunny scene loads (when the shared scenes are present).
#[test]
fn envmap_loads_bunny_scene_map() {
    let p = std::path::Path::new("/work/shared/scenes/bunny_envmap/textures/envmap.exr");
    if !p.exists() {
        return;
    }
    let Emitter::Envmap(e) = Emitter::Envmap(Envmap::load(p, 1.0, Mat4::IDENTITY).unwrap()) else {
        unreachable!()
    };
    assert!(e.width >= 2 && e.height >= 3);
    let em = Emitter::Envmap(e);
    let s = em.sample_direction(Vec3::ZERO, [0.4, 0.6]).unwrap();
    assert!(s.pdf > 0.0 && s.weight.is_finite());
}

/// A 2×2 nearest-neighbour bitmap with four distinct texels (row-major, top row first).
fn quad_texture() -> ptlab::texture::Texture {
    use ptlab::texture::{Bitmap, BitmapOptions, TexFilter, Texture};
    Texture::Bitmap(Bitmap {
        width: 2,
        height: 2,
        pixels: vec![
            Rgb::new(1.0, 0.0, 0.0),
            Rgb::new(0.0, 1.0, 0.0),
            Rgb::new(0.0, 0.0, 1.0),
            Rgb::new(1.0, 1.0, 1.0),
        ],
        options: BitmapOptions {
            filter: TexFilter::Nearest,
            ..BitmapOptions::default()
        },
    })
}

/// Textured `spot` (`spot.cpp`): the intensity is multiplied by the texture at
/// `direction_to_uv(d) = ½ + ½ (x, y) / (z tan(cutoff))`, so a direction tilted towards the
/// light's +X and +Y (inside the beam) sees the texel at u > ½, v > ½ (the bottom-right
/// one of the 2×2 image) and the opposite tilt the top-left one; the falloff is unchanged.
#[test]
fn spot_light_texture_modulates_by_direction() {
    use ptlab::emitter::spot::Spot;
    let spot = Spot::new(Mat4::IDENTITY, Rgb::splat(8.0), 30.0, 30.0).with_texture(quad_texture());
    let e = Emitter::Spot(spot);
    let tilt = 10f32.to_radians().tan();
    // The light is at the origin looking along +Z; the reference point lies along +Z
    // tilted in x and y, at distance 2.
    for (sx, sy, texel) in [
        (1.0, 1.0, Rgb::ONE),
        (-1.0, -1.0, Rgb::new(1.0, 0.0, 0.0)),
        (1.0, -1.0, Rgb::new(0.0, 1.0, 0.0)),
        (-1.0, 1.0, Rgb::new(0.0, 0.0, 1.0)),
    ] {
        let dir = Vec3::new(sx * tilt, sy * tilt, 1.0).normalize();
        let s = e
            .sample_direction(dir * 2.0, [0.5, 0.5])
            .expect("inside the cone");
        let want = texel * (8.0 / 4.0);
        assert!(
            (s.weight - want).abs().max_element() < 1e-5,
            "{sx},{sy}: {:?}",
            s.weight
        );
        let uv = match &e {
            Emitter::Spot(s) => s.direction_to_uv(dir),
            _ => unreachable!(),
        };
        let k = 0.5 * tilt / 30f32.to_radians().tan();
        assert!((uv.x - (0.5 + sx * k)).abs() < 1e-5 && (uv.y - (0.5 + sy * k)).abs() < 1e-5);
    }
}

/// `projector` (`projector.cpp`), analytically: a constant irradiance `E` projected onto
/// the plane z = d in front of the light gives the direction-sample weight
/// `π · scale · E / (z² cos θ)`, so the irradiance it deposits on that plane
/// (weight · cos θ at the receiver, whose normal is the axis) is `π · scale · E / d²`
/// everywhere inside the image, independent of the position — Mitsuba's "inverse camera
/// importance" design. The image edge is `|x/z| = tan(fov/2)`, `|y/z| = tan(fov/2)/aspect`;
/// points outside it and behind the light are unlit. With a 2×2 texture (aspect 1) the
/// quadrants map as the perspective camera's: +X in the light frame is u < ½ (the image's
/// left), +Y is v < ½ (its top).
#[test]
fn projector_irradiance_is_analytic() {
    use ptlab::emitter::projector::Projector;
    use ptlab::texture::Texture;
    let fov = 40.0f32;
    let th = (fov.to_radians() * 0.5).tan();
    let pos = Vec3::new(1.0, 2.0, 3.0);
    // Light axis +Z rotated to −Y: rotation about +X by +90° (local +Y → world +Z).
    let to_world = Mat4::from_translation(pos) * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    let e = Emitter::Projector(Projector::new(
        to_world,
        Texture::Constant(Rgb::new(1.0, 2.0, 3.0)),
        fov,
        0.5,
    ));
    let (axis, ex, ey) = (Vec3::new(0.0, -1.0, 0.0), Vec3::X, Vec3::Z);
    let depth = 2.5;
    for (fx, fy) in [(0.0, 0.0), (0.5, 0.2), (-0.9, 0.9), (0.99, -0.99)] {
        let p = pos + axis * depth + ex * (fx * th * depth) + ey * (fy * th * depth);
        let s = e.sample_direction(p, [0.5, 0.5]).expect("inside the image");
        assert!(s.delta && s.pdf == 1.0);
        let irradiance = s.weight * s.d.dot(-axis);
        let want = Rgb::new(1.0, 2.0, 3.0) * (PI * 0.5 / (depth * depth));
        assert!(
            (irradiance - want).abs().max_element() < 1e-4 * want.max_element(),
            "({fx}, {fy}): {irradiance:?} vs {want:?}"
        );
    }
    for (fx, fy) in [(1.01, 0.0), (0.0, -1.02)] {
        let p = pos + axis * depth + ex * (fx * th * depth) + ey * (fy * th * depth);
        assert!(
            e.sample_direction(p, [0.5, 0.5]).is_none(),
            "({fx}, {fy}) is outside"
        );
    }
    assert!(
        e.sample_direction(pos - axis, [0.5, 0.5]).is_none(),
        "behind the light"
    );

    let tex = Projector::new(Mat4::IDENTITY, quad_texture(), fov, 1.0);
    for (x, y, uv_left, uv_top) in [
        (0.3, 0.3, true, true),
        (-0.3, 0.3, false, true),
        (0.3, -0.3, true, false),
    ] {
        let uv = tex.local_to_uv(Vec3::new(x, y, 1.0)).unwrap();
        assert_eq!(
            (uv.x < 0.5, uv.y < 0.5),
            (uv_left, uv_top),
            "{x},{y}: {uv:?}"
        );
        let want = 0.5 - 0.5 * x / th;
        assert!((uv.x - want).abs() < 1e-6);
    }
}
