//! `peers`: ptlab against Mitsuba 3.9.1 (and, optionally, Blender Cycles 5.0.1) on the same
//! scenes, resolution, spp, `max_depth` and thread count (issue #9).
//!
//! Every renderer runs in its own subprocess and measures its render call the same way:
//! the change of `getrusage(RUSAGE_SELF)` user + system time across the call (every worker
//! thread included) and the process's peak RSS — ptlab through `ptlab render --stats`
//! (`resources`, `src/resources.rs`), Mitsuba through `scripts/peers_mitsuba.py`. Mitsuba's
//! JIT variant (`llvm_ad_rgb`) renders once before the timed render, so kernel compilation
//! is not counted (its kernel cache serves the timed call). Renderers alternate within each
//! run (ptlab, peer 1, peer 2, ptlab, …) so slow drift of the machine's load hits all of
//! them alike, and each ratio is formed within a run before taking min/median/max.
//!
//! ```text
//! cargo run --release --bin peers -- --profile quick [--out reports]
//! ```
//!
//! Outputs under `--out` (default `reports/`):
//! * `results/peers/<profile>.csv` — one row per (scene, run, renderer): status (`ok` or
//!   `skipped` with the reason, e.g. Mitsuba not installed), render wall and CPU seconds,
//!   samples, samples per CPU-second and per wall-second, peak RSS, process wall time;
//! * `results/peers/<profile>_ratios.csv` — per scene × peer: ptlab's samples per
//!   CPU-second over the peer's (and per wall-second), min/median/max over runs, target;
//! * `results/peers/<profile>_agreement.csv` — per scene × run × peer: the peer's image
//!   against ptlab's of the same run (mean ratio per channel, relMSE), so a peer that
//!   renders a different picture shows; Mitsuba's rows give the relMSE two agreeing
//!   renderers reach at that spp (both images are noisy);
//! * `results/peers/<profile>_equal_error.csv` — per scene (with a Mitsuba reference) ×
//!   renderer (each ptlab sampler, each Mitsuba variant) × spp: relMSE and CPU seconds, and
//!   `<profile>_time_to_error.csv`: CPU seconds to reach the profile's relMSE target;
//! * `results/peers/<profile>.json` — provenance (config, machine, versions, commit);
//! * `results/peers/<profile>.md` — the report section (`experiments/report/peers.rs`);
//! * `figures/peers_<profile>_error_<scene>.{svg,png}` — relMSE vs CPU seconds.
//!
//! Blender Cycles (issue #9's optional peer, a 374 MB wheel) runs when the profile says
//! `cycles = true` (profile `cycles`) or with `--with-cycles`: `scripts/peers_cycles.py`
//! rebuilds the scene in Blender (the XML subset of `data/scenes/cornell-box`; other scenes'
//! Cycles rows are `skipped` with the script's reason) under the interpreter of
//! `scripts/setup-cycles` (`PTLAB_CYCLES_PYTHON`, default `.venv-cycles/bin/python`), after
//! a 1-spp warm-up render. `PTLAB_PEERS_PYTHON` chooses Mitsuba's interpreter (default
//! `python3`).

#[path = "common/mod.rs"]
mod common;
#[path = "report/peers.rs"]
mod report_peers;

use anyhow::{Context, Result, bail};
use clap::Parser;
use common::{ExperimentArgs, ResumableCsv, fmt, min_med_max, repo_root, write_csv, write_json};
use ptlab::metrics::{Inputs, compare};
use ptlab::plot::{Chart, Series};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "peers",
    about = "ptlab vs Mitsuba 3: throughput and time to equal error"
)]
struct Args {
    #[command(flatten)]
    common: ExperimentArgs,
    /// Also measure Blender Cycles (needs `scripts/setup-cycles`), whatever the profile says.
    #[arg(long)]
    with_cycles: bool,
}

/// A scene of the throughput comparison.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneSpec {
    name: String,
    /// Candidate scene files, first existing wins; `$EXTERNAL_SCENES/` is replaced by
    /// `PTLAB_EXTERNAL_SCENES` (default `../shared/scenes` beside the checkout).
    files: Vec<String>,
}

