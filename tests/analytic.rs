//! The kernel against closed-form answers (each test states the property it holds).

mod common;

use common::*;
use ptlab::emitter::{AreaShape, Emitter};
use ptlab::math::{Vec2, Vec3};
use ptlab::sampler::Independent;
use ptlab::scene::Scene;

/// White furnace: albedo-1 diffuse geometry (spheres, a floor quad) inside a constant
/// environment of radiance 1, unbounded depth with Russian roulette, must look exactly
/// like the environment: every pixel's expectation is 1. Held: the image mean is within
/// 4 standard errors of 1 and within 0.5 %, and no more than 0.1 % of pixels are beyond 5σ.
#[test]
fn white_furnace() {
    let cam = look_at(Vec3::new(0.0, 1.5, 5.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y);
    let mut d = empty_scene(48, 48, cam, 45.0, -1);
    let white = diffuse(&mut d, Vec3::ONE);
    emitter(
        &mut d,
        Emitter::Constant {
            radiance: Vec3::ONE,
        },
    );
    d.spheres
        .push(sphere(Vec3::new(-0.6, 0.6, 0.0), 0.6, white, None));
    d.spheres
        .push(sphere(Vec3::new(0.7, 0.5, 0.3), 0.5, white, None));
    d.meshes
        .push(quad_y(0.0, -3.0, 3.0, -3.0, 3.0, white, true));
    let scene = Scene::build(d).unwrap();
    let film = render(&scene, &Independent::new(7), 64, 2);
    let (mut sum, mut var, mut outliers) = (0.0f64, 0.0f64, 0usize);
    for p in &film.pixels {
        let m = p.mean();
        let se = p.std_error();
        for c in 0..3 {
            sum += m[c];
            var += se[c] * se[c];
            if se[c] > 0.0 && ((m[c] - 1.0) / se[c]).abs() > 5.0 {
                outliers += 1;
            }
        }
    }
    let n = (film.pixels.len() * 3) as f64;
    let mean = sum / n;
    let se = var.sqrt() / n;
    assert!((mean - 1.0).abs() < 4.0 * se, "furnace mean {mean} ± {se}");
    assert!((mean - 1.0).abs() < 0.005, "furnace mean {mean}");
    assert!(
        (outliers as f64) < 0.001 * n + 1.0,
        "{outliers} pixels beyond 5σ"
    );
    assert_eq!(film.dropped(), 0);
}

/// Average of `f` over the pixel footprint (4×4 sub-pixel grid), so analytic and rendered
/// values refer to the same box-filtered quantity.
fn pixel_average(x: u32, y: u32, f: impl Fn(Vec2) -> Option<f32>) -> Option<f32> {
    let mut s = 0.0;
    for j in 0..4 {
        for i in 0..4 {
            s += f(Vec2::new(
                x as f32 + (i as f32 + 0.5) / 4.0,
                y as f32 + (j as f32 + 0.5) / 4.0,
            ))?;
        }
    }
    Some(s / 16.0)
}

/// Compares each pixel on the receiver against its analytic value: the image-mean relative
/// error must be < 1 % and within 4σ, and ≤ 1 % of pixels beyond 4σ.
fn check_against(scene: &Scene, spp: u32, analytic: impl Fn(Vec2) -> Option<f32>) {
    let film = render(scene, &Independent::new(3), spp, 2);
    let (mut sum_r, mut sum_a, mut var, mut n, mut beyond) =
        (0.0f64, 0.0f64, 0.0f64, 0usize, 0usize);
    for y in 0..film.height {
        for x in 0..film.width {
            let Some(a) = pixel_average(x, y, &analytic) else {
                continue;
            };
            let p = film.pixel(x, y);
            let (m, se) = (p.mean()[1], p.std_error()[1]);
            sum_r += m;
            sum_a += a as f64;
            var += se * se;
            n += 1;
            if se > 0.0 && ((m - a as f64) / se).abs() > 4.0 {
                beyond += 1;
            }
        }
    }
    assert!(n > 100, "too few receiver pixels ({n})");
    let se = var.sqrt();
    assert!(
        (sum_r - sum_a).abs() < 4.0 * se,
        "sum {sum_r} vs analytic {sum_a} ± {se}"
    );
    assert!(
        (sum_r - sum_a).abs() < 0.01 * sum_a,
        "sum {sum_r} vs analytic {sum_a}"
    );
    assert!(
        beyond as f64 <= 0.01 * n as f64 + 1.0,
        "{beyond}/{n} pixels beyond 4σ"
    );
}

/// Ray from the camera through film position `f` hitting the plane y = 0 at x.
fn plane_point(scene: &Scene, f: Vec2) -> Option<Vec3> {
    let r = scene.camera().generate_ray(f, [0.5; 2]);
    if r.d.y >= 0.0 {
        return None;
    }
    let t = -r.o.y / r.d.y;
    Some(r.o + r.d * t)
}

/// Direct lighting from a spherical area light of radius R, radiance L, centre c above a
/// diffuse plane of albedo ρ (max_depth = 2): a uniformly bright sphere fully above the
/// horizon irradiates like an isotropic point source of intensity π R² L, so
/// `Lo(x) = ρ/π · π R² L · cosθ / d² = ρ L R² cosθ / d²`.
#[test]
fn sphere_light_direct_lighting_closed_form() {
    let cam = look_at(Vec3::new(0.0, 3.0, 4.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
    let mut d = empty_scene(48, 48, cam, 50.0, 2);
    let rho = 0.7f32;
    let (c, r, l) = (Vec3::new(0.3, 1.0, -0.2), 0.25f32, 8.0f32);
    let plane = diffuse(&mut d, Vec3::splat(rho));
    let black = diffuse(&mut d, Vec3::ZERO);
    let e = emitter(
        &mut d,
        Emitter::Area {
            radiance: Vec3::splat(l),
            shape: AreaShape::Sphere {
                center: c,
                radius: r,
            },
        },
    );
    d.spheres.push(sphere(c, r, black, Some(e)));
    d.meshes
        .push(quad_y(0.0, -20.0, 20.0, -20.0, 20.0, plane, true));
    let scene = Scene::build(d).unwrap();
    let s2 = &scene;
    check_against(&scene, 128, move |f| {
        let x = plane_point(s2, f)?;
        // Skip film positions whose ray hits the light sphere first.
        let ray = s2.camera().generate_ray(f, [0.5; 2]);
        let light = ptlab::accel::sphere::SphereGeom {
            center: c,
            radius: r,
        };
        if light.intersect(ray.o, ray.d, f32::INFINITY).is_some() {
            return None;
        }
        let v = c - x;
        let dist2 = v.length_squared();
        let cos = v.y / dist2.sqrt();
        Some(rho * l * r * r * cos / dist2)
    });
}

/// Lambert's polygon formula (Lambert 1760; Arvo 1995, "Applications of Irradiance
/// Tensors"): irradiance at x with normal n from a uniform polygon of radiance L is
/// `E = L/2 · Σ_i Θ_i (n · Γ_i)`, Θ_i the angle subtended by edge i and Γ_i the unit normal
/// of the plane through x and that edge.
fn polygon_irradiance(x: Vec3, n: Vec3, verts: &[Vec3], l: f32) -> f32 {
    let mut e = 0.0;
    for i in 0..verts.len() {
        let a = (verts[i] - x).normalize();
        let b = (verts[(i + 1) % verts.len()] - x).normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        let g = a.cross(b).normalize();
        e += theta * n.dot(g);
    }
    (0.5 * l * e).abs()
}

/// Direct lighting from a downward-facing quad light (two triangles) above a diffuse plane:
/// `Lo(x) = ρ/π · E(x)` with E from Lambert's polygon formula. Exercises triangle
/// area-light sampling, MIS with BSDF sampling, and one-sided emission.
#[test]
fn quad_light_direct_lighting_closed_form() {
    let cam = look_at(Vec3::new(0.0, 3.0, 4.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
    let mut d = empty_scene(48, 48, cam, 50.0, 2);
    let rho = 0.6f32;
    let l = 5.0f32;
    let plane = diffuse(&mut d, Vec3::splat(rho));
    let black = diffuse(&mut d, Vec3::ZERO);
    let mut light = quad_y(1.2, -0.4, 0.5, -0.8, 0.3, black, false);
    let e = emitter(
        &mut d,
        Emitter::Area {
            radiance: Vec3::splat(l),
            shape: AreaShape::triangles(&light.positions, &light.indices),
        },
    );
    light.emitter = Some(e);
    let verts = light.positions.clone();
    d.meshes.push(light);
    d.meshes
        .push(quad_y(0.0, -20.0, 20.0, -20.0, 20.0, plane, true));
    let scene = Scene::build(d).unwrap();
    let s2 = &scene;
    check_against(&scene, 128, move |f| {
        let x = plane_point(s2, f)?;
        let ray = s2.camera().generate_ray(f, [0.5; 2]);
        // Skip film positions that see the light quad (from above: its dark back side).
        let t = (1.2 - ray.o.y) / ray.d.y;
        let q = ray.o + ray.d * t;
        if t > 0.0 && (-0.4..=0.5).contains(&q.x) && (-0.8..=0.3).contains(&q.z) {
            return None;
        }
        Some(rho / std::f32::consts::PI * polygon_irradiance(x, Vec3::Y, &verts, l))
    });
}

/// A point light of intensity I at height h: `Lo(x) = ρ/π · I cosθ / d²` (delta light, no MIS).
#[test]
fn point_light_closed_form() {
    let cam = look_at(Vec3::new(0.0, 3.0, 4.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
    let mut d = empty_scene(48, 48, cam, 50.0, 2);
    let rho = 0.5f32;
    let (p, i) = (Vec3::new(-0.2, 0.8, 0.1), 3.0f32);
    let plane = diffuse(&mut d, Vec3::splat(rho));
    emitter(
        &mut d,
        Emitter::Point {
            position: p,
            intensity: Vec3::splat(i),
        },
    );
    d.meshes
        .push(quad_y(0.0, -20.0, 20.0, -20.0, 20.0, plane, true));
    let scene = Scene::build(d).unwrap();
    let s2 = &scene;
    check_against(&scene, 32, move |f| {
        let x = plane_point(s2, f)?;
        let v = p - x;
        let d2 = v.length_squared();
        Some(rho / std::f32::consts::PI * i * (v.y / d2.sqrt()) / d2)
    });
}

/// A spot light (`src/emitters/spot.cpp`) of intensity I aimed straight down from height
/// h with cutoff 30° and beam width 20°: `Lo(x) = ρ/π · I · falloff(θ) · cosθ / d²`, the
/// falloff 1 inside the beam, linear in θ to 0 at the cutoff (delta light, no MIS). The
/// receiver pixels include the whole cone edge.
#[test]
fn spot_light_closed_form() {
    let cam = look_at(Vec3::new(0.0, 3.0, 4.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
    let mut d = empty_scene(48, 48, cam, 50.0, 2);
    let rho = 0.5f32;
    let (p, i) = (Vec3::new(0.2, 1.5, -0.1), 6.0f32);
    let plane = diffuse(&mut d, Vec3::splat(rho));
    let to_world = ptlab::math::Mat4::from_translation(p)
        * ptlab::math::Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    emitter(
        &mut d,
        Emitter::Spot(ptlab::emitter::spot::Spot::new(
            to_world,
            Vec3::splat(i),
            30.0,
            20.0,
        )),
    );
    d.meshes
        .push(quad_y(0.0, -20.0, 20.0, -20.0, 20.0, plane, true));
    let scene = Scene::build(d).unwrap();
    let s2 = &scene;
    check_against(&scene, 32, move |f| {
        let x = plane_point(s2, f)?;
        let v = p - x;
        let d2 = v.length_squared();
        let cos = v.y / d2.sqrt();
        let theta = cos.acos().to_degrees();
        let falloff = if theta >= 30.0 {
            0.0
        } else if theta <= 20.0 {
            1.0
        } else {
            (30.0 - theta) / 10.0
        };
        Some(rho / std::f32::consts::PI * i * falloff * cos / d2)
    });
}

/// A directional light of irradiance E arriving at angle θ to the normal of a diffuse
/// plane: `Lo = ρ/π · E · cosθ` everywhere on the plane (delta direction, no MIS), with
/// the shadow rays bounded by the fitted bounding sphere (they must not be blocked by
/// nothing, nor reach past it).
#[test]
fn directional_light_closed_form() {
    let cam = look_at(Vec3::new(0.0, 3.0, 4.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
    let mut d = empty_scene(48, 48, cam, 50.0, 2);
    let rho = 0.8f32;
    let e_irr = 2.5f32;
    let dir = Vec3::new(0.4, -1.0, 0.3).normalize();
    let plane = diffuse(&mut d, Vec3::splat(rho));
    emitter(
        &mut d,
        Emitter::Directional(ptlab::emitter::directional::Directional {
            direction: dir,
            irradiance: Vec3::splat(e_irr),
            bsphere_radius: 0.0,
        }),
    );
    d.meshes
        .push(quad_y(0.0, -20.0, 20.0, -20.0, 20.0, plane, true));
    let scene = Scene::build(d).unwrap();
    // Every sample on the plane has the same value, so compare pixels directly.
    let want = rho / std::f32::consts::PI * e_irr * -dir.y;
    let film = render(&scene, &Independent::new(5), 4, 2);
    let mut n = 0;
    for y in 0..film.height {
        for x in 0..film.width {
            if pixel_average(x, y, |f| plane_point(&scene, f).map(|_| 0.0)).is_none() {
                continue;
            }
            let m = film.pixel(x, y).mean()[1] as f32;
            assert!(close(m, want, 1e-5, 0.0), "pixel ({x}, {y}): {m} vs {want}");
            n += 1;
        }
    }
    assert!(n > 1000, "too few receiver pixels ({n})");
}

/// `max_depth = 1` shows emitters only: a lit diffuse plane must be black, the
/// environment visible at its radiance.
#[test]
fn max_depth_one_shows_only_emitters() {
    let cam = look_at(Vec3::new(0.0, 3.0, 4.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
    let mut d = empty_scene(16, 16, cam, 90.0, 1);
    let plane = diffuse(&mut d, Vec3::splat(0.8));
    emitter(
        &mut d,
        Emitter::Constant {
            radiance: Vec3::splat(2.0),
        },
    );
    d.meshes
        .push(quad_y(0.0, -2.0, 2.0, -2.0, 2.0, plane, true));
    let scene = Scene::build(d).unwrap();
    let film = render(&scene, &Independent::new(1), 4, 1);
    let (mut env_px, mut black_px) = (0, 0);
    for y in 0..16 {
        for x in 0..16 {
            let v = film.pixel(x, y).mean()[0];
            if v == 0.0 {
                black_px += 1;
            } else if (v - 2.0).abs() < 1e-6 {
                env_px += 1;
            }
        }
    }
    assert!(black_px > 0 && env_px > 0);
    // Pixels straddling the plane's edge mix both; all others are exactly one of the two.
    assert!(
        black_px + env_px >= 16 * 16 - 32,
        "{black_px} black, {env_px} env"
    );
}
