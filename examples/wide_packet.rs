//! `wide` packet traversal against single-ray traversal on a render's own rays, batched as
//! a 16-lane wavefront kernel batches them (issue #15: what Mitsuba's `llvm_ad_rgb` gets
//! from Embree's `rtcIntersect16`).
//!
//! Captures every ray of a single-thread render of SCENE at SPP samples per pixel
//! (`kernel::capture`), splits the capture into samples (a sample starts with a closest
//! ray from the camera's eye) and groups, per pixel, the `j`-th closest ray of each of its
//! samples into one batch and the `j`-th shadow ray of each into another: the rays a
//! wavefront of that pixel's SPP samples traces at bounce `j`. Each batch is traced ray by
//! ray (`WideBvh::closest` / `occluded`) and as one packet (`closest_packet` /
//! `occluded_packet`); the packets are also traced after shuffling the rays of each class
//! across the whole capture (incoherent packets, the worst case). Every packet answer is
//! checked against the single-ray one; CPU times are taken in alternating rounds.
//!
//! Under `valgrind --tool=callgrind`, the inclusive Ir of the `trace_*` functions (one per
//! mode and class, never inlined) over the rays they trace is Ir per ray.
//!
//! ```text
//! cargo run --release --features mpi,embree --example wide_packet -- SCENE RES SPP REPS
//! ```

use ptlab::accel::wide::WideBvh;
use ptlab::accel::wide::packet::{LANES, Packet};
use ptlab::accel::{Accel, Backend};
use ptlab::kernel::capture::CapturedRay;
use ptlab::math::{Ray, Vec3};
use ptlab::resources::Usage;
use std::hint::black_box;

#[path = "common/capture.rs"]
mod capture;

type Batch = Vec<([f32; 3], [f32; 3], f32)>;

fn cpu_s() -> f64 {
    Usage::now().cpu_s
}

fn packet(b: &Batch) -> Packet {
    let mut p = Packet::EMPTY;
    for (i, &(o, d, t)) in b.iter().enumerate() {
        p.set(i, o, d, t);
    }
    p
}

#[inline(never)]
fn trace_single_closest<const TAG: u8>(w: &WideBvh, batches: &[Batch]) -> u64 {
    let mut sum = 0u64;
    for b in batches {
        for &(o, d, t) in b {
            if let Some(h) = w.closest(o, d, t) {
                sum = sum.wrapping_add(u64::from(h.0.to_bits() ^ h.1));
            }
        }
    }
    sum
}

#[inline(never)]
fn trace_packet_closest<const TAG: u8>(w: &WideBvh, packets: &[(Packet, u32)]) -> u64 {
    let mut sum = 0u64;
    for (p, active) in packets {
        let h = w.closest_packet(p, *active);
        let mut m = h.mask;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            sum = sum.wrapping_add(u64::from(h.t[i].to_bits() ^ h.id[i]));
        }
    }
    sum
}

#[inline(never)]
fn trace_single_occluded<const TAG: u8>(w: &WideBvh, batches: &[Batch]) -> u64 {
    let mut n = 0;
    for b in batches {
        for &(o, d, t) in b {
            n += u64::from(w.occluded(o, d, t));
        }
    }
    n
}

#[inline(never)]
fn trace_packet_occluded<const TAG: u8>(w: &WideBvh, packets: &[(Packet, u32)]) -> u64 {
    packets
        .iter()
        .map(|(p, a)| u64::from(w.occluded_packet(p, *a).count_ones()))
        .sum()
}

/// Per pixel (SPP consecutive samples), the `j`-th closest and the `j`-th shadow ray of
/// each sample, as batches of at most `LANES`.
/// A sample starts with a closest ray leaving the near plane: within `near` of `eye`.
fn batches(rays: &[CapturedRay], spp: usize, eye: Vec3, near: f32) -> (Vec<Batch>, Vec<Batch>) {
    let mut samples: Vec<(Batch, Batch)> = Vec::new();
    for r in rays {
        let t = (r.ray.o.into(), r.ray.d.into(), r.ray.tmax);
        if !r.shadow && (r.ray.o - eye).length() <= near {
            samples.push((Vec::new(), Vec::new()));
        }
        let s = samples.last_mut().unwrap();
        if r.shadow { &mut s.1 } else { &mut s.0 }.push(t);
    }
    let (mut closest, mut shadow) = (Vec::new(), Vec::new());
    for px in samples.chunks(spp) {
        for (class, out) in [(0, &mut closest), (1, &mut shadow)] {
            let len = px
                .iter()
                .map(|s| if class == 0 { s.0.len() } else { s.1.len() })
                .max()
                .unwrap_or(0);
            for j in 0..len {
                let b: Batch = px
                    .iter()
                    .filter_map(|s| if class == 0 { &s.0 } else { &s.1 }.get(j).copied())
                    .collect();
                for c in b.chunks(LANES) {
                    out.push(c.to_vec());
                }
            }
        }
    }
    (closest, shadow)
}

/// The same rays in a fixed pseudo-random order, re-cut into batches of `LANES`.
fn shuffled(batches: &[Batch]) -> Vec<Batch> {
    let mut all: Vec<_> = batches.iter().flatten().copied().collect();
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for i in (1..all.len()).rev() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        all.swap(i, (x % (i as u64 + 1)) as usize);
    }
    all.chunks(LANES).map(|c| c.to_vec()).collect()
}

