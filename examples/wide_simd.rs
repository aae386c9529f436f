//! `wide` SIMD paths side by side on a render's own rays (issue #15: raw traversal rate).
//!
//! Captures every ray of a single-thread render of SCENE (`kernel::capture`, as the `rays`
//! experiment does), builds the scene's triangles with `--accel wide` again, and retraces
//! the rays `REPS` times with each named SIMD path (`WideBvh::set_simd_path`), checking
//! every outcome against the capture. Prints CPU rates per path (alternating, so load
//! hits all paths alike) and the hit/occlusion checksum.
//!
//! Under `valgrind --tool=cachegrind`, run one path at two `REPS` values: the difference
//! of the instruction counts over the difference of the traced rays is Ir per raw ray,
//! with load, build and capture cancelled.
//!
//! ```text
//! cargo run --release --features mpi,embree --example wide_simd -- SCENE RES SPP REPS PATH...
//! ```

use ptlab::accel::wide::SimdPath;
use ptlab::accel::{Accel, Backend};
use ptlab::resources::Usage;
use std::hint::black_box;

#[path = "common/capture.rs"]
mod capture;

fn cpu_s() -> f64 {
    Usage::now().cpu_s
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, res, spp, reps, paths @ ..] = &args[..] else {
        eprintln!("usage: wide_simd SCENE RES SPP REPS PATH...");
        std::process::exit(2);
    };
    let (spp, reps): (u32, usize) = (spp.parse().unwrap(), reps.parse().unwrap());
    let (sc, triangles, rays) = capture::capture(scene, res, spp);
    drop(sc);
    let mut accels: Vec<(SimdPath, Accel)> = paths
        .iter()
        .map(|name| {
            let p = SimdPath::available()
                .into_iter()
                .find(|p| p.name() == name)
                .unwrap_or_else(|| panic!("path {name} not available"));
            let mut a = Accel::build(&triangles, Vec::new(), Backend::Wide).unwrap();
            a.wide_mut().unwrap().set_simd_path(p).unwrap();
            (p, a)
        })
        .collect();
    // Every path reports the first path's closest hit (distance bits, triangle) and
    // occlusion on every captured ray.
    for (p, a) in &accels[1..] {
        let a0 = &accels[0].1;
        let differ = rays
            .iter()
            .filter(|r| {
                if r.shadow {
                    a.occluded_raw(&r.ray) != a0.occluded_raw(&r.ray)
                } else {
                    let bits = |h: Option<(f32, u32)>| h.map(|(t, id)| (t.to_bits(), id));
                    bits(a.closest_raw(&r.ray)) != bits(a0.closest_raw(&r.ray))
                }
            })
            .count();
        assert_eq!(
            differ, 0,
            "{p:?}: {differ} rays differ from {:?}",
            accels[0].0
        );
    }
    eprintln!(
        "all paths agree bit for bit; wide tree {} bytes",
        accels[0].1.memory_bytes()
    );
    let shadow = rays.iter().filter(|r| r.shadow).count();
    eprintln!(
        "{} rays ({} shadow), {} triangles",
        rays.len(),
        shadow,
        triangles.len()
    );
    let mut secs = vec![Vec::new(); accels.len()];
    for _ in 0..reps {
        for (k, (p, a)) in accels.iter_mut().enumerate() {
            let t0 = cpu_s();
            let bad = rays
                .iter()
                .filter(|r| {
                    let hit = if r.shadow {
                        a.occluded_raw(&r.ray)
                    } else {
                        a.closest_raw(&r.ray).is_some()
                    };
                    hit != r.hit
                })
                .count();
            secs[k].push(cpu_s() - t0);
            assert_eq!(bad, 0, "{p:?}: {bad} rays disagree with the capture");
            black_box(bad);
        }
    }
    // Per-pass rates, and each pass's rate over the first path's in the same round (the
    // side-by-side ratio load disturbs least).
    let rate = |s: f64| rays.len() as f64 / s / 1e6;
    for (k, (p, _)) in accels.iter().enumerate() {
        let mut r: Vec<f64> = secs[k].iter().map(|&s| rate(s)).collect();
        let mut q: Vec<f64> = (0..reps).map(|i| secs[0][i] / secs[k][i]).collect();
        r.sort_by(f64::total_cmp);
        q.sort_by(f64::total_cmp);
        println!(
            "{:>7}: M rays/CPU-s median {:.3} max {:.3}; rate / {}'s median {:.3} (min {:.3} max {:.3})",
            p.name(),
            r[reps / 2],
            r[reps - 1],
            accels[0].0.name(),
            q[reps / 2],
            q[0],
            q[reps - 1]
        );
    }
}