/// A scene of the equal-error comparison: rendered at its reference's `scene_params`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ErrorScene {
    name: String,
    files: Vec<String>,
    /// The Mitsuba reference EXR (its provenance JSON beside it gives `scene_params`);
    /// `$EXTERNAL_REFERENCES/` is `PTLAB_EXTERNAL_REFERENCES` (default
    /// `../shared/references`).
    reference: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EqualError {
    scenes: Vec<ErrorScene>,
    /// relMSE to reach (Mitsuba's and ptlab's `relmse`: mean of (x−r)²/(r²+1e-2)).
    relmse_target: f64,
    /// spp levels rendered (separate renders, each timed).
    spp: Vec<u32>,
    /// ptlab samplers, as `--sampler` (optionally `name:randomize`, e.g. `sobol:owen`).
    samplers: Vec<String>,
    /// Mitsuba variants.
    variants: Vec<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Profile {
    scenes: Vec<SceneSpec>,
    res: u32,
    spp: u32,
    max_depth: i32,
    threads: usize,
    /// Alternating rounds (ptlab, peers…) per scene.
    runs: u32,
    /// Mitsuba variants to compare with.
    variants: Vec<String>,
    /// ptlab acceleration backends measured besides the default (`--accel NAME`, issue #15):
    /// each renders as `ptlab-<NAME>` in the same alternation, so its ratios to every peer
    /// and to default `ptlab` come from back-to-back renders like the others'.
    #[serde(default)]
    accels: Vec<String>,
    /// ptlab kernel forms measured besides the default (`--kernel NAME`: `scalar`,
    /// `stream`), each as `ptlab-<NAME>` in the same alternation (same image, so only the
    /// rate can differ).
    #[serde(default)]
    kernels: Vec<String>,
    /// Target ratio of ptlab's samples per CPU-second to each peer's (issue #9), keyed by
    /// Mitsuba variant (or `cycles`).
    #[serde(default)]
    targets: BTreeMap<String, f64>,
    /// Measure Blender Cycles too (`--with-cycles` turns it on for any profile).
    #[serde(default)]
    cycles: bool,
    equal_error: Option<EqualError>,
}

impl Profile {
    /// ptlab's renderer names: the default backend (`ptlab`), then one per extra backend
    /// and one per extra kernel form.
    fn ours(&self) -> Vec<String> {
        std::iter::once("ptlab".to_string())
            .chain(self.accels.iter().map(|a| format!("ptlab-{a}")))
            .chain(self.kernels.iter().map(|k| format!("ptlab-{k}")))
            .collect()
    }

    /// The peers' renderer names, in the order they alternate after ptlab.
    fn peers(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .variants
            .iter()
            .map(|v| format!("mitsuba-{v}"))
            .collect();
        if self.cycles {
            v.push("cycles".into());
        }
        v
    }
}

/// The target key of a peer renderer name (`mitsuba-scalar_rgb` → `scalar_rgb`).
fn target_key(peer: &str) -> &str {
    peer.strip_prefix("mitsuba-").unwrap_or(peer)
}

const HEADER: [&str; 19] = [
    "scene",
    "run",
    "renderer",
    "status",
    "reason",
    "scene_file",
    "width",
    "height",
    "spp",
    "threads",
    "samples",
    "render_wall_s",
    "render_cpu_s",
    "samples_per_cpu_s",
    "samples_per_wall_s",
    "peak_rss_mib",
    "process_wall_s",
    "accel",
    "kernel",
];

const ERROR_HEADER: [&str; 9] = [
    "scene",
    "renderer",
    "spp",
    "status",
    "reason",
    "relmse",
    "mse",
    "render_cpu_s",
    "render_wall_s",
];

/// One timed render, whoever made it.
#[derive(Clone, Debug, Default)]
struct Measured {
    width: u32,
    height: u32,
    samples: u64,
    render_wall_s: f64,
    render_cpu_s: f64,
    peak_rss_bytes: u64,
    process_wall_s: f64,
    /// ptlab's acceleration backend and the SIMD path it ran (`wide (avx2)`, from its
    /// provenance); empty for the peers.
    accel: String,
    /// ptlab's kernel form (`scalar` / `stream`, from its provenance); empty for the peers.
    kernel: String,
}

/// A renderer that could not run, and why (recorded, not fatal).
struct Skip(String);

struct Ctx {
    root: PathBuf,
    ptlab: PathBuf,
    python: String,
    tmp: PathBuf,
    /// Why Mitsuba cannot run here (checked once), if it cannot.
    mitsuba_missing: Option<String>,
    /// Cycles' interpreter (bpy installed), when Cycles is measured.
    cycles_python: String,
    /// Why Cycles cannot run here (checked once when measured), if it cannot.
    cycles_missing: Option<String>,
}

fn main() -> Result<()> {
    let cli = Args::parse();
    let with_cycles = cli.with_cycles;
    let args = cli.common.for_experiment("peers");
    let root = repo_root()?;
    let mut profile: Profile = args.load_profile(&root)?;
    profile.cycles |= with_cycles;
    let ptlab = std::env::current_exe()?
        .parent()
        .context("executable has no directory")?
        .join("ptlab");
    if !ptlab.is_file() {
        bail!(
            "{}: not found; build it with `cargo build --release --features mpi`",
            ptlab.display()
        );
    }
    let python = std::env::var("PTLAB_PEERS_PYTHON").unwrap_or_else(|_| "python3".into());
    let results = args.results_dir();
    std::fs::create_dir_all(&results)?;
    let tmp = std::env::temp_dir().join(format!("ptlab-peers-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let mitsuba_missing = check_mitsuba(&python);
    if let Some(r) = &mitsuba_missing {
        eprintln!("Mitsuba peers skipped: {r}");
    }
    let cycles_python = std::env::var("PTLAB_CYCLES_PYTHON").unwrap_or_else(|_| {
        let venv = std::env::var("PTLAB_CYCLES_VENV").unwrap_or_else(|_| ".venv-cycles".into());
        root.join(venv).join("bin/python").display().to_string()
    });
    let cycles_missing = if profile.cycles {
        check_import(&cycles_python, "bpy").map(|r| format!("{r}; run scripts/setup-cycles"))
    } else {
        None
    };
    if let Some(r) = &cycles_missing {
        eprintln!("Cycles peer skipped: {r}");
    }
    let ctx = Ctx {
        root: root.clone(),
        ptlab,
        python,
        tmp,
        mitsuba_missing,
        cycles_python,
        cycles_missing,
    };
    let t0 = Instant::now();
    let csv_path = results.join(format!("{}.csv", args.profile));
    // Timings from different sessions are not comparable side by side: start afresh.
    let _ = std::fs::remove_file(&csv_path);
    let mut csv = ResumableCsv::open(&csv_path, &HEADER, 3, 1)?;
    let mut renderers = profile.ours();
    renderers.extend(profile.peers());
    let mut agreement = Vec::new();
    for s in &profile.scenes {
        let file = resolve_scene(&root, &s.files);
        for run in 0..profile.runs {
            let ptlab_exr = ctx.tmp.join("ptlab-run.exr");
            let _ = std::fs::remove_file(&ptlab_exr);
            for r in &renderers {
                let exr = if r == "ptlab" {
                    ptlab_exr.clone()
                } else {
                    ctx.tmp.join("peer-run.exr")
                };
                let (file_str, outcome) = match &file {
                    Some(f) => (
                        f.display().to_string(),
                        measure(
                            &ctx,
                            r,
                            f,
                            &defines(profile.res, profile.max_depth),
                            profile.spp,
                            profile.threads,
                            run as u64,
                            Some(&exr),
                            "ptlab:independent",
                        ),
                    ),
                    None => (
                        String::new(),
                        Err(Skip(format!("no scene file exists of {:?}", s.files))),
                    ),
                };
                if r != "ptlab" && outcome.is_ok() && ptlab_exr.is_file() {
                    agreement.push(agreement_row(&s.name, run, r, &exr, &ptlab_exr));
                }
                csv.append(&row(&s.name, run, r, &file_str, &profile, outcome))?;
            }
            eprintln!(
                "{} run {run}: done ({:.1} s elapsed)",
                s.name,
                t0.elapsed().as_secs_f64()
            );
        }
    }
    let rows = csv.read_all()?;
    write_csv(
        &results.join(format!("{}_ratios.csv", args.profile)),
        &report_peers::RATIO_HEADER,
        &ratios(&rows, &profile),
    )?;
    write_csv(
        &results.join(format!("{}_agreement.csv", args.profile)),
        &report_peers::AGREEMENT_HEADER,
        &agreement,
    )?;

    if let Some(ee) = &profile.equal_error {
        equal_error(&ctx, ee, &profile, &args, &results)?;
    }

    let provenance = serde_json::json!({
        "experiment": "peers",
        "profile": args.profile,
        "config": profile,
        "git_commit": GIT_COMMIT,
        "crate_version": CRATE_VERSION,
        "machine": Machine::detect(),
        "mitsuba": mitsuba_versions(&ctx),
        "mitsuba_skipped": ctx.mitsuba_missing,
        "cycles": profile.cycles.then(|| cycles_version(&ctx)),
        "cycles_skipped": ctx.cycles_missing,
        "measurement": "render call only: wall clock and getrusage(RUSAGE_SELF) user+system \
            CPU across it (all threads), in each renderer's own subprocess; peak RSS = \
            ru_maxrss of that process; llvm variants after one warm-up render, Cycles \
            after a 1-spp warm-up render",
        "loadavg_end": std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim(),
        "elapsed_s": t0.elapsed().as_secs_f64(),
    });
    write_json(&results.join(format!("{}.json", args.profile)), &provenance)?;
    let section = report_peers::section_for(&args.out.join("results"), &args.profile)?
        .context("results just written are missing")?;
    ptlab::film::write_atomic(&results.join(format!("{}.md", args.profile)), |tmp| {
        std::fs::write(tmp, &section).map_err(|e| ptlab::Error::io(tmp, e))
    })?;
    let _ = std::fs::remove_dir_all(&ctx.tmp);
    eprintln!(
        "wrote {} in {:.1} s",
        results.display(),
        t0.elapsed().as_secs_f64()
    );
    print!("{section}");
    Ok(())
}

fn defines(res: u32, max_depth: i32) -> Vec<(String, String)> {
    vec![
        ("res".into(), res.to_string()),
        ("max_depth".into(), max_depth.to_string()),
    ]
}

fn expand(root: &Path, s: &str) -> PathBuf {
    let ext = |var: &str, dflt: &str| {
        std::env::var(var)
            .map(PathBuf::from)
            .unwrap_or_else(|_| root.join(dflt))
    };
    if let Some(rest) = s.strip_prefix("$EXTERNAL_SCENES/") {
        ext("PTLAB_EXTERNAL_SCENES", "../shared/scenes").join(rest)
    } else if let Some(rest) = s.strip_prefix("$EXTERNAL_REFERENCES/") {
        ext("PTLAB_EXTERNAL_REFERENCES", "../shared/references").join(rest)
    } else {
        root.join(s)
    }
}

fn resolve_scene(root: &Path, files: &[String]) -> Option<PathBuf> {
    files.iter().map(|f| expand(root, f)).find(|p| p.is_file())
}

/// `None` when `python -c "import mitsuba"` works, else the reason.
fn check_mitsuba(python: &str) -> Option<String> {
    check_import(python, "mitsuba, drjit")
}

/// `None` when `python -c "import <modules>"` works, else the reason.
fn check_import(python: &str, modules: &str) -> Option<String> {
    match Command::new(python)
        .args(["-c", &format!("import {modules}")])
        .output()
    {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(format!(
            "`{python} -c \"import {modules}\"` failed: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )),
        Err(e) => Some(format!("cannot run `{python}`: {e}")),
    }
}

fn cycles_version(ctx: &Ctx) -> serde_json::Value {
    if ctx.cycles_missing.is_some() {
        return serde_json::Value::Null;
    }
    Command::new(&ctx.cycles_python)
        .args(["-c", "import bpy; print(bpy.app.version_string)"])
        .output()
        .ok()
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .last()
                .map(str::to_string)
        })
        .map_or(serde_json::Value::Null, serde_json::Value::String)
}

/// The peer's image of one run against ptlab's of the same run: per-channel mean ratio
/// (peer ÷ ptlab) and relMSE (`metrics::compare`, ptlab's image as the reference).
fn agreement_row(scene: &str, run: u32, peer: &str, exr: &Path, ptlab: &Path) -> Vec<String> {
    let mut r = vec![scene.to_string(), run.to_string(), peer.to_string()];
    let scored = ptlab::film::exr_io::read_rgb(ptlab)
        .map_err(anyhow::Error::from)
        .and_then(|reference| score(exr, &reference));
    match scored {
        Ok(c) => {
            let ratio: Vec<f64> = (0..3).map(|i| c.mean_test[i] / c.mean_ref[i]).collect();
            r.extend(["ok".to_string(), String::new()]);
            r.extend(ratio.iter().map(|x| fmt(*x)));
            r.extend([fmt(ratio.iter().sum::<f64>() / 3.0), fmt(c.relmse)]);
        }
        Err(e) => {
            r.extend(["skipped".to_string(), format!("{e:#}")]);
            r.extend(std::iter::repeat_n(String::new(), 5));
        }
    }
    r
}

fn mitsuba_versions(ctx: &Ctx) -> serde_json::Value {
    if ctx.mitsuba_missing.is_some() {
        return serde_json::Value::Null;
    }
    Command::new(&ctx.python)
        .args([
            "-c",
            "import mitsuba, drjit, json; print(json.dumps({'mitsuba': mitsuba.__version__, 'drjit': drjit.__version__}))",
        ])
        .output()
        .ok()
        .and_then(|o| serde_json::from_slice(&o.stdout).ok())
        .unwrap_or(serde_json::Value::Null)
}

/// Runs one render of `renderer` (`ptlab`, `ptlab-<accel>` or `mitsuba-<variant>`) and reads back its own
/// measurement of the render call. `exr` keeps the image; `sampler` is ptlab's
/// (`ptlab:<name>[:<randomize>]`).
#[allow(clippy::too_many_arguments)]
fn measure(
    ctx: &Ctx,
    renderer: &str,
    scene: &Path,
    defines: &[(String, String)],
    spp: u32,
    threads: usize,
    seed: u64,
    exr: Option<&Path>,
    sampler: &str,
) -> Result<Measured, Skip> {
    let out_exr = exr
        .map(Path::to_path_buf)
        .unwrap_or_else(|| ctx.tmp.join("peer.exr"));
    let start = Instant::now();
    if renderer == "ptlab" || renderer.starts_with("ptlab-") {
        let stats = ctx.tmp.join("stats.json");
        let mut c = Command::new(&ctx.ptlab);
        c.arg("render").arg(scene);
        match renderer.strip_prefix("ptlab-") {
            Some(k) if k.parse::<ptlab::kernel::KernelMode>().is_ok() => {
                c.args(["--kernel", k]);
            }
            Some(accel) => {
                c.args(["--accel", accel]);
            }
            None => {}
        }
        for (k, v) in defines {
            c.arg("-D").arg(format!("{k}={v}"));
        }
        let mut parts = sampler.trim_start_matches("ptlab:").split(':');
        c.args(["--sampler", parts.next().unwrap_or("independent")]);
        if let Some(r) = parts.next() {
            c.args(["--randomize", r]);
        }
        c.args(["--spp", &spp.to_string()])
            .args(["--threads", &threads.to_string()])
            .args(["--seed", &seed.to_string()])
            .arg("--quiet")
            .arg("--stats")
            .arg(&stats)
            .arg("-o")
            .arg(&out_exr)
            .current_dir(&ctx.root);
        let o = c
            .output()
            .map_err(|e| Skip(format!("cannot run ptlab: {e}")))?;
        let process_wall_s = start.elapsed().as_secs_f64();
        if !o.status.success() {
            return Err(Skip(format!(
                "ptlab failed: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            )));
        }
        let v: serde_json::Value = std::fs::read_to_string(&stats)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| Skip(format!("{}: unreadable stats", stats.display())))?;
        let res = &v["resources"];
        let prov = &v["provenance"];
        let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
        Ok(Measured {
            width: prov["width"].as_u64().unwrap_or(0) as u32,
            height: prov["height"].as_u64().unwrap_or(0) as u32,
            samples: v["run"]["kernel"]["samples"].as_u64().unwrap_or(0),
            render_wall_s: f(&res["render_wall_s"]),
            render_cpu_s: f(&res["render_cpu_s"]),
            peak_rss_bytes: res["peak_rss_bytes"].as_u64().unwrap_or(0),
            process_wall_s,
            accel: prov["accel"].as_str().unwrap_or("").to_string(),
            kernel: prov["kernel"].as_str().unwrap_or("").to_string(),
        })
    } else {
        let (mut c, script) = if renderer == "cycles" {
            if let Some(r) = &ctx.cycles_missing {
                return Err(Skip(r.clone()));
            }
            let mut c = Command::new(&ctx.cycles_python);
            c.arg(ctx.root.join("scripts/peers_cycles.py"))
                .arg(scene)
                .arg("--warmup");
            (c, "peers_cycles.py")
        } else {
            if let Some(r) = &ctx.mitsuba_missing {
                return Err(Skip(r.clone()));
            }
            let variant = renderer.trim_start_matches("mitsuba-");
            let mut c = Command::new(&ctx.python);
            c.arg(ctx.root.join("scripts/peers_mitsuba.py"))
                .arg(scene)
                .args(["--variant", variant]);
            if variant.starts_with("llvm") || variant.starts_with("cuda") {
                c.arg("--warmup");
            }
            (c, "peers_mitsuba.py")
        };
        c.args(["--spp", &spp.to_string()])
            .args(["--threads", &threads.to_string()])
            .args(["--seed", &seed.to_string()]);
        for (k, v) in defines {
            c.arg("-D").arg(format!("{k}={v}"));
        }
        if exr.is_some() {
            c.arg("--exr").arg(&out_exr);
        }
        let o = c
            .output()
            .map_err(|e| Skip(format!("cannot run {}: {e}", ctx.python)))?;
        let process_wall_s = start.elapsed().as_secs_f64();
        let stdout = String::from_utf8_lossy(&o.stdout);
        let last = stdout.lines().last().unwrap_or("");
        let v: serde_json::Value = serde_json::from_str(last).unwrap_or(serde_json::Value::Null);
        if let Some(r) = v["skipped"].as_str() {
            return Err(Skip(r.to_string()));
        }
        if !o.status.success() || v.is_null() {
            let err = String::from_utf8_lossy(&o.stderr);
            return Err(Skip(format!(
                "{script} failed ({}): {}",
                o.status,
                err.lines().last().unwrap_or("")
            )));
        }
        let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
        Ok(Measured {
            width: v["width"].as_u64().unwrap_or(0) as u32,
            height: v["height"].as_u64().unwrap_or(0) as u32,
            samples: v["samples"].as_u64().unwrap_or(0),
            render_wall_s: f(&v["render_wall_s"]),
            render_cpu_s: f(&v["render_cpu_s"]),
            peak_rss_bytes: v["peak_rss_bytes"].as_u64().unwrap_or(0),
            process_wall_s,
            accel: String::new(),
            kernel: String::new(),
        })
    }
}

fn row(
    scene: &str,
    run: u32,
    renderer: &str,
    file: &str,
    p: &Profile,
    outcome: Result<Measured, Skip>,
) -> Vec<String> {
    let mut r = vec![scene.to_string(), run.to_string(), renderer.to_string()];
    match outcome {
        Ok(m) => {
            r.extend([
                "ok".into(),
                String::new(),
                file.into(),
                m.width.to_string(),
                m.height.to_string(),
                p.spp.to_string(),
                p.threads.to_string(),
                m.samples.to_string(),
                fmt(m.render_wall_s),
                fmt(m.render_cpu_s),
                fmt(m.samples as f64 / m.render_cpu_s),
                fmt(m.samples as f64 / m.render_wall_s),
                format!("{:.1}", m.peak_rss_bytes as f64 / (1u64 << 20) as f64),
                fmt(m.process_wall_s),
                m.accel,
                m.kernel,
            ]);
        }
        Err(Skip(reason)) => {
            eprintln!("{scene} run {run} {renderer}: skipped: {reason}");
            r.extend(["skipped".into(), reason, file.into()]);
            r.extend(std::iter::repeat_n(String::new(), HEADER.len() - 6));
        }
    }
    r
}

fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r.get(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

/// Per scene × peer and metric: ptlab's rate over the peer's within each run (the pair
/// rendered back to back), then min/median/max over runs.
fn ratios(rows: &[BTreeMap<String, String>], p: &Profile) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let ok = |r: &&BTreeMap<String, String>| r["status"] == "ok";
    for s in &p.scenes {
        let of = |renderer: &str| -> BTreeMap<String, &BTreeMap<String, String>> {
            rows.iter()
                .filter(ok)
                .filter(|r| r["scene"] == s.name && r["renderer"] == renderer)
                .map(|r| (r["run"].clone(), r))
                .collect()
        };
        for ours_name in p.ours() {
            let ours = of(&ours_name);
            // A second backend is also set against the default one, run by run.
            let mut peers = p.peers();
            if ours_name != "ptlab" {
                peers.push("ptlab".into());
            }
            for peer_name in peers {
                let v = target_key(&peer_name);
                let peer = of(&peer_name);
                for metric in ["samples_per_cpu_s", "samples_per_wall_s"] {
                    let rs: Vec<f64> = ours
                        .iter()
                        .filter_map(|(run, a)| {
                            peer.get(run).map(|b| num(a, metric) / num(b, metric))
                        })
                        .collect();
                    let n = rs.iter().filter(|x| x.is_finite()).count();
                    let (lo, med, hi) = min_med_max(rs);
                    let target = if peer_name == "ptlab" {
                        f64::NAN
                    } else {
                        p.targets.get(v).copied().unwrap_or(f64::NAN)
                    };
                    let ours_med = min_med_max(ours.values().map(|r| num(r, metric)).collect()).1;
                    let peer_med = min_med_max(peer.values().map(|r| num(r, metric)).collect()).1;
                    out.push(vec![
                        s.name.clone(),
                        peer_name.clone(),
                        metric.to_string(),
                        n.to_string(),
                        fmt(ours_med),
                        fmt(peer_med),
                        fmt(lo),
                        fmt(med),
                        fmt(hi),
                        if metric == "samples_per_cpu_s" {
                            fmt(target)
                        } else {
                            String::new()
                        },
                        if metric == "samples_per_cpu_s" && target.is_finite() && n > 0 {
                            (med >= target).to_string()
                        } else {
                            String::new()
                        },
                        ours_name.clone(),
                    ]);
                }
            }
        }
    }
    out
}

/// Renders each error scene at its reference's parameters with every renderer at every spp
/// level, scores relMSE against the reference, and derives the CPU time to the target.
fn equal_error(
    ctx: &Ctx,
    ee: &EqualError,
    p: &Profile,
    args: &ExperimentArgs,
    results: &Path,
) -> Result<()> {
    let path = results.join(format!("{}_equal_error.csv", args.profile));
    let _ = std::fs::remove_file(&path);
    let mut csv = ResumableCsv::open(&path, &ERROR_HEADER, 3, 1)?;
    let mut renderers: Vec<String> = ee.samplers.iter().map(|s| format!("ptlab:{s}")).collect();
    renderers.extend(ee.variants.iter().map(|v| format!("mitsuba-{v}")));
    for s in &ee.scenes {
        let reference = expand(&ctx.root, &s.reference);
        let file = resolve_scene(&ctx.root, &s.files);
        let loaded = match (&file, load_reference(&reference)) {
            (Some(f), Ok(r)) => Ok((f.clone(), r)),
            (None, _) => Err(format!("no scene file exists of {:?}", s.files)),
            (_, Err(e)) => Err(format!("{e:#}")),
        };
        for r in &renderers {
            for &spp in &ee.spp {
                let mut line = vec![s.name.clone(), r.clone(), spp.to_string()];
                let res = match &loaded {
                    Err(e) => Err(e.clone()),
                    Ok((f, (img, params))) => {
                        let exr = ctx.tmp.join("ee.exr");
                        let renderer = if r.starts_with("ptlab") { "ptlab" } else { r };
                        match measure(ctx, renderer, f, params, spp, p.threads, 0, Some(&exr), r) {
                            Err(Skip(e)) => Err(e),
                            Ok(m) => score(&exr, img)
                                .map(|c| (m, c))
                                .map_err(|e| format!("{e:#}")),
                        }
                    }
                };
                match res {
                    Ok((m, c)) => line.extend([
                        "ok".into(),
                        String::new(),
                        fmt(c.relmse),
                        fmt(c.mse),
                        fmt(m.render_cpu_s),
                        fmt(m.render_wall_s),
                    ]),
                    Err(e) => {
                        eprintln!("{} {r} {spp} spp: skipped: {e}", s.name);
                        line.extend(["skipped".into(), e]);
                        line.extend(std::iter::repeat_n(String::new(), 4));
                    }
                }
                csv.append(&line)?;
            }
        }
    }
    let rows = csv.read_all()?;
    let mut ttt = Vec::new();
    for s in &ee.scenes {
        let mut chart = Chart::new(
            &format!("{}: relMSE vs CPU time ({} threads)", s.name, p.threads),
            "render CPU seconds",
            "relMSE",
        )
        .log_log();
        for r in &renderers {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|x| x["scene"] == s.name && x["renderer"] == *r && x["status"] == "ok")
                .map(|x| (num(x, "render_cpu_s"), num(x, "relmse")))
                .filter(|(t, e)| *t > 0.0 && *e > 0.0)
                .collect();
            let (secs, method) = time_to_target(&pts, ee.relmse_target);
            ttt.push(vec![
                s.name.clone(),
                r.clone(),
                fmt(ee.relmse_target),
                fmt(secs),
                method.to_string(),
            ]);
            if pts.len() >= 2 {
                chart.series.push(Series::new(r.clone(), pts));
            }
        }
        if !chart.series.is_empty() {
            chart.series.push(Series::guide(
                "target",
                vec![
                    (1e-3, ee.relmse_target),
                    (
                        rows.iter()
                            .map(|x| num(x, "render_cpu_s"))
                            .filter(|t| t.is_finite())
                            .fold(1e-2, f64::max),
                        ee.relmse_target,
                    ),
                ],
            ));
            chart.write(
                &args
                    .out
                    .join("figures")
                    .join(format!("peers_{}_error_{}", args.profile, s.name)),
            )?;
        }
    }
    write_csv(
        &results.join(format!("{}_time_to_error.csv", args.profile)),
        &report_peers::TTE_HEADER,
        &ttt,
    )?;
    Ok(())
}

/// The reference image and the `-D` parameters it was made with (`scene_params` of the
/// provenance JSON beside it).
type Reference = (ptlab::film::exr_io::RgbImage, Vec<(String, String)>);

fn load_reference(path: &Path) -> Result<Reference> {
    let img = ptlab::film::exr_io::read_rgb(path)?;
    let json = path.with_extension("json");
    let prov: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&json).with_context(|| format!("reading {}", json.display()))?,
    )
    .with_context(|| format!("parsing {}", json.display()))?;
    let params = prov["scene_params"]
        .as_object()
        .with_context(|| format!("{}: no scene_params", json.display()))?
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                v.as_str()
                    .map(str::to_string)
                    .unwrap_or_else(|| v.to_string()),
            )
        })
        .collect();
    Ok((img, params))
}

