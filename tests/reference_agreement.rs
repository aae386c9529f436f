//! Every scene in `data/scenes/` against its committed Mitsuba 3 reference
//! (`data/references/<scene>.exr`, made by `scripts/references.py`).
//!
//! Property held (as for the shared scenes): per-channel image means within 1 % and 4σ,
//! at most 1 % of 8×8 blocks beyond 4σ and none beyond 6σ. Two tests show the check can
//! fail: the same render made 1 % darker is rejected, and so is a kernel without the MIS
//! weight.

mod common;

use common::{assert_agrees, render_and_compare, render_and_compare_with};
use std::path::PathBuf;

fn paths(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    (
        root.join(format!("data/scenes/{name}/scene.xml")),
        root.join(format!("data/references/{name}.exr")),
        root.join(format!("data/references/{name}_stderr.exr")),
    )
}

fn check(name: &str, spp: u32) {
    let (xml, r, se) = paths(name);
    if name == "large-mesh" && !xml.with_file_name("meshes/terrain.ply").exists() {
        eprintln!("large-mesh terrain not generated: skipped");
        return;
    }
    let c = render_and_compare(&xml, &r, &se, spp);
    assert_agrees(name, &c);
}

#[test]
fn cornell_box_agrees_with_mitsuba() {
    check("cornell-box", 512);
}

#[test]
fn glossy_plates_agrees_with_mitsuba() {
    // Small bright lights in rough mirrors are noisy: 2048 spp keeps the image mean's
    // standard error well under the 1 % criterion.
    check("glossy-plates", 2048);
}

#[test]
fn hdri_studio_agrees_with_mitsuba() {
    check("hdri-studio", 512);
}

/// Serialized meshes, a shapegroup with three instances, spot + directional lights, the
/// gaussian rfilter (filter importance sampling against Mitsuba's splatting: equal means)
/// and a thin-lens camera.
#[test]
fn features_agrees_with_mitsuba() {
    check("features", 512);
}

#[test]
fn large_mesh_agrees_with_mitsuba() {
    check("large-mesh", 256);
}

#[test]
fn materials_agrees_with_mitsuba() {
    // plastic, roughplastic, named conductors, mask, JPEG texture.
    check("materials", 512);
}

/// The agreement check has teeth against a kernel bug too: with the MIS weights removed
/// (`disable_mis`, test-only), emitter sampling and BSDF sampling both count direct light
/// at full weight, and the render must be rejected. 64 spp is plenty: the double-counted
/// light is a large bias, not a subtle one.
#[test]
fn a_kernel_without_the_mis_weight_is_rejected() {
    let (xml, r, se) = paths("cornell-box");
    let c = render_and_compare_with(&xml, &r, &se, 64, |d| d.integrator.disable_mis = true);
    eprintln!(
        "cornell-box without MIS: mean {:?} vs reference {:?}",
        c.mean_test, c.mean_ref
    );
    let r = std::panic::catch_unwind(|| assert_agrees("cornell-box without MIS", &c));
    assert!(
        r.is_err(),
        "a kernel without the MIS weight passed the agreement check"
    );
}

/// The agreement check has teeth: scaling a correct render by 0.99 must fail it.
#[test]
fn a_one_percent_darker_image_is_rejected() {
    let (xml, r, se) = paths("cornell-box");
    let mut c = render_and_compare(&xml, &r, &se, 512);
    for ch in 0..3 {
        // mean_test' = 0.99 · mean_test, so diff' = diff − 0.01 · mean_test.
        c.mean_diff[ch] -= 0.01 * c.mean_test[ch];
    }
    let r = std::panic::catch_unwind(|| assert_agrees("cornell-box ×0.99", &c));
    assert!(r.is_err(), "a 1 % darker image passed the agreement check");
}
