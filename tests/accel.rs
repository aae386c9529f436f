//! The acceleration backends against each other (issue #15): `wide` (ptlab's 8-wide BVH)
//! and `cwbvh` (obvhs) find the same closest hits on random rays through random triangle
//! soups and the project's scenes; occlusion is "a closest hit exists" for both; `wide`'s
//! SIMD paths (AVX2, SSE2, scalar) give bit-identical results; and `wide` agrees with a
//! brute-force loop over all triangles.
//!
//! Both backends use the same triangle arithmetic, so where both report a hit on the same
//! triangle the distances are bit-identical; they may report different triangles only
//! where two are hit at (almost) the same distance — a ray through a shared edge — so a
//! different triangle is accepted only with `t` equal to 1e-6 relative.

use ptlab::accel::wide::SimdPath;
use ptlab::accel::{Accel, Backend, TraversalRay};
use ptlab::math::Vec3;
use ptlab::scene::load;
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use std::path::Path;

fn rand_vec(rng: &mut SmallRng, lo: Vec3, hi: Vec3) -> Vec3 {
    Vec3::new(
        rng.random_range(lo.x..=hi.x),
        rng.random_range(lo.y..=hi.y),
        rng.random_range(lo.z..=hi.z),
    )
}

fn rand_dir(rng: &mut SmallRng) -> Vec3 {
    loop {
        let v = rand_vec(rng, Vec3::splat(-1.0), Vec3::splat(1.0));
        let l = v.length_squared();
        if l > 1e-4 && l <= 1.0 {
            return v / l.sqrt();
        }
    }
}

/// `n` triangles of random size (tiny to a third of the box) scattered in the unit cube.
fn soup(rng: &mut SmallRng, n: usize) -> Vec<[Vec3; 3]> {
    (0..n)
        .map(|_| {
            let c = rand_vec(rng, Vec3::ZERO, Vec3::ONE);
            let s = 10f32.powf(rng.random_range(-3.0..-0.5));
            [0; 3].map(|_| c + rand_vec(rng, Vec3::splat(-s), Vec3::splat(s)))
        })
        .collect()
}

/// Rays from around the bounds `lo..hi` towards random points in them (so most hit), and
/// some with axis-aligned directions (zero direction components), finite and infinite
/// `tmax`.
fn rays(rng: &mut SmallRng, lo: Vec3, hi: Vec3, n: usize) -> Vec<TraversalRay> {
    let ext = hi - lo;
    (0..n)
        .map(|i| {
            let o = rand_vec(rng, lo - ext * 0.2, hi + ext * 0.2);
            let d = if i % 10 == 0 {
                let mut d = Vec3::ZERO;
                d[i % 3] = if rng.random::<bool>() { 1.0 } else { -1.0 };
                d
            } else if i % 3 == 0 {
                rand_dir(rng)
            } else {
                (rand_vec(rng, lo, hi) - o).normalize()
            };
            let tmax = if i % 4 == 0 {
                rng.random_range(0.0..2.0) * ext.max_element()
            } else {
                f32::INFINITY
            };
            TraversalRay { o, d, tmax }
        })
        .collect()
}

#[derive(Debug, Default)]
struct Tally {
    hits: usize,
    hit_miss_differs: usize,
    other_prim: usize,
}

