//! The integrator seam: Mitsuba's `direct` beside `path`.
//!
//! * `direct` with one emitter and one BSDF sample is, term for term and dimension for
//!   dimension, `path` at `max_depth = 2` — the images are bit-identical (three scenes:
//!   area lights, delta lights, environment maps, glossy conductors);
//! * on a diffuse plane under a constant environment every (E, B) mix is unbiased for the
//!   analytic ρ·L, and BSDF sampling alone (cosine-weighted: f/p · Le = ρL exactly) has zero
//!   variance;
//! * the multi-sample MIS weights sum to one: E = B = k gives the same mean as E = B = 1 and
//!   less variance;
//! * the loader reads Mitsuba's parameters and rejects what Mitsuba rejects.

mod common;

use ptlab::sampler::Independent;
use ptlab::scene::{self, IntegratorKind, Scene, SceneDesc};
use std::path::Path;

fn data_scene(name: &str, res: u32) -> SceneDesc {
    let xml = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/scenes")
        .join(name)
        .join("scene.xml");
    let defines = [("res".to_string(), res.to_string())];
    scene::load(&xml, &defines).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn direct_one_one_equals_path_at_depth_two_bit_for_bit() {
    for name in ["cornell-box", "features", "glossy-plates", "hdri-studio"] {
        for hide in [false, true] {
            let mut path = data_scene(name, 24);
            path.integrator.max_depth = 2;
            path.integrator.hide_emitters = hide;
            let mut direct = path.clone();
            direct.integrator.kind = IntegratorKind::Direct {
                emitter_samples: 1,
                bsdf_samples: 1,
            };
            let (path, direct) = (Scene::build(path).unwrap(), Scene::build(direct).unwrap());
            let s = Independent::new(5);
            let a = common::render(&path, &s, 4, 2);
            let b = common::render(&direct, &s, 4, 2);
            let m: f64 = a.pixels.iter().map(|p| p.mean().iter().sum::<f64>()).sum();
            assert!(m > 0.0, "{name}: black image");
            assert_eq!(a.hash(), b.hash(), "{name} (hide_emitters {hide})");
        }
    }
}

/// A large diffuse plane (ρ = 0.5) under a constant environment (L = 1), seen from above:
/// direct illumination is ρ·L = 0.5 everywhere.
fn furnace_plane(integrator: &str) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
            {integrator}
            <sensor type="perspective">
                <float name="fov" value="40"/>
                <transform name="to_world"><lookat origin="0, 0, 2" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/>
                    <rfilter type="box"/></film>
            </sensor>
            <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
            <shape type="rectangle">
                <transform name="to_world"><scale value="50"/></transform>
                <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
            </shape>
        </scene>"#
    );
    Scene::build(scene::load_str(&xml, Path::new("."), &[]).unwrap()).unwrap()
}

/// Mean and standard error of the per-pixel-sample values (the image's channel 0).
fn stats(scene: &Scene, spp: u32) -> (f64, f64, f64) {
    let film = common::render(scene, &Independent::new(9), spp, 2);
    let vals: Vec<f64> = film.pixels.iter().map(|p| p.mean()[0]).collect();
    let n = vals.len() as f64;
    let mean = vals.iter().sum::<f64>() / n;
    let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt(), var)
}

#[test]
fn direct_is_unbiased_for_every_sample_mix() {
    let mut vars = Vec::new();
    for (e, b) in [(1, 0), (0, 1), (1, 1), (2, 3), (4, 4)] {
        let scene = furnace_plane(&format!(
            r#"<integrator type="direct"><integer name="emitter_samples" value="{e}"/><integer name="bsdf_samples" value="{b}"/></integrator>"#
        ));
        let (mean, se, var) = stats(&scene, 64);
        assert!(
            (mean - 0.5).abs() <= 4.0 * se + 1e-5,
            "E={e} B={b}: mean {mean} ± {se}, want 0.5"
        );
        if (e, b) == (0, 1) {
            assert!(
                var < 1e-10,
                "BSDF sampling of a diffuse plane under a constant sky is exact: variance {var}"
            );
        } else {
            assert!(se > 0.0);
        }
        vars.push(((e, b), var));
    }
    let var_of = |k| vars.iter().find(|(eb, _)| *eb == k).unwrap().1;
    assert!(var_of((4, 4)) < var_of((1, 1)), "{vars:?}");
    assert!(var_of((1, 1)) < var_of((1, 0)), "{vars:?}");
}

#[test]
fn shading_samples_sets_both_counts_and_mitsuba_errors_are_kept() {
    let load = |integrator: &str| {
        let xml = format!(
            r#"<scene version="3.0.0">{integrator}<sensor type="perspective"/><shape type="sphere"/></scene>"#
        );
        scene::load_str(&xml, Path::new("."), &[])
    };
    let d = load(r#"<integrator type="direct"><integer name="shading_samples" value="3"/><boolean name="hide_emitters" value="true"/></integrator>"#).unwrap();
    assert_eq!(
        d.integrator.kind,
        IntegratorKind::Direct {
            emitter_samples: 3,
            bsdf_samples: 3
        }
    );
    assert!(d.integrator.hide_emitters);
    let d =
        load(r#"<integrator type="direct"><integer name="bsdf_samples" value="0"/></integrator>"#)
            .unwrap();
    assert_eq!(
        d.integrator.kind,
        IntegratorKind::Direct {
            emitter_samples: 1,
            bsdf_samples: 0
        }
    );
    for (bad, want) in [
        (
            r#"<integrator type="direct"><integer name="shading_samples" value="2"/><integer name="bsdf_samples" value="1"/></integrator>"#,
            "cannot specify both",
        ),
        (
            r#"<integrator type="direct"><integer name="emitter_samples" value="0"/><integer name="bsdf_samples" value="0"/></integrator>"#,
            "at least 1",
        ),
        (
            r#"<integrator type="direct"><integer name="max_depth" value="3"/></integrator>"#,
            "max_depth",
        ),
        (
            r#"<integrator type="volpath"/>"#,
            "ptlab supports path, direct",
        ),
    ] {
        let e = load(bad).expect_err(bad).to_string();
        assert!(e.contains(want) && e.contains("<string>:1:"), "{bad}: {e}");
    }
}
