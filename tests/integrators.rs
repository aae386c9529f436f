//! The integrator seam: Mitsuba's `direct` and `aov` beside `path`.
//!
//! * `direct` with one emitter and one BSDF sample is, term for term and dimension for
//!   dimension, `path` at `max_depth = 2` — the images are bit-identical (three scenes:
//!   area lights, delta lights, environment maps, glossy conductors);
//! * on a diffuse plane under a constant environment every (E, B) mix is unbiased for the
//!   analytic ρ·L, and BSDF sampling alone (cosine-weighted: f/p · Le = ρL exactly) has zero
//!   variance;
//! * the multi-sample MIS weights sum to one: E = B = k gives the same mean as E = B = 1 and
//!   less variance;
//! * the loader reads Mitsuba's parameters and rejects what Mitsuba rejects;
//! * `aov`: each AOV's value at analytic hits and misses, Mitsuba's channel layout, the
//!   nested integrator's image unchanged, a thread-independent AOV pass, the CLI's EXR.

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

/// A sphere of radius 0.5 at the origin above a 3 × 3 square at z = −3 (facing +z), seen from
/// (0, 0, 5) down −z; nothing else, so rays past the square miss.
fn aov_scene(aovs: &str, inner: &str) -> Scene {
    analytic_scene(&format!(
        r#"<integrator type="aov"><string name="aovs" value="{aovs}"/>{inner}</integrator>"#
    ))
}

/// [`aov_scene`]'s geometry under `integrator`.
fn analytic_scene(integrator: &str) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
            {integrator}
            <sensor type="perspective">
                <float name="fov" value="40"/>
                <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="12"/><integer name="height" value="12"/>
                    <rfilter type="box"/></film>
            </sensor>
            <shape type="rectangle">
                <transform name="to_world"><scale value="1.5"/><translate z="-3"/></transform>
                <bsdf type="diffuse"/>
            </shape>
            <shape type="sphere"><float name="radius" value="0.5"/><bsdf type="diffuse"/></shape>
            <emitter type="point"><point name="position" value="0, 0, 4"/></emitter>
        </scene>"#
    );
    Scene::build(scene::load_str(&xml, Path::new("."), &[]).unwrap()).unwrap()
}

const EVERY_AOV: &str = "d:depth, p:position, n:sh_normal, g:geo_normal, u:uv, du:dp_du, dv:dp_dv, s:shape_index, i:prim_index";

/// Property: each AOV's value at an analytic hit — depth = distance along the ray, the
/// sphere's top at (0, 0, 1) with normal +z, the square's point and normal, its uv, shape
/// indices in ptlab's order (meshes, then spheres) — and every channel 0 for a miss
/// (Mitsuba zeroes the surface interaction of a miss).
#[test]
fn aov_values_at_analytic_hits_and_misses() {
    use ptlab::kernel::aov;
    use ptlab::math::{Ray, Vec3};
    let scene = aov_scene(EVERY_AOV, r#"<integrator type="path" name="image"/>"#);
    let desc = scene.integrator().aov.clone().unwrap();
    let n = desc.pass_channels() - 1;
    let values = |o: Vec3| {
        let ray = Ray::new(o, Vec3::new(0.0, 0.0, -1.0), f32::INFINITY);
        let hit = scene.intersect(&ray);
        let ids = scene.shape_and_primitive(&ray);
        let mut v = vec![f32::NAN; n];
        aov::eval(&desc.aovs, hit.as_ref().map(|h| (h, ids.unwrap())), &mut v);
        v
    };
    let close = |a: &[f32], b: &[f32], what: &str| {
        assert!(
            a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5),
            "{what}: {a:?}, want {b:?}"
        );
    };
    // Channels: d 0, p 1..4, n 4..7, g 7..10, u 10..12, du 12..15, dv 15..18, s 18, i 19.
    let top = values(Vec3::new(0.0, 0.0, 5.0));
    close(&top[0..1], &[4.5], "sphere depth");
    close(&top[1..4], &[0.0, 0.0, 0.5], "sphere position");
    close(&top[4..7], &[0.0, 0.0, 1.0], "sphere shading normal");
    close(&top[7..10], &[0.0, 0.0, 1.0], "sphere geometric normal");
    assert_eq!(top[18], 1.0, "the sphere is shape 1 (after the one mesh)");
    assert_eq!(top[19], 0.0, "an analytic shape has primitive 0");
    let plane = values(Vec3::new(1.25, -1.25, 5.0));
    close(&plane[0..1], &[8.0], "square depth");
    close(&plane[1..4], &[1.25, -1.25, -3.0], "square position");
    close(&plane[4..7], &[0.0, 0.0, 1.0], "square shading normal");
    close(&plane[7..10], &[0.0, 0.0, 1.0], "square geometric normal");
    // Mitsuba's rectangle: uv = ((x + 1) / 2, (y + 1) / 2) in object space [-1, 1]².
    close(&plane[10..12], &[0.9166667, 0.0833333], "square uv");
    // dp/du = 2 × scale along x, dp/dv along y (object [-1, 1] → uv [0, 1], scaled 1.5).
    close(&plane[12..15], &[3.0, 0.0, 0.0], "square dp_du");
    close(&plane[15..18], &[0.0, 3.0, 0.0], "square dp_dv");
    assert_eq!(plane[18], 0.0, "the square is shape 0");
    let miss = values(Vec3::new(2.0, 2.0, 5.0));
    assert!(miss.iter().all(|&x| x == 0.0), "a miss: {miss:?}");
}

