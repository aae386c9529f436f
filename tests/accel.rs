//! The acceleration backends against each other (issue #15): `wide` (ptlab's 8-wide BVH),
//! `cwbvh` (obvhs) and, with the cargo feature `embree`, Intel Embree 3 find the same closest hits on random rays through random triangle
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

/// Compares two backends on `rays` (the closest hit as the render sees it,
/// [`Accel::closest_traversal`]); panics on the same triangle at different distance or
/// barycentric bits (the surface reconstruction reuses the backend's barycentrics, so the
/// same triangle must give the same surface point in every backend),
/// on different triangles more than 1e-6 relative apart, on occlusion ≠ "a closest hit
/// exists", or on more than `max_edge` rays where one hits and the other not.
fn compare(a: &Accel, b: &Accel, rays: &[TraversalRay], max_edge: usize, what: &str) -> Tally {
    let mut t = Tally::default();
    for r in rays {
        let (x, y) = (a.closest_traversal(r), b.closest_traversal(r));
        assert_eq!(
            x.is_some(),
            a.occluded_raw(r),
            "{what}: {} occluded ≠ closest exists, {r:?}",
            a.backend()
        );
        assert_eq!(
            y.is_some(),
            b.occluded_raw(r),
            "{what}: {} occluded ≠ closest exists, {r:?}",
            b.backend()
        );
        match (x, y) {
            (Some((tx, px, bx)), Some((ty, py, by))) => {
                t.hits += 1;
                if px == py {
                    assert_eq!(
                        tx.to_bits(),
                        ty.to_bits(),
                        "{what}: same triangle, t {tx} vs {ty}"
                    );
                    assert_eq!(
                        bx.map(f32::to_bits),
                        by.map(f32::to_bits),
                        "{what}: same triangle, barycentrics {bx:?} vs {by:?}"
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

/// The barycentrics every backend's closest hit carries (which the surface reconstruction
/// reuses instead of intersecting again) are the hit point's: `(1 − b1 − b2)·p0 + b1·p1 +
/// b2·p2` is `o + t·d` of the ray, on the triangle reported, within rounding — at unit
/// scale and for a soup 1e-5 across (where the BVH works in a power-of-two-scaled copy).
#[test]
fn closest_hits_carry_the_hit_points_barycentrics() {
    use ptlab::accel::Prim;
    use ptlab::math::Ray;
    for size in [1.0f32, 1e-5] {
        let mut rng = SmallRng::seed_from_u64(23);
        let tris: Vec<[Vec3; 3]> = soup(&mut rng, 3000)
            .into_iter()
            .map(|t| t.map(|p| p * size))
            .collect();
        for backend in Backend::available() {
            let a = Accel::build(&tris, Vec::new(), backend).unwrap();
            let (mut hits, mut tight) = (0, 0);
            for r in rays(&mut rng, Vec3::ZERO, Vec3::splat(size), 4000) {
                let ray = Ray::new(r.o, r.d, r.tmax);
                let Some(h) = a.intersect(&ray) else {
                    continue;
                };
                let Prim::Triangle(i) = h.prim else {
                    panic!("only triangles")
                };
                let [p0, p1, p2] = tris[i as usize];
                let [b1, b2] = h.bary;
                assert!(
                    b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 + 1e-6,
                    "{backend}: barycentrics {:?} outside the triangle",
                    h.bary
                );
                let p = p0 * (1.0 - b1 - b2) + p1 * b1 + p2 * b2;
                let err = (p - ray.at(h.t)).length();
                let scale = size + r.o.abs().max_element() + h.t;
                assert!(
                    err <= 1e-3 * scale,
                    "{backend} at size {size}: barycentric point off the ray by {err}, {r:?}"
                );
                // Tight against the triangle's own size, but for grazing rays (whose `t`
                // carries the rounding): swapped or mis-scaled barycentrics miss this.
                let extent = (p1 - p0).length().max((p2 - p0).length());
                tight += usize::from(err <= 1e-3 * extent + 1e-6 * scale);
                hits += 1;
            }
            assert!(hits > 1000, "{backend}: {hits} hits");
            assert!(
                tight * 100 >= hits * 99,
                "{backend} at size {size}: {tight} of {hits} hits tight"
            );
        }
    }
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
    let e = "optix".parse::<Backend>().unwrap_err().to_string();
    assert!(
        e.contains("optix") && e.contains("embree") && e.contains("wide") && e.contains("cwbvh"),
        "{e}"
    );
    assert_eq!(
        Backend::available().contains(&Backend::Embree),
        cfg!(feature = "embree")
    );
}

/// Without the cargo feature, `embree` is refused at build time with a message that says
/// how to get it (not silently replaced by another backend).
#[cfg(not(feature = "embree"))]
#[test]
fn embree_without_feature_is_refused() {
    let tris = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
    let e = Accel::build(&tris, Vec::new(), Backend::Embree)
        .err()
        .expect("embree must be refused without its feature")
        .to_string();
    assert!(e.contains("--features embree"), "{e}");
}

/// An unsupported SIMD path is refused, not silently used.
#[test]
fn unsupported_simd_path_is_refused() {
    let tris = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
    let mut a = Accel::build(&tris, Vec::new(), Backend::Wide).unwrap();
    for p in [
        SimdPath::Avx512,
        SimdPath::Avx2,
        SimdPath::Sse2,
        SimdPath::Scalar,
    ] {
        assert_eq!(
            a.wide_mut().unwrap().set_simd_path(p).is_ok(),
            p.is_supported()
        );
    }
}

/// Embree (cargo feature `embree`) against the pure-Rust backends: on random soups and the
/// project's scenes it finds the same closest triangles as `wide` (same triangle ⇒ same
/// distance bits, since `embree` re-measures Embree's hit with the shared test; another
/// triangle only at a tie within 1e-6), occlusion is "a closest hit exists", and its own
/// distances (Embree's arithmetic, `closest_raw`) are within 32 ulps of `|t| + |o|∞` of
/// the shared test's (all but 1 in 1 000, slivers, within 1e-3). Edge rays may hit in one backend only (Embree's robust test is watertight,
/// Möller–Trumbore's sign test is not), at most 1 in 2 000.
#[cfg(feature = "embree")]
#[test]
fn embree_agrees_with_wide() {
    let mut rng = SmallRng::seed_from_u64(5);
    let mut sets: Vec<(String, Vec<[Vec3; 3]>)> = [1, 9, 1000, 20_000]
        .into_iter()
        .map(|n| (format!("soup {n}"), soup(&mut rng, n)))
        .collect();
    for rel in [
        "data/scenes/cornell-box/scene.xml",
        "data/scenes/features/scene.xml",
        "data/scenes/large-mesh/scene.xml",
    ] {
        if let Some(t) = scene_triangles(rel) {
            sets.push((rel.to_string(), t));
        }
    }
    for (what, tris) in sets {
        let e = Accel::build(&tris, Vec::new(), Backend::Embree).unwrap();
        let w = Accel::build(&tris, Vec::new(), Backend::Wide).unwrap();
        assert!(e.describe().starts_with("embree (3."), "{}", e.describe());
        assert!(e.memory_bytes() > tris.len() * 48, "{}", e.memory_bytes());
        let (lo, hi) = bounds(&tris);
        let rs: Vec<TraversalRay> = rays(&mut rng, lo, hi, 20_000)
            .iter()
            .map(|r| w.traversal_ray(&ptlab::math::Ray::new(r.o, r.d, r.tmax)))
            .collect();
        let t = compare(&e, &w, &rs, rs.len() / 2000, &what);
        eprintln!("{what}: {t:?}");
        if tris.len() >= 1000 {
            assert!(t.hits > rs.len() / 4, "{what}: {t:?}");
        }
        assert!(t.other_prim <= rs.len() / 1000, "{what}: {t:?}");
        // Embree's own distance against the shared test's on the same triangle. Both round
        // `v0 − o`, so the error scales with the coordinates, not with t: within 32 ulps of
        // |t| + |o|∞ but for ill-conditioned slivers (a normal from a cross product of tiny
        // edges), at most 1 in 1 000 hits, and those within 1e-3 of it.
        let (mut near, mut loose) = (0usize, 0usize);
        for r in &rs {
            if let (Some((tr, pr)), Some((tt, pt, _))) = (e.closest_raw(r), e.closest_traversal(r))
            {
                assert_eq!(pr, pt);
                let scale = tt.abs() + r.o.abs().max_element();
                assert!(
                    (tr - tt).abs() <= 1e-3 * scale,
                    "{what}: Embree t {tr} vs shared test {tt}, {r:?}"
                );
                if (tr - tt).abs() <= 4e-6 * scale {
                    near += 1;
                } else {
                    loose += 1;
                }
            }
        }
        eprintln!(
            "{what}: Embree t beyond 32 ulps on {loose} of {} hits",
            near + loose
        );
        assert!(
            loose * 1000 <= near + loose,
            "{what}: {loose} of {} hits",
            near + loose
        );
    }
}

/// Two Embree builds of the same triangles answer every ray with the same bits (closest
/// triangle, distance, occlusion): what every MPI rank, building its own copy, relies on.
#[cfg(feature = "embree")]
#[test]
fn embree_builds_are_deterministic() {
    let mut rng = SmallRng::seed_from_u64(6);
    let mut sets = vec![soup(&mut rng, 50_000)];
    if let Some(t) = scene_triangles("data/scenes/features/scene.xml") {
        sets.push(t);
    }
    for tris in sets {
        let a = Accel::build(&tris, Vec::new(), Backend::Embree).unwrap();
        let b = Accel::build(&tris, Vec::new(), Backend::Embree).unwrap();
        let (lo, hi) = bounds(&tris);
        for r in rays(&mut rng, lo, hi, 20_000) {
            let bits = |x: Option<(f32, u32)>| x.map(|(t, p)| (t.to_bits(), p));
            assert_eq!(bits(a.closest_raw(&r)), bits(b.closest_raw(&r)), "{r:?}");
            let bits3 = |x: Option<(f32, u32, [f32; 2])>| {
                x.map(|(t, p, b)| (t.to_bits(), p, b.map(f32::to_bits)))
            };
            assert_eq!(
                bits3(a.closest_traversal(&r)),
                bits3(b.closest_traversal(&r))
            );
            assert_eq!(a.occluded_raw(&r), b.occluded_raw(&r), "{r:?}");
        }
    }
}

/// Rays as a stream kernel batches them: runs of jittered camera rays through one pixel,
/// runs from one surface point in random directions, random rays, some with a finite
/// `tmax`, in world space.
fn batch_rays(rng: &mut SmallRng, lo: Vec3, hi: Vec3, n: usize) -> Vec<ptlab::math::Ray> {
    let ext = hi - lo;
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let run = rng.random_range(1..24);
        let kind = rng.random_range(0..3);
        let o = rand_vec(rng, lo - ext * 0.3, hi + ext * 0.3);
        let target = rand_vec(rng, lo, hi);
        for _ in 0..run {
            let (o, d) = match kind {
                0 => (o, (target + ext * 0.002 * rand_dir(rng) - o).normalize()),
                1 => (target, rand_dir(rng)),
                _ => {
                    let o = rand_vec(rng, lo - ext * 0.2, hi + ext * 0.2);
                    (o, (rand_vec(rng, lo, hi) - o).normalize())
                }
            };
            let tmax = if rng.random::<f32>() < 0.3 {
                rng.random_range(0.0..1.5) * ext.max_element()
            } else {
                f32::INFINITY
            };
            out.push(ptlab::math::Ray::new(o, d, tmax));
        }
    }
    out.truncate(n);
    out
}

/// A closed-looking, watertight-meshed terrain: an `n`×`n` grid of quads over `[0, 1]²`,
/// each split into two triangles along an alternating diagonal, heights from a few sines
/// (so neighbouring triangles are not coplanar), with every vertex shared by up to six
/// triangles — and a fan of tiny triangles (1e-5 to 1e-3 across) around one vertex.
fn terrain(n: usize) -> Vec<[Vec3; 3]> {
    let h = |i: usize, j: usize| {
        let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
        Vec3::new(
            x,
            y,
            0.1 * (7.0 * x).sin() * (5.0 * y).cos() + 0.05 * (19.0 * x * y).sin(),
        )
    };
    let mut out = Vec::with_capacity(2 * n * n + 64);
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (h(i, j), h(i + 1, j), h(i + 1, j + 1), h(i, j + 1));
            if (i + j) % 2 == 0 {
                out.extend([[a, b, c], [a, c, d]]);
            } else {
                out.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    let c = h(n / 2, n / 2) + Vec3::new(0.0, 0.0, 0.02);
    for k in 0..64 {
        let s = 10f32.powf(-5.0 + 2.0 * (k % 8) as f32 / 7.0);
        let (a0, a1) = (k as f32 * 0.098, (k + 1) as f32 * 0.098);
        let p = |a: f32| c + Vec3::new(a.cos(), a.sin(), 0.3) * s;
        out.push([c, p(a0), p(a1)]);
    }
    out
}

/// Rays aimed exactly at the triangles' shared features, as a stream kernel batches them:
/// runs of up to 32 rays from one origin (a camera, or a point on the surface above it) at
/// vertices, edge midpoints and points along edges of random triangles (the rays a
/// watertight test splits between neighbours, where two triangles tie), the target's
/// neighbours in the run, some with a `tmax` ending at or just before the target.
fn edge_rays(rng: &mut SmallRng, tris: &[[Vec3; 3]], n: usize) -> Vec<ptlab::math::Ray> {
    let (lo, hi) = bounds(tris);
    let ext = hi - lo;
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let o = if rng.random::<bool>() {
            rand_vec(rng, lo - ext * 0.3, hi + ext * 0.3) + Vec3::new(0.0, 0.0, ext.max_element())
        } else {
            let t = tris[rng.random_range(0..tris.len())];
            (t[0] + t[1] + t[2]) / 3.0 + Vec3::new(0.0, 0.0, 1e-3)
        };
        let first = rng.random_range(0..tris.len());
        for k in 0..rng.random_range(1..=32) {
            let t = tris[(first + k * rng.random_range(1..4)) % tris.len()];
            let (a, b) = (t[k % 3], t[(k + 1) % 3]);
            let target = match rng.random_range(0..4) {
                0 => a,
                1 => (a + b) * 0.5,
                2 => a + (b - a) * rng.random::<f32>(),
                _ => a + (b - a) * 0.25,
            };
            let d = (target - o).normalize();
            if !d.is_finite() {
                continue;
            }
            let dist = (target - o).length();
            let tmax = match rng.random_range(0..6) {
                0 => dist,
                1 => dist * 0.999,
                _ => f32::INFINITY,
            };
            out.push(ptlab::math::Ray::new(o, d, tmax));
        }
    }
    out.truncate(n);
    out
}

/// The batch seams give the per-ray answers bit for bit (distance bits, primitive,
/// barycentric bits; occlusion) for every backend, every `wide` SIMD path, batches of any
/// length (0 to 70, so full packets, remainders and single rays; and 256, the stream
/// kernel's batch), on a triangle soup with spheres and cylinders (which shorten and block
/// rays before the packet), on a terrain mesh with rays aimed at its shared vertices and
/// edges and at tiny triangles (where Embree's packet and single-ray kernels could pick
/// different neighbours), and on the Cornell box's geometry. Each ray is queried in two
/// different batch partitions, so with different packet mates.
#[test]
fn batch_queries_equal_single_queries_bit_for_bit() {
    use ptlab::accel::Hit;
    use ptlab::accel::cylinder::CylinderGeom;
    use ptlab::accel::sphere::SphereGeom;
    let mut rng = SmallRng::seed_from_u64(43);
    let soup_tris = soup(&mut rng, 3000);
    let spheres: Vec<SphereGeom> = (0..24)
        .map(|_| SphereGeom {
            center: rand_vec(&mut rng, Vec3::ZERO, Vec3::ONE),
            radius: rng.random_range(0.01..0.08),
        })
        .collect();
    let cylinders: Vec<CylinderGeom> = (0..3)
        .map(|_| CylinderGeom {
            to_object: ptlab::math::Mat4::from_translation(-rand_vec(
                &mut rng,
                Vec3::ZERO,
                Vec3::ONE,
            )),
            radius: 0.05,
            length: 0.5,
        })
        .collect();
    let mut sets = vec![
        (soup_tris.clone(), spheres, cylinders, false),
        (soup_tris, vec![], vec![], false),
        (terrain(48), vec![], vec![], true),
    ];
    if let Some(t) = scene_triangles("data/scenes/cornell-box/scene.xml") {
        sets.push((t.clone(), vec![], vec![], false));
        sets.push((t, vec![], vec![], true));
    }
    let key = |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.prim, h.bary.map(f32::to_bits)));
    for (tris, sph, cyl, at_edges) in sets {
        let (lo, hi) = bounds(&tris);
        let rays = if at_edges {
            edge_rays(&mut rng, &tris, 6000)
        } else {
            batch_rays(&mut rng, lo, hi, 3000)
        };
        for backend in Backend::available() {
            let mut a =
                Accel::build_with_cylinders(tris.clone(), sph.clone(), cyl.clone(), backend)
                    .unwrap();
            let paths = if backend == Backend::Wide {
                SimdPath::available()
            } else {
                vec![SimdPath::Scalar]
            };
            for path in paths {
                if let Some(w) = a.wide_mut() {
                    w.set_simd_path(path).unwrap();
                }
                let (mut done, mut hits) = (0, 0);
                while done < 2 * rays.len() {
                    // First pass: consecutive batches of 0..=70 rays; second: up to 256 (the
                    // stream kernel's batch) from random starts, so other packet mates.
                    let (i, n) = if done < rays.len() {
                        (done, rng.random_range(0..=70).min(rays.len() - done))
                    } else {
                        let i = rng.random_range(0..rays.len());
                        (i, (rays.len() - i).min(256))
                    };
                    let batch = &rays[i..i + n];
                    let mut got = vec![None; n];
                    let mut occ = vec![false; n];
                    a.intersect_many(batch, &mut got);
                    a.occluded_many(batch, &mut occ);
                    for (k, r) in batch.iter().enumerate() {
                        let want = a.intersect(r);
                        assert_eq!(key(&got[k]), key(&want), "{backend} {path:?} {r:?}");
                        assert_eq!(occ[k], a.occluded(r), "{backend} {path:?} {r:?}");
                        hits += usize::from(want.is_some());
                    }
                    done += n.max(1);
                }
                assert!(hits > 300, "{backend} {path:?}: {hits} hits");
            }
        }
    }
}
