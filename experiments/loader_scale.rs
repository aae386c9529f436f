//! Load time of the Mitsuba XML loader against the scene's size, and against Mitsuba 3.
//!
//! For each layout of [`ptlab::scene::stress`] (spheres pretty-printed, spheres on one line,
//! spheres whose radii are `<default>` parameters) and each size N, writes the scene file,
//! then times, best of `--reps` runs each:
//! * `load_s` — `ptlab::scene::load` (parse, includes, defaults, plugin instantiation);
//! * `build_s` — `Scene::build` of the loaded description (BVH over the N spheres, emitter
//!   tables), so that `load_s + build_s` is what Mitsuba's `load_file` does;
//! * with `--mitsuba`, `mi.load_file` in `scalar_rgb` on the same file
//!   (`scripts/loader_mitsuba.py`, best of the same number of runs).
//!
//! Prints one table row per (layout, N) with the time per element (constant when the load is
//! linear) and the ratio ptlab/Mitsuba, and writes `loader-scale.csv` to `--out`.
//!
//! Usage: `loader-scale [--sizes 1000,10000,100000] [--layouts spheres-pretty,…]
//! [--reps 3] [--mitsuba] [--python python3] [--out results/loader-scale]`.

use anyhow::{Context, Result, bail};
use ptlab::scene::stress::{Layout, spheres_xml};
use ptlab::scene::{Scene, load};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

struct Args {
    sizes: Vec<usize>,
    layouts: Vec<Layout>,
    reps: usize,
    mitsuba: bool,
    python: String,
    out: PathBuf,
}

fn parse_args() -> Result<Args> {
    let mut a = Args {
        sizes: vec![1_000, 10_000, 100_000],
        layouts: Layout::ALL.to_vec(),
        reps: 3,
        mitsuba: false,
        python: "python3".into(),
        out: PathBuf::from("results/loader-scale"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut val = || it.next().with_context(|| format!("{arg} needs a value"));
        match arg.as_str() {
            "--sizes" => {
                a.sizes = val()?
                    .split(',')
                    .map(|s| {
                        s.trim()
                            .parse()
                            .context("--sizes: a comma-separated list of counts")
                    })
                    .collect::<Result<_>>()?
            }
            "--layouts" => {
                a.layouts = val()?
                    .split(',')
                    .map(|s| {
                        Layout::from_name(s.trim()).with_context(|| {
                            format!(
                                "--layouts: unknown layout \"{s}\" (expected {})",
                                Layout::ALL.map(Layout::name).join(", ")
                            )
                        })
                    })
                    .collect::<Result<_>>()?
            }
            "--reps" => a.reps = val()?.parse().context("--reps: a positive count")?,
            "--mitsuba" => a.mitsuba = true,
            "--python" => a.python = val()?,
            "--out" => a.out = PathBuf::from(val()?),
            "-h" | "--help" => {
                println!(
                    "usage: loader-scale [--sizes 1000,10000,100000] [--layouts {}] [--reps 3] [--mitsuba] [--python python3] [--out DIR]",
                    Layout::ALL.map(Layout::name).join(",")
                );
                std::process::exit(0);
            }
            _ => bail!("unknown argument \"{arg}\" (see --help)"),
        }
    }
    if a.reps == 0 {
        bail!("--reps must be at least 1");
    }
    Ok(a)
}

/// Best-of-`reps` seconds of ptlab's load and of the scene build.
fn time_ptlab(path: &Path, reps: usize) -> Result<(f64, f64)> {
    let (mut load_best, mut build_best) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..reps {
        let t = Instant::now();
        let desc = load(path, &[])?;
        load_best = load_best.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let scene = Scene::build(desc)?;
        build_best = build_best.min(t.elapsed().as_secs_f64());
        drop(scene);
    }
    Ok((load_best, build_best))
}

/// Mitsuba's best-of-`reps` `load_file` seconds per file, from the helper's JSON line.
fn time_mitsuba(python: &str, files: &[PathBuf], reps: usize) -> Result<Vec<f64>> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/loader_mitsuba.py");
    let out = Command::new(python)
        .arg(&script)
        .arg("--reps")
        .arg(reps.to_string())
        .args(files)
        .output()
        .with_context(|| format!("running {}", script.display()))?;
    if !out.status.success() {
        bail!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text
        .lines()
        .last()
        .context("no output from the Mitsuba helper")?;
    let v: serde_json::Value = serde_json::from_str(last).context("helper output is not JSON")?;
    let times = v["load_s"]
        .as_array()
        .context("helper output has no load_s list")?
        .iter()
        .map(|t| t.as_f64().context("load_s entries are numbers"))
        .collect::<Result<Vec<_>>>()?;
    if times.len() != files.len() {
        bail!("the helper timed {} files of {}", times.len(), files.len());
    }
    Ok(times)
}

fn main() -> Result<()> {
    let a = parse_args()?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut rows = Vec::new();
    let mut files = Vec::new();
    for &layout in &a.layouts {
        for &n in &a.sizes {
            let path = a.out.join(format!("{}-{n}.xml", layout.name()));
            let xml = spheres_xml(n, layout);
            ptlab::film::write_atomic(&path, |tmp| {
                std::fs::write(tmp, &xml).map_err(|e| ptlab::Error::io(&path, e))
            })?;
            let (load_s, build_s) = time_ptlab(&path, a.reps)?;
            eprintln!(
                "{:<17} N={n:>7}  ptlab load {load_s:.4} s  build {build_s:.4} s",
                layout.name()
            );
            rows.push((layout, n, xml.len(), load_s, build_s));
            files.push(path);
        }
    }
    let mitsuba = if a.mitsuba {
        Some(time_mitsuba(&a.python, &files, a.reps)?)
    } else {
        None
    };
    let mut csv = String::from("layout,n,bytes,ptlab_load_s,ptlab_build_s,mitsuba_load_file_s\n");
    println!(
        "| layout | N | bytes | ptlab load s | µs/element | ptlab load+build s | Mitsuba load_file s | ptlab/Mitsuba |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (i, &(layout, n, bytes, load_s, build_s)) in rows.iter().enumerate() {
        let m = mitsuba.as_ref().map(|m| m[i]);
        let total = load_s + build_s;
        println!(
            "| {} | {n} | {bytes} | {load_s:.4} | {:.2} | {total:.4} | {} | {} |",
            layout.name(),
            load_s / n as f64 * 1e6,
            m.map_or("-".into(), |m| format!("{m:.4}")),
            m.map_or("-".into(), |m| format!("{:.2}", total / m)),
        );
        csv.push_str(&format!(
            "{},{n},{bytes},{load_s},{build_s},{}\n",
            layout.name(),
            m.map_or(String::new(), |m| m.to_string())
        ));
    }
    let csv_path = a.out.join("loader-scale.csv");
    ptlab::film::write_atomic(&csv_path, |tmp| {
        std::fs::write(tmp, &csv).map_err(|e| ptlab::Error::io(&csv_path, e))
    })?;
    eprintln!("wrote {}", csv_path.display());
    Ok(())
}
