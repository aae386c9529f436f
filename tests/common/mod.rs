//! Helpers shared by the integration tests (each test binary uses a subset): programmatic
//! scenes, renders, statistics, and the chi-square machinery.
#![allow(dead_code)]

pub mod chi2;
pub mod sched_scenes;

#[allow(unused_imports)]
pub use ptlab::scene::builder::*;

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// A seeded generator, so that a failure reproduces.
pub fn rng(seed: u64) -> SmallRng {
    SmallRng::seed_from_u64(seed)
}

pub fn u2(r: &mut SmallRng) -> [f32; 2] {
    [r.random::<f32>(), r.random::<f32>()]
}

/// `|a − b| ≤ tol · max(|a|, |b|, floor)`.
pub fn close(a: f32, b: f32, tol: f32, floor: f32) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(floor)
}

use ptlab::film::Film;
use ptlab::film::exr_io;
use ptlab::metrics::{Comparison, Inputs, compare};
use ptlab::sampler::Independent;
use ptlab::sampler::Sampler;
use ptlab::scene::{self, Scene};
use ptlab::sched::{DynamicRows, NoProgress, RenderJob, Scheduler};
use std::path::Path;

/// The acceleration backend the scene-building tests use: `PTLAB_TEST_ACCEL` (`wide`,
/// `cwbvh`, `embree` with its feature) or the default, so the determinism and agreement suites run against every
/// backend (`PTLAB_TEST_ACCEL=cwbvh cargo test --test determinism`).
pub fn test_backend() -> ptlab::accel::Backend {
    match std::env::var("PTLAB_TEST_ACCEL") {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|e| panic!("PTLAB_TEST_ACCEL: {e}")),
        Err(_) => ptlab::accel::Backend::default(),
    }
}

/// [`Scene::build_with`] the [`test_backend`].
pub fn build_scene(desc: ptlab::scene::SceneDesc) -> ptlab::Result<Scene> {
    Scene::build_with(desc, test_backend())
}

/// The project's data scenes `names` (`data/scenes/NAME/scene.xml`, loaded with `res` as
/// the resolution) built with the [`test_backend`]; `features` is followed by
/// `features-direct`, the same scene under Mitsuba's `direct` integrator (2 emitter and 3
/// BSDF samples per camera ray), so a suite over these scenes holds every integrator. The
/// kernel hot-path and determinism suites share it.
pub fn data_scenes(names: &[&str], res: u32) -> Vec<(String, Scene)> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenes");
    let defines = [("res".to_string(), res.to_string())];
    let mut out = Vec::new();
    for &name in names {
        let xml = data.join(name).join("scene.xml");
        let desc = scene::load(&xml, &defines).unwrap_or_else(|e| panic!("{name}: {e}"));
        let direct = (name == "features").then(|| {
            let mut d = desc.clone();
            d.integrator.kind = scene::IntegratorKind::Direct {
                emitter_samples: 2,
                bsdf_samples: 3,
            };
            d
        });
        out.push((name.to_string(), build_scene(desc).unwrap()));
        if let Some(d) = direct {
            out.push(("features-direct".to_string(), build_scene(d).unwrap()));
        }
    }
    out
}

/// Mitsuba's documentation scene suite (mitsuba-renderer/mitsuba-data) at
/// `$PTLAB_EXTERNAL_SCENES/mitsuba-data`, when it is there with its `MANIFEST.tsv`.
pub fn mitsuba_docs_suite() -> Option<std::path::PathBuf> {
    let root =
        std::path::PathBuf::from(std::env::var_os("PTLAB_EXTERNAL_SCENES")?).join("mitsuba-data");
    root.join("MANIFEST.tsv").is_file().then_some(root)
}

