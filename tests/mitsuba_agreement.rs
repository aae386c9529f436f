//! ptlab against Mitsuba 3.9.1 renders of the same scenes.
//!
//! Property held: with the independent sampler, ptlab's image agrees with Mitsuba's
//! reference up to noise — per-channel image means within 1 % and within 4σ (σ from both
//! images' per-pixel standard errors), and no region biased: at most 1 % of 8×8 blocks
//! beyond 4σ (for Gaussian noise the expected fraction is 6e-5) and no block beyond 6σ.
//!
//! The real Mitsuba scenes and references are read where `PTLAB_EXTERNAL_SCENES` points
//! (references from `PTLAB_EXTERNAL_REFERENCES`, default `$PTLAB_EXTERNAL_SCENES/../references`);
//! without it the test passes vacuously, saying so.

use ptlab::film::{Film, exr_io};
use ptlab::metrics::{Comparison, Inputs, compare};
use ptlab::sampler::Independent;
use ptlab::scene::{self, Scene};
use ptlab::sched::{DynamicRows, NoProgress, RenderJob, Scheduler};
use std::path::{Path, PathBuf};

fn external() -> Option<(PathBuf, PathBuf)> {
    let scenes = PathBuf::from(std::env::var_os("PTLAB_EXTERNAL_SCENES")?);
    let refs = std::env::var_os("PTLAB_EXTERNAL_REFERENCES")
        .map(PathBuf::from)
        .unwrap_or_else(|| scenes.join("../references"));
    Some((scenes, refs))
}

/// Renders `scene_xml` at the reference's resolution and compares.
pub fn render_and_compare(scene_xml: &Path, reference: &Path, ref_stderr: &Path, spp: u32) -> Comparison {
    let reference = exr_io::read_rgb(reference).unwrap();
    let ref_se = exr_io::read_rgb(ref_stderr).unwrap();
    let defines = vec![
        ("res".to_string(), reference.width.to_string()),
        ("max_depth".to_string(), "8".to_string()),
    ];
    let desc = scene::load(scene_xml, &defines).unwrap();
    assert_eq!((desc.film.width, desc.film.height), (reference.width, reference.height));
    let scene = Scene::build(desc).unwrap();
    let sampler = Independent::new(12345);
    let mut film = Film::new(reference.width, reference.height);
    let job = RenderJob {
        scene: &scene,
        sampler: &sampler,
        samples: 0..spp,
        threads: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2),
        progress: &NoProgress,
        camera: None,
        pool: None,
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
        assert!(rel.abs() < 0.01, "{name}: channel {ch} mean differs by {:.3} %", 100.0 * rel);
        assert!(
            c.mean_diff[ch].abs() < 4.0 * c.mean_diff_se[ch],
            "{name}: channel {ch} mean differs by {:.2}σ",
            c.mean_diff[ch] / c.mean_diff_se[ch]
        );
    }
    assert!(c.block_frac_gt4 <= 0.01, "{name}: {:.3} % of blocks beyond 4σ", 100.0 * c.block_frac_gt4);
    assert!(c.block_z_max < 6.0, "{name}: a block is {:.2}σ off", c.block_z_max);
}

fn check(scene_rel: &str, ref_name: &str, spp: u32) {
    let Some((scenes, refs)) = external() else {
        eprintln!("PTLAB_EXTERNAL_SCENES not set: skipping {scene_rel}");
        return;
    };
    let c = render_and_compare(
        &scenes.join(scene_rel),
        &refs.join(format!("{ref_name}.exr")),
        &refs.join(format!("{ref_name}_stderr.exr")),
        spp,
    );
    assert_agrees(ref_name, &c);
}

#[test]
fn cbox_rgb_agrees_with_mitsuba() {
    check("cbox/cbox-rgb.xml", "cbox", 256);
}

#[test]
fn bunny_envmap_agrees_with_mitsuba() {
    check("bunny_envmap/scene.xml", "bunny_envmap", 256);
}
