//! Kernel throughput: camera samples per second of the path-tracing kernel on each data
//! scene, one thread, the independent sampler, `max_depth` 8 (the references' setting).
//!
//! What is timed is [`kernel::render_rect`] over the whole image for a fixed sample range:
//! no scheduler, no threads, no film output, so the figure is the kernel's own (path
//! tracing, BSDF and emitter sampling, BVH traversal). Scene loading and the BVH build
//! happen once, outside the timed loop. Throughput is reported in samples (camera paths),
//! so criterion prints samples/s.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ptlab::film::{PixelAccum, Rect};
use ptlab::kernel::{self, KernelStats};
use ptlab::sampler::{SamplerConfig, build};
use ptlab::scene::{Scene, load};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

/// Small image and sample count: each iteration is a few milliseconds, enough paths that
/// per-path variation averages out.
const RES: u32 = 64;
const SPP: u32 = 1;
const SCENES: [&str; 4] = ["cornell-box", "glossy-plates", "hdri-studio", "large-mesh"];

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sampler = build(&SamplerConfig::named("independent")).expect("independent sampler");
    let mut g = c.benchmark_group("kernel");
    g.throughput(Throughput::Elements((RES * RES * SPP) as u64));
    for name in SCENES {
        let xml = root.join("data/scenes").join(name).join("scene.xml");
        let defines = [
            ("res".to_string(), RES.to_string()),
            ("max_depth".to_string(), "8".to_string()),
        ];
        let desc = match load(&xml, &defines) {
            Ok(d) => d,
            Err(e) => {
                // large-mesh's terrain is generated, not committed: say how to make it.
                eprintln!(
                    "kernel/{name}: skipped, the scene does not load ({e}); \
                     `cargo run --release --bin gen-scenes` generates missing scene data"
                );
                continue;
            }
        };
        let scene = Scene::build(desc).expect("scene builds");
        kernel::validate_job(&scene, &sampler, SPP).expect("sampler serves the job");
        let rect = Rect::new(0, 0, RES, RES);
        let mut film = vec![PixelAccum::default(); rect.area() as usize];
        g.bench_function(name, |b| {
            b.iter(|| {
                film.fill(PixelAccum::default());
                let mut stats = KernelStats::default();
                kernel::render_rect(&scene, &sampler, rect, 0..SPP, &mut film, &mut stats);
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
    targets = bench
}
criterion_main!(benches);
