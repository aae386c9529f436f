//! Samples per second of every sampler and randomisation, 1D and 2D draws, in the kernel's
//! access pattern: many pixels, consecutive sample indices, the first 32 dimensions.
//! Throughput is reported in draws (one 1D value or one 2D pair) per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ptlab::sampler::{SampleKey, Sampler, SamplerConfig, build};
use std::hint::black_box;
use std::time::Duration;

const PIXELS: u32 = 16;
const SPP: u32 = 64;
const DIMS: u32 = 32;

fn configs() -> Vec<(String, SamplerConfig)> {
    let mut v = vec![(
        "independent".to_string(),
        SamplerConfig::named("independent"),
    )];
    for r in ["none", "xor", "cp", "owen", "owen-lk", "owen-exact"] {
        let mut c = SamplerConfig::named("sobol");
        c.randomize = Some(r.into());
        v.push((format!("sobol/{r}/shuffle"), c));
    }
    let mut c = SamplerConfig::named("sobol");
    c.decorrelation = Some("zsobol".into());
    c.spp = SPP as u64;
    c.resolution = Some([1024, 1024]);
    v.push(("sobol/owen/zsobol".into(), c));
    v.push(("burley".into(), SamplerConfig::named("burley")));
    let mut c = SamplerConfig::named("stratified");
    c.spp = SPP as u64;
    v.push(("stratified".into(), c));
    for r in ["permute-digits", "owen"] {
        let mut c = SamplerConfig::named("halton");
        c.randomize = Some(r.into());
        v.push((format!("halton/{r}"), c));
    }
    v
}

fn bench(c: &mut Criterion) {
    for (name, cfg) in configs() {
        let s = build(&cfg).unwrap();
        let draws = (PIXELS * SPP * DIMS) as u64;
        let mut g = c.benchmark_group(format!("sampler/{name}"));
        g.throughput(Throughput::Elements(draws));
        g.bench_function("1d", |b| {
            b.iter(|| {
                let mut acc = 0.0f32;
                for p in 0..PIXELS {
                    for i in 0..SPP {
                        let k = SampleKey {
                            pixel: [p, 7],
                            index: i,
                        };
                        for d in 0..DIMS {
                            acc += s.sample_1d(black_box(k), d);
                        }
                    }
                }
                acc
            })
        });
        g.throughput(Throughput::Elements(draws / 2));
        g.bench_function("2d", |b| {
            b.iter(|| {
                let mut acc = 0.0f32;
                for p in 0..PIXELS {
                    for i in 0..SPP {
                        let k = SampleKey {
                            pixel: [p, 7],
                            index: i,
                        };
                        for d in (0..DIMS).step_by(2) {
                            let [x, y] = s.sample_2d(black_box(k), d);
                            acc += x + y;
                        }
                    }
                }
                acc
            })
        });
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(10);
    targets = bench
}
criterion_main!(benches);
