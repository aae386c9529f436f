//! The determinism contract (issue 5 §5): the image is bit-identical (`Film::hash`) under
//! every scheduler, thread count (1, 2, 3, 8) and work-unit size, for every sampler, on
//! more than one scene; and interactive mode (N frames of 1 spp) equals an offline N-spp
//! render. The reference is the kernel's own `render_rect` over the whole image on the
//! calling thread — no scheduler involved — so the tests also hold that the schedulers'
//! kernel entry point (`render_rect_with_camera` with the scene's camera) gives the same
//! bits as `render_rect`.
//!
//! Identical black images would prove nothing, so every reference is first checked to
//! have content: a positive mean and a positive variance across pixels.

mod common;

use common::sched_scenes::{box_scene, spheres_scene};
use ptlab::film::{Film, Rect};
use ptlab::kernel::{KernelStats, render_rect};
use ptlab::math::Vec3;
use ptlab::sampler::registry::{self as sampler_registry, AnySampler, SamplerConfig};
use ptlab::sampler::{Independent, Sampler};
use ptlab::scene::Scene;
use ptlab::sched::{
    AnyScheduler, Orbit, RenderJob, Scheduler, SchedulerArgs, build, list, render_interactive,
};

const THREADS: [usize; 4] = [1, 2, 3, 8];

/// Two programmatic scenes and the project's `cornell-box` and `features` (gaussian filter
/// importance sampling, thin lens, spot/directional lights, instances) through the XML
/// loader; `features` once more under Mitsuba's `direct` integrator (2 emitter and 3 BSDF
/// samples per camera ray), so every integrator is held to the contract.
fn scenes() -> Vec<(String, Scene)> {
    let mut out = vec![
        (
            "box".to_string(),
            common::build_scene(box_scene(40, 30)).unwrap(),
        ),
        (
            "spheres".to_string(),
            common::build_scene(spheres_scene(37, 29)).unwrap(),
        ),
    ];
    out.extend(common::data_scenes(&["cornell-box", "features"], 24));
    out
}

/// Every sampler in `sampler::registry` at its defaults (independent with two seeds), plus
/// the other randomisations of the QMC samplers.
fn samplers() -> Vec<(String, AnySampler)> {
    let mut cfgs = Vec::new();
    for (name, _) in sampler_registry::list() {
        let seeds: &[u64] = if name == "independent" { &[1, 2] } else { &[1] };
        for &seed in seeds {
            cfgs.push(SamplerConfig {
                seed,
                ..SamplerConfig::named(name)
            });
        }
    }
    for (name, randomize) in [
        ("sobol", "none"),
        ("sobol", "xor"),
        ("sobol", "cp"),
        ("sobol", "owen-lk"),
        ("halton", "permute-digits"),
        ("halton", "none"),
    ] {
        cfgs.push(SamplerConfig {
            randomize: Some(randomize.into()),
            seed: 3,
            ..SamplerConfig::named(name)
        });
    }
    cfgs.iter()
        .map(|c| {
            let s = sampler_registry::build(c).unwrap_or_else(|e| panic!("{c:?}: {e}"));
            (s.describe(), s)
        })
        .collect()
}

/// Every scheduler with several work-unit sizes, including ones that do not divide the
/// image and ones larger than it.
fn scheduler_variants() -> Vec<AnyScheduler> {
    let mut out = Vec::new();
    let args = |name: &str, f: &dyn Fn(&mut SchedulerArgs)| {
        let mut a = SchedulerArgs::named(name);
        f(&mut a);
        build(&a).unwrap()
    };
    for tile in ["8x8", "7x5", "64x64", "1x3"] {
        for assign in ["block", "cyclic"] {
            out.push(args("static-tiles", &|a| {
                a.tile = Some(tile.parse().unwrap());
                a.assign = Some(clap::ValueEnum::from_str(assign, false).unwrap());
            }));
        }
        for order in ["scanline", "spiral", "hilbert"] {
            out.push(args("tile-stack", &|a| {
                a.tile = Some(tile.parse().unwrap());
                a.order = Some(clap::ValueEnum::from_str(order, false).unwrap());
            }));
        }
    }
    out.push(args("static-rows", &|_| {}));
    for chunk in [1, 3, 64] {
        out.push(args("dynamic-rows", &|a| a.chunk = Some(chunk)));
    }
    for chunk in [1, 7, 256] {
        out.push(args("dynamic-pixels", &|a| a.chunk = Some(chunk)));
    }
    for min in [1, 5, 16, 100] {
        out.push(args("work-stealing", &|a| a.min_split = Some(min)));
    }
    for pilot in [1, 2] {
        out.push(args("balanced-rows", &|a| a.pilot_spp = Some(pilot)));
    }
    // Every registered scheduler is exercised.
    for (name, _) in list() {
        assert!(
            out.iter().any(|s| s.name().starts_with(name)),
            "{name} is not tested"
        );
    }
    out
}