fn score(
    exr: &Path,
    reference: &ptlab::film::exr_io::RgbImage,
) -> Result<ptlab::metrics::Comparison> {
    let test = ptlab::film::exr_io::read_rgb(exr)?;
    if (test.width, test.height) != (reference.width, reference.height) {
        bail!(
            "{}: {}x{} image, reference is {}x{}",
            exr.display(),
            test.width,
            test.height,
            reference.width,
            reference.height
        );
    }
    Ok(compare(&Inputs {
        width: test.width,
        height: test.height,
        test: &test.pixels,
        reference: &reference.pixels,
        test_stderr: None,
        ref_stderr: None,
    })?)
}

/// CPU seconds at which relMSE reaches `target`, from (seconds, relMSE) points sorted by
/// time: log-log interpolation between the two levels that bracket it; outside the
/// measured range, extrapolation from the nearest level with relMSE ∝ 1/time (the rate of
/// an unbiased estimator at constant cost per sample), flagged in the method column.
fn time_to_target(pts: &[(f64, f64)], target: f64) -> (f64, &'static str) {
    let mut p = pts.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some(&first) = p.first() else {
        return (f64::NAN, "no data");
    };
    if first.1 <= target {
        return (
            first.0 * first.1 / target,
            "extrapolated below the first level",
        );
    }
    for w in p.windows(2) {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        if e1 <= target && e0 > target {
            let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            return ((t0.ln() + f * (t1.ln() - t0.ln())).exp(), "interpolated");
        }
    }
    let last = *p.last().expect("non-empty");
    (
        last.0 * last.1 / target,
        "extrapolated beyond the last level",
    )
}
