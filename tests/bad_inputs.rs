//! The bad-input corpus `tests/bad_inputs/<case>/`: each case is a scene (with whatever
//! files it needs), an `expected` file (one message fragment per line, all of which must
//! appear in the error; scene cases start with the `file:line:` of the fault) and an
//! optional `args` file (extra `ptlab render` arguments, one per line, `{dir}` standing
//! for the case's output folder).
//!
//! Property held for every case: `ptlab render` exits non-zero (and not with a panic's
//! 101), prints no panic text, names the fault where it is and what was expected, and
//! leaves no output file behind — neither in the output folder nor beside the scene.

use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

/// Runs one case; returns a description of what went wrong, if anything.
fn run_case(case: &Path, out_dir: &Path) -> Result<(), String> {
    let name = case.file_name().unwrap().to_string_lossy().into_owned();
    let expected = std::fs::read_to_string(case.join("expected"))
        .map_err(|e| format!("{name}: no `expected` file: {e}"))?;
    let extra: Vec<String> = std::fs::read_to_string(case.join("args"))
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.replace("{dir}", &out_dir.to_string_lossy()))
        .collect();
    let before = files_in(case);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ptlab"));
    cmd.arg("render").arg(case.join("scene.xml"));
    if !extra.iter().any(|a| a == "-o") {
        cmd.arg("-o").arg(out_dir.join("out.exr"));
    }
    cmd.arg("--png")
        .arg(out_dir.join("out.png"))
        .args(["--quiet", "--threads", "1"])
        .args(&extra)
        .env("RUST_BACKTRACE", "1");
    let out = cmd.output().map_err(|e| format!("{name}: {e}"))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut problems = Vec::new();
    match out.status.code() {
        Some(0) => problems.push("exit code 0".to_string()),
        Some(101) => problems.push("exit code 101 (a panic)".to_string()),
        None => problems.push("killed by a signal".to_string()),
        Some(_) => {}
    }
    if stderr.contains("panicked") || stderr.contains("stack backtrace") {
        problems.push("panic text in the message".into());
    }
    for frag in expected.lines().filter(|l| !l.is_empty()) {
        if !stderr.contains(frag) {
            problems.push(format!("message lacks `{frag}`"));
        }
    }
    let left: Vec<_> = files_in(out_dir);
    if !left.is_empty() {
        problems.push(format!("output left behind: {left:?}"));
    }
    if files_in(case) != before {
        problems.push("files created beside the scene".into());
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{name}: {}\n  stderr: {stderr}",
            problems.join("; ")
        ))
    }
}

/// The control: the scene every case is a faulty variant of renders, so each case's error
/// comes from its fault and not from the common part.
#[test]
fn control_scene_renders() {
    let dir = std::env::temp_dir().join(format!("ptlab-bad-control-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exr = dir.join("out.exr");
    let out = Command::new(env!("CARGO_BIN_EXE_ptlab"))
        .arg("render")
        .arg(corpus().join("control.xml"))
        .arg("-o")
        .arg(&exr)
        .args(["--quiet", "--threads", "1"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = ptlab::film::exr_io::read_rgb(&exr).unwrap();
    assert!(img.pixels.iter().flatten().all(|v| v.is_finite()));
    assert!(
        img.pixels.iter().flatten().any(|&v| v > 0.0),
        "control image is black"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_bad_input_is_a_clear_error_without_output() {
    let root = std::env::temp_dir().join(format!("ptlab-bad-inputs-{}", std::process::id()));
    let cases: Vec<PathBuf> = files_in(&corpus())
        .into_iter()
        .filter(|p| p.is_dir())
        .collect();
    // The corpus covers the list; a lost directory must not pass silently.
    assert!(cases.len() >= 25, "only {} cases found", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let out_dir = root.join(case.file_name().unwrap());
        std::fs::create_dir_all(&out_dir).unwrap();
        if let Err(e) = run_case(case, &out_dir) {
            failures.push(e);
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `--allow-nonfinite` keeps the old behaviour for the `nonfinite_render` case (exit 0, the
/// image written), and the summary line's count of dropped samples is the same for every
/// scheduler and thread count (it comes from the final film), and not zero.
#[test]
fn allow_nonfinite_writes_the_image_with_a_deterministic_count() {
    let dir = std::env::temp_dir().join(format!("ptlab-bad-allow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = corpus().join("nonfinite_render/scene.xml");
    let mut counts = Vec::new();
    for (sched, threads) in [
        ("dynamic-rows", "1"),
        ("static-tiles", "2"),
        ("work-stealing", "2"),
    ] {
        let exr = dir.join(format!("{sched}-{threads}.exr"));
        let out = Command::new(env!("CARGO_BIN_EXE_ptlab"))
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(&exr)
            .args(["--allow-nonfinite", "--spp", "8", "--scheduler", sched])
            .args(["--threads", threads])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{sched}: {stderr}");
        assert!(exr.is_file(), "{sched}: no image");
        let n: u64 = stderr
            .split(", ")
            .find_map(|p| p.strip_suffix(" non-finite samples dropped\n"))
            .unwrap_or_else(|| panic!("{sched}: no count in {stderr}"))
            .parse()
            .unwrap();
        counts.push(n);
    }
    assert!(counts[0] > 0, "{counts:?}");
    assert!(counts.iter().all(|&c| c == counts[0]), "{counts:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
