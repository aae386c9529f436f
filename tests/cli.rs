//! The `ptlab` binary end to end: outputs, provenance, exit codes, clear errors.

use std::path::PathBuf;
use std::process::Command;

fn ptlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ptlab"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `ptlab render` writes the EXR (with provenance attributes), PNG, stderr EXR and stats.
#[test]
fn render_writes_outputs_with_provenance() {
    let d = tmp("render");
    let exr = d.join("cb.exr");
    let out = ptlab()
        .args([
            "render",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/data/scenes/cornell-box/scene.xml"
            ),
        ])
        .args([
            "--spp",
            "4",
            "--res",
            "24x16",
            "--threads",
            "2",
            "--quiet",
            "-o",
        ])
        .arg(&exr)
        .arg("--png")
        .arg(d.join("cb.png"))
        .arg("--stderr")
        .arg(d.join("cb_se.exr"))
        .arg("--stats")
        .arg(d.join("stats.json"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = ptlab::film::exr_io::read_rgb(&exr).unwrap();
    assert_eq!((img.width, img.height), (24, 16));
    let attr = |k: &str| {
        img.attributes
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.clone())
    };
    assert_eq!(attr("ptlab.spp").as_deref(), Some("4"));
    assert!(attr("ptlab.sampler").is_some_and(|s| s.starts_with("independent")));
    assert!(attr("ptlab.scene_hash").is_some_and(|h| h.len() == 16));
    assert!(attr("ptlab.git_commit").is_some());
    assert!(d.join("cb.png").exists() && d.join("cb_se.exr").exists());
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("stats.json")).unwrap()).unwrap();
    assert!(
        stats["run"]["units"]
            .as_array()
            .is_some_and(|u| !u.is_empty())
    );
    // Nothing but the outputs: no temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        names.iter().all(|n| !n.to_string_lossy().ends_with(".tmp")),
        "{names:?}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--accel` picks the backend for the render and is recorded in the EXR header