/// The suite's in-scope scenes (`MANIFEST.tsv` rows whose third column is `yes`), in the
/// manifest's order.
pub fn mitsuba_docs_in_scope(root: &Path) -> Vec<String> {
    let manifest = std::fs::read_to_string(root.join("MANIFEST.tsv")).unwrap();
    manifest
        .lines()
        .enumerate()
        .skip(1)
        .filter_map(|(i, line)| {
            let cols: Vec<&str> = line.split('\t').collect();
            assert!(cols.len() >= 3, "MANIFEST.tsv:{}: bad line {line:?}", i + 1);
            (cols[2] == "yes").then(|| cols[0].to_string())
        })
        .collect()
}

pub fn render<S: Sampler>(scene: &Scene, sampler: &S, spp: u32, threads: usize) -> Film {
    let mut film = Film::new(scene.desc.film.width, scene.desc.film.height);
    let job = RenderJob {
        scene,
        sampler,
        samples: 0..spp,
        threads,
        progress: &NoProgress,
        camera: None,
        pool: None,
        cancel: None,
        finish: None,
    };
    DynamicRows::default().render(&job, &mut film).unwrap();
    film
}

/// Renders `scene_xml` at the reference's resolution and compares.
pub fn render_and_compare(
    scene_xml: &Path,
    reference: &Path,
    ref_stderr: &Path,
    spp: u32,
) -> Comparison {
    render_and_compare_with(scene_xml, reference, ref_stderr, spp, |_| {})
}

/// [`render_and_compare`] with the loaded scene description changed by `edit` first (e.g.
/// the test-only integrator switches).
pub fn render_and_compare_with(
    scene_xml: &Path,
    reference: &Path,
    ref_stderr: &Path,
    spp: u32,
    edit: impl FnOnce(&mut ptlab::scene::SceneDesc),
) -> Comparison {
    let reference = exr_io::read_rgb(reference).unwrap();
    let ref_se = exr_io::read_rgb(ref_stderr).unwrap();
    let defines = vec![
        ("res".to_string(), reference.width.to_string()),
        ("max_depth".to_string(), "8".to_string()),
    ];
    let mut desc = scene::load(scene_xml, &defines).unwrap();
    edit(&mut desc);
    assert_eq!(
        (desc.film.width, desc.film.height),
        (reference.width, reference.height)
    );
    let scene = build_scene(desc).unwrap();
    let sampler = Independent::new(12345);
    let mut film = Film::new(reference.width, reference.height);
    let job = RenderJob {
        scene: &scene,
        sampler: &sampler,
        samples: 0..spp,
        threads: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2),
        progress: &NoProgress,
        camera: None,
        pool: None,
        cancel: None,
        finish: None,
    };
    DynamicRows::default().render(&job, &mut film).unwrap();
    assert_eq!(film.dropped(), 0, "non-finite samples");
    let test = film.to_rgb();
    let test_se = film.to_stderr_rgb();
    compare(&Inputs {
        width: reference.width,
        height: reference.height,
        test: &test,
        reference: &reference.pixels,
        test_stderr: Some(&test_se),
        ref_stderr: Some(&ref_se.pixels),
    })
    .unwrap()
}

pub fn assert_agrees(name: &str, c: &Comparison) {
    eprintln!("{name}: {}", serde_json::to_string(c).unwrap());
    for ch in 0..3 {
        let rel = c.mean_diff[ch] / c.mean_ref[ch];
        assert!(
            rel.abs() < 0.01,
            "{name}: channel {ch} mean differs by {:.3} %",
            100.0 * rel
        );
        assert!(
            c.mean_diff[ch].abs() < 4.0 * c.mean_diff_se[ch],
            "{name}: channel {ch} mean differs by {:.2}σ",
            c.mean_diff[ch] / c.mean_diff_se[ch]
        );
    }
    assert!(
        c.block_frac_gt4 <= 0.01,
        "{name}: {:.3} % of blocks beyond 4σ",
        100.0 * c.block_frac_gt4
    );
    assert!(
        c.block_z_max < 6.0,
        "{name}: a block is {:.2}σ off",
        c.block_z_max
    );
}
