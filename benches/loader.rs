//! Mitsuba XML load time against the number of elements.
//!
//! `load/<layout>/N`: `ptlab::scene::load_str` of the generated scenes of
//! [`ptlab::scene::stress`] — N spheres (each with a centre, a radius and a nested diffuse
//! BSDF) pretty-printed, the same on one line, and N `<default>` parameters each used by one
//! sphere — for N = 1 k, 10 k, 100 k. With `Throughput::Elements(N)` criterion reports
//! elements per second, which is constant across N when loading is linear; a quadratic
//! loader loses a factor 10 per step. The 100 k files take about a second per load, so the
//! default run keeps the sample count and measurement time at criterion's minimum; the
//! `loader-scale` experiment prints the same sweep as a table beside Mitsuba 3's
//! `load_file`.

use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use ptlab::scene::load_str;
use ptlab::scene::stress::{Layout, spheres_xml};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const SIZES: [usize; 3] = [1_000, 10_000, 100_000];

fn load(c: &mut Criterion) {
    let mut g = c.benchmark_group("load");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(2));
    for layout in Layout::ALL {
        for n in SIZES {
            let xml = spheres_xml(n, layout);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(layout.name(), n), &xml, |b, xml| {
                b.iter(|| {
                    let desc = load_str(xml, Path::new("."), &[]).expect("generated scene loads");
                    black_box(desc.spheres.len())
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, load);
criterion_main!(benches);
