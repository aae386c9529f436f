//! The stream kernel (`kernel::stream`, `--kernel stream`) is an execution strategy, not an
//! estimator: for every scene, sampler, sample range and rect it must give the scalar
//! kernel's image bit for bit (`Film::hash`) and the same counters (samples, closest and
//! shadow rays, non-finite samples). Held on the programmatic box and sphere scenes, every
//! data scene (area, spot, directional, point, envmap and constant lights; thin lens;
//! instances; every BSDF family; textures; the `direct` integrator, which the stream form
//! leaves to the scalar loop), with MIS off, emitters hidden and several depth limits, on
//! every backend in the build, and — where `PTLAB_EXTERNAL_SCENES/mitsuba-data` exists — on
//! every in-scope scene of Mitsuba's documentation suite. Then under every scheduler
//! family and thread count, whose kernel entry point is the one the stream form replaces.

mod common;

use common::sched_scenes::{box_scene, spheres_scene};
use ptlab::accel::Backend;
use ptlab::film::{Film, Rect};
use ptlab::kernel::{KernelMode, KernelStats, STREAM_MIN_SAMPLES, render_rect};
use ptlab::sampler::Sampler;
use ptlab::sampler::registry::{self as sampler_registry, AnySampler, SamplerConfig};
use ptlab::scene::{Scene, SceneDesc};
use ptlab::sched::{RenderJob, Scheduler, SchedulerArgs, build};

fn sampler(name: &str) -> AnySampler {
    sampler_registry::build(&SamplerConfig {
        seed: 7,
        ..SamplerConfig::named(name)
    })
    .unwrap()
}

/// `samples` of every pixel of `rect`, in `mode`, from fresh accumulators.
fn render(
    scene: &mut Scene,
    mode: KernelMode,
    sampler: &dyn Sampler,
    rect: Rect,
    samples: std::ops::Range<u32>,
) -> (Film, KernelStats) {
    scene.set_kernel_mode(mode);
    // Every call streams, however small (by default calls under
    // `STREAM_MIN_SAMPLES` run the scalar loop, and the comparison would be vacuous).
    scene.set_stream_min_samples(1);
    let mut film = Film::new(rect.width(), rect.height());
    let mut ks = KernelStats::default();
    render_rect(scene, sampler, rect, samples, &mut film.pixels, &mut ks);
    (film, ks)
}

/// Scalar and stream agree on `scene` for a few rects and sample ranges: whole image
/// (batches of 64 cut through pixels), one row, a 1 × 1 rect with many samples, a range
/// not starting at 0. Returns the number of rays traced (to show the scene did work).
fn assert_same(scene: &mut Scene, what: &str) -> u64 {
    let (w, h) = (scene.desc.film.width, scene.desc.film.height);
    let rects = [
        (Rect::new(0, 0, w, h), 0..3),
        (Rect::new(0, h / 2, w, h / 2 + 1), 0..1),
        (Rect::new(w / 3, h / 3, w / 3 + 1, h / 3 + 1), 0..67),
        (Rect::new(1, 1, w.min(6), h.min(5)), 5..9),
    ];
    let mut rays = 0;
    for name in ["independent", "sobol"] {
        let s = sampler(name);
        for (rect, samples) in rects.iter().cloned() {
            let (a, sa) = render(scene, KernelMode::Scalar, &s, rect, samples.clone());
            let (b, sb) = render(scene, KernelMode::Stream, &s, rect, samples.clone());
            assert_eq!(
                a.hash(),
                b.hash(),
                "{what}/{name}: stream image differs from scalar on {rect:?} × {samples:?}"
            );
            assert_eq!(sa, sb, "{what}/{name}: counters differ on {rect:?}");
            rays += sa.total_rays();
        }
    }
    scene.set_kernel_mode(KernelMode::default());
    scene.set_stream_min_samples(STREAM_MIN_SAMPLES);
    rays
}

fn variants(desc: &SceneDesc) -> Vec<(String, SceneDesc)> {
    let mut out = vec![("".to_string(), desc.clone())];
    let mut d = desc.clone();
    d.integrator.disable_mis = true;
    out.push(("/no-mis".into(), d));
    let mut d = desc.clone();
    d.integrator.hide_emitters = true;
    out.push(("/hide-emitters".into(), d));
    for depth in [1, 2, -1] {
        let mut d = desc.clone();
        d.integrator.max_depth = depth;
        d.integrator.rr_depth = 2;
        out.push((format!("/depth{depth}-rr2"), d));
    }
    out
}

fn backends() -> Vec<Backend> {
    Backend::available()
}

