//! Filter importance sampling of the film (`film::filter::FilmSampler`) against the
//! reconstruction filters' own profiles (Mitsuba 3's `tent` and `gaussian`).
//!
//! Property held: film positions drawn for a pixel are distributed as the normalised
//! separable filter `f(x − cₓ)·f(y − c_y)` restricted to the film (the pixel-weight
//! density Mitsuba's splatting integrates against), by a χ² test on a 2D grid over the
//! support at significance 0.01 (Šidák-corrected over the test count); the expected counts
//! integrate the analytic profile (`Filter::eval`) by Simpson's rule, independently of the
//! sampler's tabulation.

mod common;

use common::chi2::chi2_sf;
use common::{rng, u2};
use ptlab::film::filter::{FilmSampler, Filter};

/// ∫ f over [a, b] by composite Simpson (the profile is smooth between its kinks; the
/// bins put a node at every kink of `tent`).
fn integrate(f: &Filter, a: f64, b: f64) -> f64 {
    let n = 64;
    let h = (b - a) / n as f64;
    let mut s = f.eval(a) + f.eval(b);
    for i in 1..n {
        s += f.eval(a + h * i as f64) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// χ² of `n` samples of pixel `pixel` on a `w × h` film, `bins × bins` cells over the
/// filter's support around the pixel centre; returns the p-value.
fn chi2_pixel(filter: Filter, pixel: [u32; 2], w: u32, h: u32, bins: usize, n: usize) -> f64 {
    let s = FilmSampler::new(filter);
    let r = filter.radius();
    let c = [pixel[0] as f64 + 0.5, pixel[1] as f64 + 0.5];
    let edges = |ax: usize| -> Vec<f64> {
        (0..=bins)
            .map(|i| c[ax] - r + 2.0 * r * i as f64 / bins as f64)
            .collect()
    };
    let (ex, ey) = (edges(0), edges(1));
    let mut counts = vec![0u64; bins * bins];
    let mut g = rng(0x5eed ^ pixel[0] as u64 ^ (pixel[1] as u64) << 16);
    for _ in 0..n {
        let p = s.position(pixel, u2(&mut g), w, h);
        let (x, y) = (p.x as f64, p.y as f64);
        assert!(
            (0.0..w as f64).contains(&x) && (0.0..h as f64).contains(&y),
            "sample off the film: {p:?}"
        );
        let bx = (((x - ex[0]) / (2.0 * r) * bins as f64) as usize).min(bins - 1);
        let by = (((y - ey[0]) / (2.0 * r) * bins as f64) as usize).min(bins - 1);
        counts[by * bins + bx] += 1;
    }
    // Expected: the separable profile restricted to the film, normalised.
    let axis = |e: &[f64], ci: f64, size: f64| -> Vec<f64> {
        (0..bins)
            .map(|i| {
                let (a, b) = (e[i].max(0.0), e[i + 1].min(size));
                if b <= a {
                    0.0
                } else {
                    integrate(&filter, a - ci, b - ci)
                }
            })
            .collect()
    };
    let (wx, wy) = (axis(&ex, c[0], w as f64), axis(&ey, c[1], h as f64));
    let (zx, zy): (f64, f64) = (wx.iter().sum(), wy.iter().sum());
    let mut cells: Vec<(f64, u64)> = Vec::new();
    for j in 0..bins {
        for i in 0..bins {
            let e = n as f64 * wx[i] / zx * wy[j] / zy;
            let k = counts[j * bins + i];
            if e == 0.0 {
                assert_eq!(
                    k, 0,
                    "{k} samples in a cell of zero filter weight ({i}, {j})"
                );
                continue;
            }
            cells.push((e, k));
        }
    }
    // Pool cells with expected count < 5 (smallest first), as Mitsuba's chi2.py.
    cells.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    let (mut stat, mut dof, mut pool_e, mut pool_k) = (0.0, 0usize, 0.0, 0u64);
    for (e, k) in cells {
        if e < 5.0 || pool_e > 0.0 && pool_e < 5.0 {
            pool_e += e;
            pool_k += k;
            if pool_e >= 5.0 {
                stat += (pool_k as f64 - pool_e).powi(2) / pool_e;
                dof += 1;
                pool_e = 0.0;
                pool_k = 0;
            }
            continue;
        }
        stat += (k as f64 - e).powi(2) / e;
        dof += 1;
    }
    if pool_e > 0.0 {
        stat += (pool_k as f64 - pool_e).powi(2) / pool_e;
        dof += 1;
    }
    chi2_sf(stat, (dof - 1) as f64)
}

const CASES: usize = 5;

fn alpha() -> f64 {
    1.0 - (1.0f64 - 0.01).powf(1.0 / CASES as f64)
}

fn check(filter: Filter, pixel: [u32; 2], w: u32, h: u32) {
    let p = chi2_pixel(filter, pixel, w, h, 24, 1_000_000);
    assert!(p > alpha(), "{filter:?} pixel {pixel:?}: χ² p = {p:.3e}");
}

#[test]
fn gaussian_interior_pixel_follows_the_filter() {
    check(Filter::Gaussian { stddev: 0.5 }, [10, 10], 20, 20);
}

#[test]
fn gaussian_corner_pixel_follows_the_filter_truncated_to_the_film() {
    check(Filter::Gaussian { stddev: 0.5 }, [0, 19], 20, 20);
}

#[test]
fn wide_gaussian_follows_the_filter() {
    check(Filter::Gaussian { stddev: 1.25 }, [3, 8], 16, 16);
}

#[test]
fn tent_interior_pixel_follows_the_filter() {
    check(Filter::Tent { radius: 1.0 }, [5, 5], 10, 10);
}

#[test]
fn tent_edge_pixel_follows_the_filter_truncated_to_the_film() {
    check(Filter::Tent { radius: 1.5 }, [9, 4], 10, 10);
}

/// The test has teeth: a sampler of the *untruncated* profile shifted by a tenth of a
/// pixel is rejected (the sampler under test would need to be that wrong to pass it).
#[test]
fn a_shifted_profile_is_rejected() {
    // Same machinery, but the expected counts are for a filter centred 0.1 px away: use
    // an interior pixel and compare against the neighbour-offset profile by asking for a
    // sub-pixel-shifted film (pixel centres move by 0.1 when the film origin does).
    let filter = Filter::Tent { radius: 1.0 };
    let s = FilmSampler::new(filter);
    let n = 200_000;
    let bins = 16;
    let mut counts = vec![0u64; bins];
    let mut g = rng(9);
    for _ in 0..n {
        let p = s.position([5, 5], u2(&mut g), 10, 10);
        let x = p.x as f64 - 5.5 + 0.1;
        let b = (((x + 1.0) / 2.0 * bins as f64).floor() as i64).clamp(0, bins as i64 - 1);
        counts[b as usize] += 1;
    }
    let z = integrate(&filter, -1.0, 1.0);
    let mut stat = 0.0;
    for (i, &k) in counts.iter().enumerate() {
        let a = -1.0 + 2.0 * i as f64 / bins as f64;
        let e = n as f64 * integrate(&filter, a, a + 2.0 / bins as f64) / z;
        stat += (k as f64 - e).powi(2) / e.max(1.0);
    }
    assert!(
        chi2_sf(stat, (bins - 1) as f64) < 1e-6,
        "a 0.1 px shift went unnoticed"
    );
}

/// A rendered image against an analytic one: a black half-plane in front of a constant
/// environment of radiance 1 (`max_depth` 1) puts a vertical step edge at film x ≈ 11.2.
/// Mitsuba's splatting film converges to `∫ f(x − c) [ray through x escapes] dx / ∫ f`
/// with the filter truncated to the film; so must the filter-importance-sampled render.
/// Held, per pixel: pixels whose support misses the edge are exactly 0 or 1, the others
/// within 4.5σ of the analytic value (σ of a Bernoulli mean); and the test has teeth: the
/// box-filter value is more than 8σ away from the render at some pixel next to the edge.
fn step_edge_image(filter: Filter) {
    use common::{diffuse, emitter, empty_scene, look_at, quad, render};
    use ptlab::emitter::Emitter;
    use ptlab::math::{Vec2, Vec3};
    use ptlab::sampler::Independent;
    use ptlab::scene::Scene;
    let (w, h, spp) = (24u32, 4u32, 4096u32);
    let cam = look_at(Vec3::ZERO, Vec3::Z, Vec3::Y);
    let mut d = empty_scene(w, h, cam, 90.0, 1);
    d.film.filter = filter;
    let black = diffuse(&mut d, Vec3::ZERO);
    emitter(
        &mut d,
        Emitter::Constant {
            radiance: Vec3::ONE,
        },
    );
    let edge = 0.13f32;
    d.meshes.push(quad(
        [
            Vec3::new(edge, -50.0, 2.0),
            Vec3::new(50.0, -50.0, 2.0),
            Vec3::new(50.0, 50.0, 2.0),
            Vec3::new(edge, 50.0, 2.0),
        ],
        black,
        None,
    ));
    let scene = Scene::build(d).unwrap();
    // Whether the camera ray through film x (any y: the edge is vertical) escapes.
    let escapes = |x: f64| {
        let r = scene
            .camera()
            .generate_ray(Vec2::new(x as f32, h as f32 * 0.5), [0.5; 2]);
        let t = (2.0 - r.o.z) / r.d.z;
        r.o.x + r.d.x * t < edge
    };
    let expected = |px: u32, f: Filter| -> f64 {
        let c = px as f64 + 0.5;
        let r = f.radius();
        let (a, b) = ((-r).max(-c), r.min(w as f64 - c));
        let n = 40_000;
        let dx = (b - a) / n as f64;
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..n {
            let x = a + dx * (i as f64 + 0.5);
            let wgt = f.eval(x);
            den += wgt;
            if escapes(c + x) {
                num += wgt;
            }
        }
        num / den
    };
    let film = render(&scene, &Independent::new(17), spp, 2);
    let mut teeth = 0.0f64;
    for px in 0..w {
        let e = expected(px, filter);
        let e_box = expected(px, Filter::Box);
        for py in 0..h {
            let m = film.pixel(px, py).mean()[1];
            if e == 0.0 || e == 1.0 {
                assert_eq!(m, e, "pixel ({px}, {py}) outside the edge's reach");
                continue;
            }
            let sigma = (e * (1.0 - e) / spp as f64).sqrt();
            assert!(
                (m - e).abs() < 4.5 * sigma,
                "{filter:?} pixel ({px}, {py}): {m} vs analytic {e} (σ {sigma:.2e})"
            );
            teeth = teeth.max((m - e_box).abs() / sigma);
        }
    }
    assert!(
        teeth > 8.0,
        "{filter:?}: the box filter's image is only {teeth:.1}σ away"
    );
}

#[test]
fn gaussian_step_edge_matches_the_analytic_image() {
    step_edge_image(Filter::Gaussian { stddev: 0.5 });
}

#[test]
fn tent_step_edge_matches_the_analytic_image() {
    step_edge_image(Filter::Tent { radius: 1.5 });
}