/// Compares `wide` and `cwbvh` on `rays`; panics on a hit whose distance differs by more
/// than 1e-6 relative, or on more than `max_edge` rays where one hits and the other not.
fn compare(a: &Accel, b: &Accel, rays: &[TraversalRay], max_edge: usize, what: &str) -> Tally {
    let mut t = Tally::default();
    for r in rays {
        let (x, y) = (a.closest_raw(r), b.closest_raw(r));
        assert_eq!(
            x.is_some(),
            a.occluded_raw(r),
            "{what}: wide occluded ≠ closest exists, {r:?}"
        );
        assert_eq!(
            y.is_some(),
            b.occluded_raw(r),
            "{what}: cwbvh occluded ≠ closest exists, {r:?}"
        );
        match (x, y) {
            (Some((tx, px)), Some((ty, py))) => {
                t.hits += 1;
                if px == py {
                    assert_eq!(
                        tx.to_bits(),
                        ty.to_bits(),
                        "{what}: same triangle, t {tx} vs {ty}"
                    );
                } else {
                    t.other_prim += 1;
                    assert!(
                        (tx - ty).abs() <= 1e-6 * tx.abs().max(ty.abs()),
                        "{what}: triangles {px} vs {py} at t {tx} vs {ty}, {r:?}"
                    );
                }
            }
            (None, None) => {}
            _ => t.hit_miss_differs += 1,
        }
    }
    assert!(
        t.hit_miss_differs <= max_edge,
        "{what}: {} of {} rays hit in one backend only",
        t.hit_miss_differs,
        rays.len()
    );
    t
}

fn both(tris: &[[Vec3; 3]]) -> (Accel, Accel) {
    (
        Accel::build(tris, Vec::new(), Backend::Wide).unwrap(),
        Accel::build(tris, Vec::new(), Backend::Cwbvh).unwrap(),
    )
}

/// Random soups of 1 … 20 000 triangles: the backends agree on every ray (hit or miss,
/// triangle, distance), and at least half the rays hit, so the agreement is not vacuous.
#[test]
fn wide_agrees_with_cwbvh_on_random_soups() {
    let mut rng = SmallRng::seed_from_u64(1);
    for n in [1, 2, 7, 9, 64, 1000, 20_000] {
        let tris = soup(&mut rng, n);
        let (w, c) = both(&tris);
        let rs = rays(&mut rng, Vec3::ZERO, Vec3::ONE, 20_000);
        let t = compare(&w, &c, &rs, rs.len() / 10_000, &format!("soup {n}"));
        if n >= 1000 {
            assert!(t.hits > rs.len() / 2, "soup {n}: {t:?}");
        }
        assert!(t.other_prim <= rs.len() / 1000, "soup {n}: {t:?}");
    }
}

/// `wide` against brute force over every triangle with the same triangle test (obvhs'
/// `RtTriangle`, which `wide`'s test equals bit for bit): the same nearest distance on
/// every ray, so traversal never culls a box it should enter.
#[test]
fn wide_matches_brute_force() {
    use glam::Vec3A;
    use obvhs::rt_triangle::RtTriangle;
    let mut rng = SmallRng::seed_from_u64(2);
    let tris = soup(&mut rng, 3000);
    let w = Accel::build(&tris, Vec::new(), Backend::Wide).unwrap();
    let rt: Vec<RtTriangle> = tris
        .iter()
        .map(|t| RtTriangle::new(t[0].into(), t[1].into(), t[2].into()))
        .collect();
    let mut hits = 0;
    for r in rays(&mut rng, Vec3::ZERO, Vec3::ONE, 5000) {
        let ray = obvhs::ray::Ray::new(Vec3A::from(r.o), Vec3A::from(r.d), 0.0, r.tmax);
        let best = rt
            .iter()
            .map(|t| t.intersect(&ray))
            .filter(|&t| t < r.tmax)
            .fold(f32::INFINITY, f32::min);
        let got = w.closest_raw(&r).map(|h| h.0);
        assert_eq!(
            got.map(f32::to_bits),
            best.is_finite().then_some(best.to_bits()),
            "{r:?}"
        );
        hits += usize::from(got.is_some());
    }
    assert!(hits > 1000, "{hits}");
}

fn scene_triangles(rel: &str) -> Option<Vec<[Vec3; 3]>> {
    let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    let desc = match load(&xml, &[]) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{rel}: skipped ({e})");
            return None;
        }
    };
    Some(
        desc.meshes
            .iter()
            .flat_map(|m| m.indices.iter().map(|t| t.map(|i| m.positions[i as usize])))
            .collect(),
    )
}