/// Property: the `aov` film's layout and its two passes. The channels are Mitsuba's names
/// in Mitsuba's order; the RGB is the nested integrator's image bit for bit (the AOV pass
/// draws no dimension the nested integrator uses); the AOV pass is the same for 1 and 3
/// threads; the nested `path`'s alpha is 1 where the camera sees a surface and 0 where it
/// sees nothing (no environment); a flat square's normal is exactly +z at every pixel
/// inside it.
#[test]
fn aov_film_layout_rgb_and_determinism() {
    use ptlab::kernel::aov;
    let scene = aov_scene(EVERY_AOV, r#"<integrator type="path" name="image"/>"#);
    let desc = scene.integrator().aov.clone().unwrap();
    let names = desc.channel_names();
    assert_eq!(
        names[..7],
        ["R", "G", "B", "image.R", "image.G", "image.B", "image.A"]
    );
    assert_eq!(names[7..11], ["d.T", "p.X", "p.Y", "p.Z"]);
    assert_eq!(names.last().unwrap(), "i.I");
    let s = Independent::new(3);
    let plain = analytic_scene(r#"<integrator type="path"/>"#);
    let (a, b) = (
        common::render(&scene, &s, 8, 2),
        common::render(&plain, &s, 8, 2),
    );
    assert_eq!(a.hash(), b.hash(), "aov's RGB is the nested path's image");
    let one = aov::render_aovs(&scene, &s, 0..8, 1).unwrap().unwrap();
    let three = aov::render_aovs(&scene, &s, 0..8, 3).unwrap().unwrap();
    assert_eq!(
        one.hash(),
        three.hash(),
        "AOV pass depends on the thread count"
    );
    assert_eq!(one.names, desc.pass_channel_names());
    let (names, chans) = aov::assemble(&desc, &a.to_rgb(), &one, false);
    assert_eq!(names.len(), chans.len());
    let ch = |n: &str| &chans[names.iter().position(|x| x == n).unwrap()];
    let (alpha, depth, nz) = (ch("image.A"), ch("d.T"), ch("n.Z"));
    // Corner pixel: past the square (miss); centre pixel: the sphere; near a corner of the
    // square but off the sphere: the square.
    assert_eq!((alpha[0], depth[0], nz[0]), (0.0, 0.0, 0.0));
    let centre = 6 * 12 + 6;
    assert_eq!(alpha[centre], 1.0);
    assert!(
        depth[centre] > 4.4 && depth[centre] < 4.6,
        "{}",
        depth[centre]
    );
    let on_square = 3 * 12 + 3;
    assert_eq!(nz[on_square], 1.0, "flat square's normal");
    assert!((depth[on_square] - 8.0).abs() < 0.3, "{}", depth[on_square]);
    assert_eq!(ch("image.R"), ch("R"));
}

/// Property: the loader reads Mitsuba's `aov` parameters and rejects what it cannot render
/// with errors that say why.
#[test]
fn aov_parameters_and_errors() {
    let load = |integrator: &str| {
        let xml = format!(
            r#"<scene version="3.0.0">{integrator}<sensor type="perspective"/><shape type="sphere"/></scene>"#
        );
        scene::load_str(&xml, Path::new("."), &[])
    };
    let d = load(r#"<integrator type="aov"><string name="aovs" value="dd.y:depth,nn:sh_normal"/><integrator type="direct" name="my_image"><integer name="emitter_samples" value="2"/></integrator></integrator>"#).unwrap();
    assert_eq!(
        d.integrator.kind,
        IntegratorKind::Direct {
            emitter_samples: 2,
            bsdf_samples: 1
        }
    );
    assert_eq!(
        d.integrator.aov.unwrap().aov_names()[3..],
        ["my_image.A", "dd.y.T", "nn.X", "nn.Y", "nn.Z"]
    );
    for (bad, want) in [
        (
            r#"<integrator type="aov"><integrator type="path"/></integrator>"#,
            "\"aovs\" is required",
        ),
        (
            r#"<integrator type="aov"><string name="aovs" value="a:depth"/></integrator>"#,
            "exactly one nested integrator",
        ),
        (
            r#"<integrator type="aov"><string name="aovs" value="a:albedo"/><integrator type="path"/></integrator>"#,
            "\"albedo\" is not supported",
        ),
        (
            r#"<integrator type="aov"><string name="aovs" value="a:normal"/><integrator type="path"/></integrator>"#,
            "invalid AOV type \"normal\"",
        ),
        (
            r#"<integrator type="aov"><string name="aovs" value="a:depth"/><integrator type="aov"><string name="aovs" value="b:depth"/><integrator type="path"/></integrator></integrator>"#,
            "cannot nest another aov",
        ),
        (
            r#"<integrator type="aov"><string name="aovs" value="a:depth"/><integrator type="path"><integer name="max_depth" value="-2"/></integrator></integrator>"#,
            "max_depth",
        ),
    ] {
        let e = load(bad).expect_err(bad).to_string();
        assert!(e.contains(want) && e.contains("<string>:1:"), "{bad}: {e}");
    }
}

/// Property: `ptlab render` writes an `aov` scene as one multichannel EXR with Mitsuba's
/// channel names, whose R, G, B an RGB reader takes; the PNG preview still works.
#[test]
fn cli_writes_the_aov_channels() {
    let dir = std::env::temp_dir().join(format!("ptlab-aov-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let xml = dir.join("aov.xml");
    std::fs::write(
        &xml,
        r#"<scene version="3.0.0">
            <integrator type="aov"><string name="aovs" value="nn:sh_normal, depth.y:depth"/>
                <integrator type="path" name="image"/></integrator>
            <sensor type="perspective"><transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
            <shape type="sphere"><bsdf type="diffuse"/></shape>
            <emitter type="constant"/>
        </scene>"#,
    )
    .unwrap();
    let (exr, png) = (dir.join("out.exr"), dir.join("out.png"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ptlab"))
        .args(["render", "--spp", "4", "--threads", "2", "--quiet"])
        .arg(&xml)
        .arg("-o")
        .arg(&exr)
        .arg("--png")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = ptlab::film::exr_io::read_channels(&exr).unwrap();
    let mut names: Vec<&str> = img.channels.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    let mut want = vec![
        "R",
        "G",
        "B",
        "image.R",
        "image.G",
        "image.B",
        "image.A",
        "nn.X",
        "nn.Y",
        "nn.Z",
        "depth.y.T",
    ];
    want.sort_unstable();
    assert_eq!(names, want);
    let alpha = img.channel("image.A").unwrap();
    assert!(
        alpha.iter().all(|&a| a == 1.0),
        "constant environment: alpha 1 everywhere"
    );
    let rgb = ptlab::film::exr_io::read_rgb(&exr).unwrap();
    assert_eq!(
        rgb.pixels.iter().map(|p| p[1]).collect::<Vec<_>>(),
        img.channel("G").unwrap()
    );
    assert!(png.is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}