fn packets(b: &[Batch]) -> Vec<(Packet, u32)> {
    b.iter()
        .map(|b| (packet(b), (1u32 << b.len()) - 1))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, res, spp, reps, switches @ ..] = &args[..] else {
        eprintln!("usage: wide_packet SCENE RES SPP REPS [SWITCH...]");
        std::process::exit(2);
    };
    let (spp, reps): (u32, usize) = (spp.parse().unwrap(), reps.parse().unwrap());
    let mut switches: Vec<u32> = switches.iter().map(|s| s.parse().unwrap()).collect();
    if switches.is_empty() {
        switches.push(ptlab::accel::wide::PACKET_SWITCH);
    }
    let (sc, triangles, captured) = capture::capture(scene, res, spp);
    let cam = sc.camera();
    // The eye in BVH space; primary rays start within about `near_clip / cos θ` of it.
    let eye = sc.accel().traversal_ray(&Ray::new(
        cam.to_world.transform_point3(Vec3::ZERO),
        Vec3::X,
        1.0,
    ));
    let near = 4.0 * cam.near_clip * eye.tmax + 1e-4;
    let (closest, shadow) = batches(&captured, spp as usize, eye.o, near);
    drop(sc);
    let (closest_x, shadow_x) = (shuffled(&closest), shuffled(&shadow));
    // One tree per switch value (the build is deterministic: the same tree and scale as
    // the scene's, so the captured rays are in its space).
    let accels: Vec<Accel> = switches
        .iter()
        .map(|&s| {
            let mut a = Accel::build(&triangles, Vec::new(), Backend::Wide).unwrap();
            a.wide_mut().unwrap().set_packet_switch(s);
            a
        })
        .collect();
    let n = |b: &[Batch]| b.iter().map(Vec::len).sum::<usize>();
    let lanes = |b: &[Batch]| n(b) as f64 / b.len() as f64;
    eprintln!(
        "{} closest rays in {} batches ({:.1} lanes), {} shadow in {} ({:.1} lanes)",
        n(&closest),
        closest.len(),
        lanes(&closest),
        n(&shadow),
        shadow.len(),
        lanes(&shadow)
    );
    let (pc, ps, pcx, psx) = (
        packets(&closest),
        packets(&shadow),
        packets(&closest_x),
        packets(&shadow_x),
    );
    let w0 = accels[0].wide().unwrap();
    // Packets answer what single rays answer (checksums over the same rays).
    let want = [
        trace_single_closest::<9>(w0, &closest),
        trace_single_occluded::<9>(w0, &shadow),
        trace_single_closest::<9>(w0, &closest_x),
        trace_single_occluded::<9>(w0, &shadow_x),
    ];
    for a in &accels {
        let w = a.wide().unwrap();
        let got = [
            trace_packet_closest::<9>(w, &pc),
            trace_packet_occluded::<9>(w, &ps),
            trace_packet_closest::<9>(w, &pcx),
            trace_packet_occluded::<9>(w, &psx),
        ];
        assert_eq!(got, want);
    }
    // secs[round][0] single closest, [1] single shadow, then per switch: packet closest,
    // shuffled closest, packet shadow, shuffled shadow.
    let mut secs: Vec<Vec<f64>> = Vec::new();
    for _ in 0..reps {
        let mut s = Vec::new();
        let mut time = |f: &mut dyn FnMut() -> u64| {
            let t0 = cpu_s();
            black_box(f());
            s.push(cpu_s() - t0);
        };
        // Tags: 0 in order, 1 shuffled (distinct symbols for callgrind's inclusive Ir).
        time(&mut || trace_single_closest::<0>(w0, &closest));
        time(&mut || trace_single_occluded::<0>(w0, &shadow));
        for a in &accels {
            let w = a.wide().unwrap();
            time(&mut || trace_single_closest::<1>(w, &closest_x));
            time(&mut || trace_single_occluded::<1>(w, &shadow_x));
            time(&mut || trace_packet_closest::<0>(w, &pc));
            time(&mut || trace_packet_closest::<1>(w, &pcx));
            time(&mut || trace_packet_occluded::<0>(w, &ps));
            time(&mut || trace_packet_occluded::<1>(w, &psx));
        }
        secs.push(s);
    }
    if reps == 0 {
        return;
    }
    let med = |f: &dyn Fn(&[f64]) -> f64| {
        let mut v: Vec<f64> = secs.iter().map(|s| f(s)).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (nc, ns) = (n(&closest) as f64, n(&shadow) as f64);
    println!(
        "single: closest {:.1} ns/ray, shadow {:.1} ns/ray",
        med(&|s| s[0]) / nc * 1e9,
        med(&|s| s[1]) / ns * 1e9
    );
    for (k, sw) in switches.iter().enumerate() {
        // The shuffled packets against single rays in the same shuffled order (which
        // loses cache locality of its own).
        let b = 2 + 6 * k;
        let (x0, x1, b) = (b, b + 1, b + 2);
        println!(
            "switch {sw:>2}: packet / single time (median of rounds): closest {:.3} (shuffled {:.3}), shadow {:.3} (shuffled {:.3})",
            med(&|s| s[b] / s[0]),
            med(&|s| s[b + 1] / s[x0]),
            med(&|s| s[b + 2] / s[1]),
            med(&|s| s[b + 3] / s[x1]),
        );
    }
}