#[test]
fn stream_kernel_matches_scalar_bit_for_bit() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenes");
    let mut descs = vec![
        ("box".to_string(), box_scene(23, 17)),
        ("spheres".to_string(), spheres_scene(19, 13)),
    ];
    for name in [
        "cornell-box",
        "features",
        "materials",
        "hdri-studio",
        "glossy-plates",
    ] {
        let xml = data.join(name).join("scene.xml");
        let defines = [("res".to_string(), "20".to_string())];
        let desc = ptlab::scene::load(&xml, &defines).unwrap_or_else(|e| panic!("{name}: {e}"));
        if name == "hdri-studio" {
            // The envmap as one of two lights, so that next-event estimation picks it on
            // some vertices and not on others: the stream kernel batches only its lookups.
            let mut two = desc.clone();
            two.emitters.push(ptlab::emitter::Emitter::Point {
                position: ptlab::math::Vec3::new(0.3, 2.0, 1.0),
                intensity: ptlab::math::Rgb::splat(3.0),
            });
            descs.push(("hdri-studio+point".to_string(), two));
        }
        descs.push((name.to_string(), desc));
    }
    for (name, desc) in descs {
        for (suffix, d) in variants(&desc) {
            for backend in backends() {
                let what = format!("{name}{suffix}/{backend}");
                let mut scene = Scene::build_with(d.clone(), backend).unwrap();
                let rays = assert_same(&mut scene, &what);
                assert!(rays > 0, "{what}: nothing traced");
            }
        }
    }
}

/// The `direct` integrator is not streamed: the mode must not change it either.
#[test]
fn direct_integrator_is_unchanged_by_the_mode() {
    let mut scenes = common::data_scenes(&["features"], 16);
    let (_, scene) = scenes
        .iter_mut()
        .find(|(n, _)| n == "features-direct")
        .unwrap();
    assert_same(scene, "features-direct");
}

#[test]
fn stream_kernel_matches_scalar_on_the_mitsuba_documentation_suite() {
    let Some(root) = common::mitsuba_docs_suite() else {
        eprintln!("PTLAB_EXTERNAL_SCENES/mitsuba-data not present: skipping");
        return;
    };
    let mut checked = 0;
    for name in common::mitsuba_docs_in_scope(&root) {
        let path = root.join("docs/scenes").join(&name);
        let mut desc = ptlab::scene::mitsuba::load(&path, &[]).unwrap();
        desc.film.width = desc.film.width.min(12);
        desc.film.height = desc.film.height.min(9);
        let mut scene = Scene::build(desc).unwrap();
        scene.set_kernel_mode(KernelMode::Scalar);
        let s = sampler("independent");
        let rect = Rect::new(0, 0, scene.desc.film.width, scene.desc.film.height);
        let (a, sa) = render(&mut scene, KernelMode::Scalar, &s, rect, 0..2);
        let (b, sb) = render(&mut scene, KernelMode::Stream, &s, rect, 0..2);
        assert_eq!(
            a.hash(),
            b.hash(),
            "{name}: stream image differs from scalar"
        );
        assert_eq!(sa, sb, "{name}: counters differ");
        checked += 1;
    }
    assert!(checked > 0);
}

/// Under the schedulers the stream form gives the scalar reference image for every thread
/// count and unit shape (the determinism contract, with the stream kernel at the seam).
#[test]
fn stream_kernel_is_deterministic_under_every_scheduler_family() {
    let mut scenes = common::data_scenes(&["cornell-box"], 24);
    let (_, scene) = &mut scenes[0];
    let s = sampler("sobol");
    let (w, h) = (scene.desc.film.width, scene.desc.film.height);
    let (reference, _) = render(scene, KernelMode::Scalar, &s, Rect::new(0, 0, w, h), 0..3);
    scene.set_kernel_mode(KernelMode::Stream);
    let mut tested = 0;
    // Every unit streamed, and the default, where units under `STREAM_MIN_SAMPLES`
    // (the 7 × 5 tiling's edge tiles, dynamic-pixels' one-pixel units) run the scalar loop.
    for min in [1, STREAM_MIN_SAMPLES] {
        scene.set_stream_min_samples(min);
        for (name, set) in [
            ("static-tiles", Some("7x5")),
            ("tile-stack", Some("8x8")),
            ("static-rows", None),
            ("dynamic-rows", None),
            ("dynamic-pixels", None),
            ("work-stealing", None),
            ("balanced-rows", None),
        ] {
            let mut a = SchedulerArgs::named(name);
            if let Some(t) = set {
                a.tile = Some(t.parse().unwrap());
            }
            let sched = build(&a).unwrap();
            for threads in [1, 2, 3] {
                let mut film = Film::new(w, h);
                let job = RenderJob::new(scene, &s as &dyn Sampler, 0..3, threads);
                sched.render(&job, &mut film).unwrap();
                assert_eq!(
                    film.hash(),
                    reference.hash(),
                    "{name} with {threads} threads (stream, min {min}) differs from the scalar reference"
                );
                tested += 1;
            }
        }
    }
    assert_eq!(tested, 42);
}
