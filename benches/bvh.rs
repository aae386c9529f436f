//! The acceleration structure's two costs.
//!
//! * `bvh_build/large-mesh/{cwbvh,wide}`: building each backend's BVH (`cwbvh`: obvhs PLOC,
//!   `medium_build`, rayon; `wide`: eight parts, each a binned SAH binary BVH collapsed to
//!   8-wide nodes) over the `large-mesh` terrain's 1 005 362 triangles, as
//!   [`Scene::build_with`] does.
//! * `render_vs_triangles/N`: rendering one fixed view of one smooth height field tessellated
//!   into N = 10 k … 4 M triangles (same camera, pixel count, lighting, sample count). With a
//!   BVH a ray visits O(log N) nodes, so the time per sample should grow about linearly in
//!   log N — a constant step per ×4 in N — rather than in N (Wald & Havran 2006, "On
//!   building fast kd-trees for ray tracing, and on doing that in O(N log N)"; pbrt-v4 §7.3).
//!   The step is larger where the tree stops fitting in the caches.
//!
//! Geometry and BVHs are built once outside the timed loops; the sweep prints each size's
//! build time (one build, so indicative only) to stderr.

use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use ptlab::accel::{Accel, Backend};
use ptlab::emitter::Emitter;
use ptlab::film::{PixelAccum, Rect};
use ptlab::kernel::{self, KernelStats};
use ptlab::math::Vec3;
use ptlab::sampler::{SamplerConfig, build};
use ptlab::scene::{Scene, builder, load};
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

/// Triangle counts of the sweep: ×4 steps from 10 k, ending at 4 M.
const SWEEP: [u32; 6] = [10_000, 40_000, 160_000, 640_000, 2_560_000, 4_000_000];
const RES: u32 = 64;
const SPP: u32 = 1;

fn bvh_build(c: &mut Criterion) {
    let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenes/large-mesh/scene.xml");
    let desc = match load(&xml, &[]) {
        Ok(d) => d,
        Err(e) => {
            eprintln!(
                "bvh_build/large-mesh: skipped, the scene does not load ({e}); \
                 `cargo run --release --bin gen-scenes -- --only large-mesh` generates it"
            );
            return;
        }
    };
    // World-space vertex triples, gathered as Scene::build gathers them.
    let tris: Vec<[Vec3; 3]> = desc
        .meshes
        .iter()
        .flat_map(|m| m.indices.iter().map(|t| t.map(|i| m.positions[i as usize])))
        .collect();
    let mut g = c.benchmark_group("bvh_build");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(tris.len() as u64));
    for backend in Backend::ALL {
        g.bench_function(BenchmarkId::new("large-mesh", backend.name()), |b| {
            b.iter(|| black_box(Accel::build(black_box(&tris), Vec::new(), backend).unwrap()))
        });
    }
    g.finish();
}

/// Smooth rolling hills: the same surface at every tessellation.
fn hills(x: f32, z: f32) -> f32 {
    0.5 * (1.3 * x).sin() * (1.1 * z).cos() + 0.2 * (2.9 * x + 1.7 * z).sin()
}

/// A diffuse height field of about `triangles` triangles under a constant sky, seen from
/// above at an angle so most pixels hit the mesh and paths bounce between hills.
fn heightfield_scene(triangles: u32) -> Scene {
    let n = ((triangles as f64 / 2.0).sqrt().round() as u32).max(1);
    let cam = builder::look_at(
        Vec3::new(0.0, 3.0, 5.0),
        Vec3::new(0.0, 0.0, -0.5),
        Vec3::new(0.0, 1.0, 0.0),
    );
    let mut desc = builder::empty_scene(RES, RES, cam, 50.0, 8);
    let grey = builder::diffuse(&mut desc, Vec3::splat(0.6));
    builder::emitter(
        &mut desc,
        Emitter::Constant {
            radiance: Vec3::splat(1.0),
        },
    );
    desc.meshes.push(builder::heightfield(n, 5.0, hills, grey));
    Scene::build(desc).expect("height field scene builds")
}

fn render_vs_triangles(c: &mut Criterion) {
    let sampler = build(&SamplerConfig::named("independent")).expect("independent sampler");
    let rect = Rect::new(0, 0, RES, RES);
    let mut film = vec![PixelAccum::default(); rect.area() as usize];
    let mut g = c.benchmark_group("render_vs_triangles");
    g.measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements((RES * RES * SPP) as u64));
    for target in SWEEP {
        let t0 = Instant::now();
        let scene = heightfield_scene(target);
        let tris = scene.triangle_count();
        eprintln!(
            "render_vs_triangles: {tris} triangles, scene build {:.3} s (BVH {:.3} s)",
            t0.elapsed().as_secs_f64(),
            scene.bvh_build_time().as_secs_f64()
        );
        g.bench_with_input(BenchmarkId::from_parameter(tris), &scene, |b, scene| {
            b.iter(|| {
                film.fill(PixelAccum::default());
                let mut stats = KernelStats::default();
                kernel::render_rect(scene, &sampler, rect, 0..SPP, &mut film, &mut stats);
                black_box(stats)
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(10);
    targets = bvh_build, render_vs_triangles
}
criterion_main!(benches);