/// The reference image: the kernel's `render_rect` over the whole film, one thread.
fn reference<S: Sampler + ?Sized>(scene: &Scene, sampler: &S, spp: u32) -> Film {
    let (w, h) = (scene.desc.film.width, scene.desc.film.height);
    let mut film = Film::new(w, h);
    let mut ks = KernelStats::default();
    render_rect(
        scene,
        sampler,
        Rect::new(0, 0, w, h),
        0..spp,
        &mut film.pixels,
        &mut ks,
    );
    film
}

/// The image is not trivially constant: positive mean and positive variance of the pixel
/// luminance-like sum, and every pixel holds exactly `spp` samples.
fn assert_has_content(film: &Film, spp: u32, what: &str) {
    let vals: Vec<f64> = film
        .pixels
        .iter()
        .map(|p| p.mean().iter().sum::<f64>())
        .collect();
    let n = vals.len() as f64;
    let mean = vals.iter().sum::<f64>() / n;
    let var = vals.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    assert!(mean > 1e-3, "{what}: image is black (mean {mean})");
    assert!(var > 1e-6, "{what}: image is constant (variance {var})");
    assert!(
        film.pixels.iter().all(|p| p.count + p.dropped == spp),
        "{what}: a pixel does not hold {spp} samples"
    );
}

fn render_with(sched: &AnyScheduler, job: &RenderJob<'_, dyn Sampler>, film: &mut Film) {
    let stats = sched.render(job, film).unwrap();
    // Every pixel sample is accounted for exactly once in the per-unit trace.
    let n = film.pixels.len() as u64 * job.samples.len() as u64;
    assert_eq!(stats.kernel.samples, n, "{}", sched.name());
    assert_eq!(stats.units.iter().map(|u| u.samples).sum::<u64>(), n);
    assert!(
        stats
            .units
            .iter()
            .all(|u| (u.worker as usize) < job.threads)
    );
}

#[test]
fn every_scheduler_thread_count_and_unit_size_gives_the_same_image() {
    let spp = 3;
    let variants = scheduler_variants();
    for (scene_name, scene) in scenes() {
        for (label, sampler) in samplers() {
            let sampler: &dyn Sampler = &sampler;
            let reference = reference(&scene, sampler, spp);
            let what = format!("{scene_name}/{label}");
            assert_has_content(&reference, spp, &what);
            let want = reference.hash();
            for sched in &variants {
                for threads in THREADS {
                    let mut film = Film::new(reference.width, reference.height);
                    let job = RenderJob::new(&scene, sampler, 0..spp, threads);
                    render_with(sched, &job, &mut film);
                    assert_eq!(
                        film.hash(),
                        want,
                        "{what}: {} with {threads} threads differs from the reference",
                        sched.name()
                    );
                }
            }
        }
    }
}

/// Sample ranges rendered one after another, each by a different scheduler and thread
/// count, accumulate to the single-pass image (what resumed and progressive renders rely on).
#[test]
fn split_sample_ranges_across_schedulers_accumulate_identically() {
    let variants = scheduler_variants();
    for (scene_name, scene) in scenes() {
        let sampler = Independent::new(9);
        let reference = reference(&scene, &sampler, 4);
        assert_has_content(&reference, 4, &scene_name);
        let want = reference.hash();
        let mut film = Film::new(scene.desc.film.width, scene.desc.film.height);
        for (k, range) in [0..1u32, 1..3, 3..4].into_iter().enumerate() {
            let sched = &variants[(k * 7 + 3) % variants.len()];
            let job = RenderJob::new(&scene, &sampler as &dyn Sampler, range, THREADS[k + 1]);
            render_with(sched, &job, &mut film);
        }
        assert_eq!(film.hash(), want, "{scene_name}");
    }
}

/// Interactive mode: N frames of 1 spp equal an offline N-spp render bit for bit, for every
/// scheduler, and the per-frame latency statistics are consistent.
#[test]
fn interactive_frames_equal_offline_render() {
    let frames = 4;
    for (scene_name, scene) in scenes() {
        for (label, sampler) in samplers() {
            let sampler: &dyn Sampler = &sampler;
            let reference = reference(&scene, sampler, frames);
            let what = format!("{scene_name}/{label}");
            assert_has_content(&reference, frames, &what);
            let want = reference.hash();
            for (name, _) in list() {
                let sched = build(&SchedulerArgs::named(name)).unwrap();
                for threads in [1, 3] {
                    let mut film = Film::new(scene.desc.film.width, scene.desc.film.height);
                    let job = RenderJob::new(&scene, sampler, 0..1, threads);
                    let st = render_interactive(&sched, &job, &mut film, frames, None).unwrap();
                    assert_eq!(film.hash(), want, "{what}: {name} x{threads}");
                    assert_eq!(st.frames.len(), frames as usize);
                    assert_eq!(st.final_spp, frames);
                    assert_eq!(st.restarts, 0);
                    assert!(st.latency_p50_ns <= st.latency_p95_ns);
                    assert!(st.latency_p95_ns <= st.latency_max_ns);
                    let idx: Vec<u32> = st.frames.iter().map(|f| f.sample_index).collect();
                    assert_eq!(idx, (0..frames).collect::<Vec<_>>());
                }
            }
        }
    }
}