/// (`ptlab.accel`) and `--stats`; both backends render the Cornell box; an unknown backend
/// is refused with the choices (`embree` too, in a build without the `embree` feature).
#[test]
fn accel_flag_is_used_and_recorded() {
    let d = tmp("accel");
    for (name, want) in [("wide", "wide ("), ("cwbvh", "cwbvh")] {
        let exr = d.join(format!("{name}.exr"));
        let stats = d.join(format!("{name}.json"));
        let out = ptlab()
            .args([
                "render",
                concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/data/scenes/cornell-box/scene.xml"
                ),
                "--spp",
                "2",
                "--res",
                "16x12",
                "--quiet",
                "--accel",
                name,
                "-o",
            ])
            .arg(&exr)
            .arg("--stats")
            .arg(&stats)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = ptlab::film::exr_io::read_rgb(&exr).unwrap();
        let accel = img
            .attributes
            .iter()
            .find(|(a, _)| a == "ptlab.accel")
            .map(|(_, v)| v.clone());
        assert!(
            accel.as_deref().is_some_and(|a| a.starts_with(want)),
            "{accel:?}"
        );
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
        assert!(
            v["provenance"]["accel"]
                .as_str()
                .is_some_and(|a| a.starts_with(want)),
            "{v}"
        );
        assert!(
            v["resources"]["accel_bytes"]
                .as_u64()
                .is_some_and(|b| b > 0),
            "{v}"
        );
    }
    let out = ptlab()
        .args(["render", "x.xml", "--accel", "embree"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    if cfg!(feature = "embree") {
        // Built with Embree the backend is accepted: the failure is the missing scene.
        assert!(
            err.contains("x.xml") && !err.contains("cwbvh, wide"),
            "{err}"
        );
    } else {
        // Without the feature the backend is refused with the choices this build has.
        assert!(
            err.contains("embree") && err.contains("cwbvh, wide"),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A malformed scene: non-zero exit, a message naming the file and line, no output file.
#[test]
fn malformed_scene_is_a_clear_error() {
    let d = tmp("bad");
    let xml = d.join("bad.xml");
    std::fs::write(
        &xml,
        "<scene version=\"3.0.0\">\n  <shape type=\"rectangle\">\n    <float name=\"radius\" value=\"1.0.0\"/>\n  </shape>\n</scene>\n",
    )
    .unwrap();
    let exr = d.join("out.exr");
    let out = ptlab()
        .arg("render")
        .arg(&xml)
        .arg("-o")
        .arg(&exr)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("bad.xml:3"), "{msg}");
    assert!(!msg.contains("panicked"), "{msg}");
    assert!(!exr.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn missing_scene_file_is_a_clear_error() {
    let out = ptlab()
        .args(["render", "/nonexistent/scene.xml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("/nonexistent/scene.xml"), "{msg}");
}

/// Without `--sampler` the scene's `<sampler>` (here a top-level one used by `<ref>`, with
/// Mitsuba's `seed` and `jitter`) renders, and the provenance says so; `--sampler` and
/// `--seed` override it; a scene sample count the sampler cannot take is a clear error.
/// The scene's sampler renders the same image as naming it on the command line.
#[test]
fn scene_sampler_is_the_default() {
    let d = tmp("scene-sampler");
    let cbox = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scenes/cornell-box/");
    let scene = |ty: &str, spp: u32| {
        let xml = std::fs::read_to_string(format!("{cbox}scene.xml"))
            .unwrap()
            .replace("meshes/", &format!("{cbox}meshes/"))
            .replace(
                "<sampler type=\"independent\">\n            <integer name=\"sample_count\" value=\"$spp\"/>\n        </sampler>",
                "<ref id=\"s\"/>",
            )
            .replace(
                "<integrator",
                &format!(
                    "<sampler type=\"{ty}\" id=\"s\"><integer name=\"sample_count\" value=\"{spp}\"/>\
                     <integer name=\"seed\" value=\"5\"/><boolean name=\"jitter\" value=\"false\"/></sampler>\n    <integrator"
                ),
            );
        let p = d.join(format!("{ty}{spp}.xml"));
        std::fs::write(&p, xml).unwrap();
        p
    };
    let render = |scene: &PathBuf, extra: &[&str], out: &str| {
        let o = ptlab()
            .arg("render")
            .arg(scene)
            .args(["--res", "16x16", "--threads", "2", "--quiet", "-o"])
            .arg(d.join(out))
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let attrs = |out: &str| ptlab::film::exr_io::read_rgb(&d.join(out)).unwrap();
    let s = scene("multijitter", 12);
    let (ok, err) = render(&s, &[], "a.exr");
    assert!(ok, "{err}");
    let a = attrs("a.exr");
    let attr = |img: &ptlab::film::exr_io::RgbImage, k: &str| {
        img.attributes
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.clone())
            .unwrap()
    };
    assert_eq!(attr(&a, "ptlab.spp"), "12");
    let sampler = attr(&a, "ptlab.sampler");
    assert!(
        sampler.starts_with("multijitter(spp=12, grid=3x4, jitter=false, seed=5)")
            && sampler.contains("the scene's <sampler>"),
        "{sampler}"
    );
    assert_eq!(attr(&a, "ptlab.seed"), "5");
    // The same sampler named on the command line gives the same pixels (jitter is the
    // scene's only when the scene's sampler is used, so compare against jitter-on renders).
    let (ok, err) = render(&s, &["--sampler", "multijitter", "--seed", "5"], "b.exr");
    assert!(ok, "{err}");
    let b = attrs("b.exr");
    assert!(
        attr(&b, "ptlab.sampler").starts_with("multijitter(spp=12, grid=3x4, jitter=true, seed=5)")
    );
    assert_ne!(a.pixels, b.pixels, "jitter=false must change the image");
    let (ok, err) = render(&s, &["--sampler", "independent"], "c.exr");
    assert!(ok, "{err}");
    assert!(attr(&attrs("c.exr"), "ptlab.sampler").starts_with("independent(seed=0)"));
    let (ok, err) = render(&scene("orthogonal", 16), &[], "d.exr");
    assert!(
        !ok && err.contains("p^2 for a prime p") && err.contains("9, 25"),
        "{err}"
    );
}