fn bounds(tris: &[[Vec3; 3]]) -> (Vec3, Vec3) {
    tris.iter().flatten().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// The project's scenes (closed Cornell box, the feature scene, the 1 M-triangle terrain):
/// the backends agree on random rays, in the scenes' own space (`traversal_ray`).
#[test]
fn wide_agrees_with_cwbvh_on_project_scenes() {
    let mut rng = SmallRng::seed_from_u64(3);
    for rel in [
        "data/scenes/cornell-box/scene.xml",
        "data/scenes/features/scene.xml",
        "data/scenes/large-mesh/scene.xml",
    ] {
        let Some(tris) = scene_triangles(rel) else {
            continue;
        };
        let (w, c) = both(&tris);
        let (lo, hi) = bounds(&tris);
        let rs: Vec<TraversalRay> = rays(&mut rng, lo, hi, 30_000)
            .iter()
            .map(|r| w.traversal_ray(&ptlab::math::Ray::new(r.o, r.d, r.tmax)))
            .collect();
        let t = compare(&w, &c, &rs, rs.len() / 10_000, rel);
        assert!(t.hits > rs.len() / 4, "{rel}: {t:?}");
        assert!(t.other_prim <= rs.len() / 1000, "{rel}: {t:?}");
    }
}

/// Every SIMD path this CPU supports gives the same closest hit (distance bits and
/// triangle) and occlusion as the scalar path on every ray: which path runs cannot change
/// an image.
#[test]
fn wide_simd_paths_are_bit_identical() {
    let mut rng = SmallRng::seed_from_u64(4);
    let mut sets = vec![soup(&mut rng, 5000)];
    if let Some(t) = scene_triangles("data/scenes/features/scene.xml") {
        sets.push(t);
    }
    let paths = SimdPath::available();
    assert!(paths.contains(&SimdPath::Scalar));
    for tris in sets {
        let (lo, hi) = bounds(&tris);
        let mut accels: Vec<Accel> = paths
            .iter()
            .map(|&p| {
                let mut a = Accel::build(&tris, Vec::new(), Backend::Wide).unwrap();
                a.wide_mut().unwrap().set_simd_path(p).unwrap();
                assert_eq!(a.describe(), format!("wide ({})", p.name()));
                a
            })
            .collect();
        let scalar = accels.pop().unwrap();
        for r in rays(&mut rng, lo, hi, 20_000) {
            let want = scalar.closest_raw(&r).map(|(t, p)| (t.to_bits(), p));
            for (a, p) in accels.iter().zip(&paths) {
                assert_eq!(
                    a.closest_raw(&r).map(|(t, p)| (t.to_bits(), p)),
                    want,
                    "{p:?} {r:?}"
                );
                assert_eq!(a.occluded_raw(&r), scalar.occluded_raw(&r), "{p:?} {r:?}");
            }
        }
    }
}

/// The backend names parse and print, and an unknown one is refused with the choices.
#[test]
fn backend_names() {
    for b in Backend::ALL {
        assert_eq!(b.name().parse::<Backend>().unwrap(), b);
    }
    let e = "embree".parse::<Backend>().unwrap_err().to_string();
    assert!(
        e.contains("embree") && e.contains("wide") && e.contains("cwbvh"),
        "{e}"
    );
}

/// An unsupported SIMD path is refused, not silently used.
#[test]
fn unsupported_simd_path_is_refused() {
    let tris = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
    let mut a = Accel::build(&tris, Vec::new(), Backend::Wide).unwrap();
    for p in [SimdPath::Avx2, SimdPath::Sse2, SimdPath::Scalar] {
        assert_eq!(
            a.wide_mut().unwrap().set_simd_path(p).is_ok(),
            p.is_supported()
        );
    }
}
