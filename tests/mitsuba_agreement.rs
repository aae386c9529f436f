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

mod common;

use common::{assert_agrees, render_and_compare};
use std::path::PathBuf;

fn external() -> Option<(PathBuf, PathBuf)> {
    let scenes = PathBuf::from(std::env::var_os("PTLAB_EXTERNAL_SCENES")?);
    let refs = std::env::var_os("PTLAB_EXTERNAL_REFERENCES")
        .map(PathBuf::from)
        .unwrap_or_else(|| scenes.join("../references"));
    Some((scenes, refs))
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