/// An orbit restarts accumulation at every camera move: 6 frames, 3 per position, end with
/// exactly the 3-spp image of the rotated camera (rendered offline through the job's camera
/// override), which differs from the unrotated one.
#[test]
fn orbit_restarts_accumulation_at_each_move() {
    let scene = common::build_scene(box_scene(32, 24)).unwrap();
    let sampler = Independent::new(4);
    let orbit = Orbit {
        degrees_per_step: 10.0,
        frames_per_step: 3,
        center: Some(Vec3::new(0.0, 1.0, 0.0)),
        axis: Some(Vec3::Y),
    };
    let sched = build(&SchedulerArgs::named("tile-stack")).unwrap();
    let mut film = Film::new(32, 24);
    let job = RenderJob::new(&scene, &sampler, 0..1, 2);
    let st = render_interactive(&sched, &job, &mut film, 6, Some(orbit)).unwrap();
    assert_eq!(st.restarts, 1);
    assert_eq!(st.final_spp, 3);
    assert!(st.frames[3].restarted && !st.frames[4].restarted);
    assert_eq!(st.frames[3].sample_index, 0);

    let rotated = orbit.camera_at(scene.camera(), Vec3::new(0.0, 1.0, 0.0), Vec3::Y, 1);
    let mut offline = Film::new(32, 24);
    let mut ojob = RenderJob::new(&scene, &sampler, 0..3, 3);
    ojob.camera = Some(rotated);
    build(&SchedulerArgs::named("static-rows"))
        .unwrap()
        .render(&ojob, &mut offline)
        .unwrap();
    assert_has_content(&offline, 3, "rotated box");
    assert_eq!(film.hash(), offline.hash());
    assert_ne!(film.hash(), reference(&scene, &sampler, 3).hash());

    // The default centre (the central ray's hit point) works on this scene.
    let mut f2 = Film::new(32, 24);
    render_interactive(&sched, &job, &mut f2, 2, Some(Orbit::per_frame(5.0))).unwrap();
}

/// The balanced-rows pilot renders into scratch memory: its samples are reported but never
/// reach the film, and its cuts cover the image.
#[test]
fn balanced_rows_pilot_is_reported_and_discarded() {
    let scene = common::build_scene(spheres_scene(37, 29)).unwrap();
    let sampler = Independent::new(3);
    let sched = build(&SchedulerArgs {
        pilot_spp: Some(2),
        ..SchedulerArgs::named("balanced-rows")
    })
    .unwrap();
    let mut film = Film::new(37, 29);
    let job = RenderJob::new(&scene, &sampler, 0..1, 3);
    let stats = sched.render(&job, &mut film).unwrap();
    assert_eq!(film.hash(), reference(&scene, &sampler, 1).hash());
    let pilot = stats.pilot.as_ref().unwrap();
    assert_eq!(pilot.spp, 2);
    assert_eq!(pilot.samples, 37 * 29 * 2);
    assert_eq!(pilot.row_cost_ns.len(), 29);
    assert_eq!(pilot.cuts.len(), 4);
    assert_eq!((pilot.cuts[0], pilot.cuts[3]), (0, 29));
    assert_eq!(stats.summary().pilot_ns, pilot.wall_ns);
    assert!(stats.wall_ns >= pilot.wall_ns);
}

/// Bad jobs are errors, never panics inside workers.
#[test]
fn bad_jobs_are_errors() {
    let scene = common::build_scene(box_scene(16, 12)).unwrap();
    let sampler = Independent::new(1);
    let sched = build(&SchedulerArgs::named("tile-stack")).unwrap();
    let mut wrong = Film::new(8, 8);
    let e = sched
        .render(&RenderJob::new(&scene, &sampler, 0..1, 2), &mut wrong)
        .unwrap_err()
        .to_string();
    assert!(e.contains("16x12"), "{e}");
    let mut film = Film::new(16, 12);
    assert!(
        sched
            .render(&RenderJob::new(&scene, &sampler, 0..1, 0), &mut film)
            .is_err()
    );
    assert!(
        render_interactive(
            &sched,
            &RenderJob::new(&scene, &sampler, 0..1, 1),
            &mut film,
            0,
            None
        )
        .is_err()
    );
}
