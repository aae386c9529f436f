//! `rays`: traversal rates of every acceleration backend on the same captured rays, and
//! in-render ray throughput against each backend's raw rate (issue #9: "in-render ray
//! throughput ≥ 70 % of the raw traversal rate on the same scene's rays"; issue #15:
//! `wide` raw traversal ≥ 2.5× obvhs' CWBVH on the same rays).
//!
//! Per scene, single thread, the independent sampler:
//! 1. the scene is built once per backend (`accel::Backend`, profile key `backends`);
//! 2. a capture render (`kernel::capture`) with the first backend records every ray the
//!    kernel traces (up to `max_rays`) in the BVH's own form, with its kind and outcome —
//!    the one ray set every backend retraces;
//! 3. then, `runs` times, for each backend in turn:
//!    * the normal kernel renders the job with that backend's scene (its image and ray
//!      counts must be bit-identical to that backend's first render — and, for the
//!      capturing backend, to the capture render — else the run fails): the in-render
//!      rate is its closest-hit + shadow rays over its CPU seconds;
//!    * the captured rays are traced again by the backend alone, in the recorded order
//!      (`Accel::closest_raw` / `occluded_raw`); each outcome must equal the capture's
//!      (exactly for the capturing backend; another backend may differ on rays through
//!      shared edges, counted as `raw_mismatches` and bounded by 10⁻⁴ of the rays); then
//!      closest-hit and shadow rays separately for the breakdown. The raw rate is rays
//!      over CPU seconds.
//!
//! `skipped_shadow_rays` counts the capture render's emitter samples whose BSDF value was
//! zero, for which ptlab traces no shadow ray and Mitsuba 3's `path` traces one: the
//! report scales its estimate of Mitsuba's own in-render ÷ raw by it.
//!
//! Ratios are formed within each run (in-render ÷ raw of one backend; raw ÷ cwbvh's raw;
//! raw ÷ embree's raw, when this build has `--features embree`),
//! then min/median/max over runs; in-render ÷ raw is the share of the render that would
//! remain if everything but traversal were free. CPU seconds come from `getrusage` (the
//! process is single-threaded here), so load from other processes does not shorten a rate
//! as wall time would; wall-clock rates are in the CSV too. The `simd` column names the
//! node-test path `wide` ran (`avx512`, `avx2`, `sse2`, `scalar`); the JSON names the CPU.
//!
//! ```text
//! cargo run --release --bin rays -- --profile quick [--out reports]
//! ```
//!
//! Outputs under `--out` (default `reports/`): `results/rays/<profile>.csv` (one row per
//! scene × run × backend), `<profile>_summary.csv` (per scene and backend: medians, ratio
//! and speedup min/median/max, targets, met), `<profile>.json` (provenance, and the scenes
//! measured so far). Both CSVs are rewritten after each scene: an interrupted run resumes
//! at the first scene not measured (a scene's runs are one side-by-side measurement); a
//! profile whose configuration changed refuses to resume into old results.

#[path = "common/mod.rs"]
mod common;

use anyhow::{Context, Result, bail};
use common::{
    ExperimentArgs, fmt, guard_profile, min_med_max, read_rows, repo_root, write_csv, write_json,
};
use ptlab::accel::Backend;
use ptlab::film::{PixelAccum, Rect};
use ptlab::kernel::capture::{CapturedRay, RayCapture, render_rect_captured};
use ptlab::kernel::{self, KernelStats};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::resources::Usage;
use ptlab::sampler::{SamplerConfig, build};
use ptlab::scene::{Scene, load};
use serde::{Deserialize, Serialize};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneSpec {
    name: String,
    /// Candidate scene files, first existing wins (`$EXTERNAL_SCENES/` expanded).
    files: Vec<String>,
}

fn all_backends() -> Vec<Backend> {
    Backend::available()
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Profile {
    scenes: Vec<SceneSpec>,
    res: u32,
    spp: u32,
    max_depth: i32,
    /// Rounds per scene (each renders and retraces with every backend).
    runs: u32,
    /// Rays captured at most (32 bytes each); later rays are counted, not retraced.
    max_rays: usize,
    /// Target of in-render ÷ raw rays per CPU-second.
    target: f64,
    /// Backends measured; the first one captures the rays (default: all this build has,
    /// cwbvh first). One this build lacks (`embree` without its cargo feature) is skipped
    /// with a note, and named under `skipped_backends` in the JSON.
    #[serde(default = "all_backends")]
    backends: Vec<Backend>,
    /// Target of a backend's raw rate ÷ cwbvh's raw rate (issue #15: 2.5 for `wide`).
    #[serde(default)]
    speedup_target: Option<f64>,
}

pub const HEADER: [&str; 26] = [
    "scene",
    "run",
    "backend",
    "simd",
    "status",
    "reason",
    "scene_file",
    "triangles",
    "closest_rays",
    "shadow_rays",
    "skipped_shadow_rays",
    "captured_rays",
    "render_cpu_s",
    "render_wall_s",
    "in_render_rays_per_cpu_s",
    "in_render_rays_per_wall_s",
    "raw_cpu_s",
    "raw_wall_s",
    "raw_rays_per_cpu_s",
    "raw_rays_per_wall_s",
    "raw_closest_per_cpu_s",
    "raw_shadow_per_cpu_s",
    "raw_mismatches",
    "ratio_cpu",
    "raw_speedup_vs_cwbvh",
    "raw_vs_embree",
];

pub const SUMMARY_HEADER: [&str; 20] = [
    "scene",
    "backend",
    "simd",
    "runs",
    "triangles",
    "in_render_rays_per_cpu_s",
    "raw_rays_per_cpu_s",
    "raw_closest_per_cpu_s",
    "raw_shadow_per_cpu_s",
    "ratio_min",
    "ratio_median",
    "ratio_max",
    "target",
    "meets_target",
    "raw_speedup_min",
    "raw_speedup_median",
    "raw_speedup_max",
    "speedup_target",
    "meets_speedup_target",
    "raw_vs_embree_median",
];

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "rays",
        "rays",
        "Raw traversal of every acceleration backend and in-render ray throughput on the same rays",
    );
    let root = repo_root()?;
    let mut p: Profile = args.load_profile(&root)?;
    let skipped: Vec<Backend> = p
        .backends
        .iter()
        .copied()
        .filter(|b| !b.is_available())
        .collect();
    for b in &skipped {
        eprintln!("rays: backend `{b}` skipped: not in this build (cargo feature `{b}`)");
    }
    p.backends.retain(|b| b.is_available());
    if p.backends.is_empty() {
        bail!("profile `{}`: `backends` is empty", args.profile);
    }
    let results = args.results_dir();
    std::fs::create_dir_all(&results)?;
    let t0 = Instant::now();
    let csv_path = results.join(format!("{}.csv", args.profile));
    let summary_path = results.join(format!("{}_summary.csv", args.profile));
    let json_path = results.join(format!("{}.json", args.profile));
    // Resuming: a scene's runs are one side-by-side measurement (ratios are formed within
    // each run), so the unit of resumption is the scene. The JSON lists the scenes whose
    // rows are complete; they are kept, the others measured.
    guard_profile(&json_path, &p)?;
    let done: Vec<String> = std::fs::read_to_string(&json_path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| serde_json::from_value(v["scenes_done"].clone()).ok())
        .unwrap_or_default();
    let keep = |path: &Path, header: &[&str]| -> Result<Vec<Vec<String>>> {
        if done.is_empty() || !path.is_file() {
            return Ok(Vec::new());
        }
        Ok(read_rows(path)?
            .into_iter()
            .filter(|r| done.contains(&r["scene"]))
            .map(|r| {
                header
                    .iter()
                    .map(|h| r.get(*h).cloned().unwrap_or_default())
                    .collect()
            })
            .collect())
    };
    let mut rows = keep(&csv_path, &HEADER)?;
    let mut summary = keep(&summary_path, &SUMMARY_HEADER)?;
    let mut scenes_done = done.clone();
    if !done.is_empty() {
        eprintln!("resuming: {} already measured", done.join(", "));
    }
    let provenance = |scenes_done: &[String], complete: bool| {
        serde_json::json!({
            "experiment": "rays",
            "profile": args.profile,
            "config": p,
            "scenes_done": scenes_done,
            "complete": complete,
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": Machine::detect(),
            "wide_simd_path": ptlab::accel::wide::SimdPath::detect().name(),
            "skipped_backends": skipped,
            "threads": 1,
            "sampler": "independent",
            "measurement": "one thread; CPU seconds from getrusage(RUSAGE_SELF) across the \
                normal kernel's render of the whole job with each backend (in-render) and \
                across each backend's traversal of the rays captured with the first backend, \
                in recorded order (raw); ratios within each run",
            "loadavg_end": common::loadavg(),
            "elapsed_s": t0.elapsed().as_secs_f64(),
        })
    };
    for s in &p.scenes {
        if done.contains(&s.name) {
            continue;
        }
        let file = s
            .files
            .iter()
            .map(|f| expand(&root, f))
            .find(|f| f.is_file());
        let Some(file) = file else {
            eprintln!("{}: skipped, no scene file exists of {:?}", s.name, s.files);
            let mut r = vec![
                s.name.clone(),
                String::new(),
                String::new(),
                String::new(),
                "skipped".into(),
                format!("no scene file exists of {:?}", s.files),
            ];
            r.resize(HEADER.len(), String::new());
            rows.push(r);
            continue;
        };
        let scene_rows = measure_scene(&s.name, &file, &p)?;
        for &b in &p.backends {
            let of: Vec<&Measured> = scene_rows.iter().filter(|m| m.backend == b).collect();
            let med = |f: &dyn Fn(&Measured) -> f64| min_med_max(of.iter().map(|m| f(m)).collect());
            let (lo, mid, hi) = med(&|m| m.ratio());
            let (slo, smid, shi) = med(&|m| m.speedup.unwrap_or(f64::NAN));
            summary.push(vec![
                s.name.clone(),
                b.name().into(),
                of[0].simd.clone(),
                of.len().to_string(),
                of[0].triangles.to_string(),
                fmt(med(&|m| m.in_render_cpu_rate()).1),
                fmt(med(&|m| m.raw_cpu_rate()).1),
                fmt(med(&|m| m.closest as f64 / m.closest_cpu_s).1),
                fmt(med(&|m| m.shadow as f64 / m.shadow_cpu_s).1),
                fmt(lo),
                fmt(mid),
                fmt(hi),
                fmt(p.target),
                (mid >= p.target).to_string(),
                fmt(slo),
                fmt(smid),
                fmt(shi),
                p.speedup_target.map_or(String::new(), fmt),
                match (p.speedup_target, b) {
                    (Some(t), Backend::Wide) => (smid >= t).to_string(),
                    _ => String::new(),
                },
                fmt(med(&|m| m.vs_embree.unwrap_or(f64::NAN)).1),
            ]);
            eprintln!(
                "{} {:>5}: in-render ÷ raw = {mid:.3} (min {lo:.3}, max {hi:.3}), raw ÷ cwbvh = {smid:.3} (min {slo:.3}, max {shi:.3}), {:.1} s elapsed",
                s.name,
                b.name(),
                t0.elapsed().as_secs_f64()
            );
        }
        for m in &scene_rows {
            rows.push(m.row(&s.name, &file));
        }
        // This scene is complete: rows first, then the JSON that says so.
        write_csv(&csv_path, &HEADER, &rows)?;
        write_csv(&summary_path, &SUMMARY_HEADER, &summary)?;
        scenes_done.push(s.name.clone());
        write_json(&json_path, &provenance(&scenes_done, false))?;
    }
    write_csv(&csv_path, &HEADER, &rows)?;
    write_csv(&summary_path, &SUMMARY_HEADER, &summary)?;
    write_json(&json_path, &provenance(&scenes_done, true))?;
    eprintln!(
        "wrote {} in {:.1} s",
        results.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn expand(root: &Path, s: &str) -> PathBuf {
    match s.strip_prefix("$EXTERNAL_SCENES/") {
        Some(rest) => std::env::var("PTLAB_EXTERNAL_SCENES")
            .map(PathBuf::from)
            .unwrap_or_else(|_| root.join("../shared/scenes"))
            .join(rest),
        None => root.join(s),
    }
}

/// One run of one scene with one backend.
struct Measured {
    run: u32,
    backend: Backend,
    simd: String,
    triangles: usize,
    stats: KernelStats,
    /// The capture render's emitter samples with a zero BSDF value, for which no shadow
    /// ray was traced (`RayLog::skipped_shadows`; Mitsuba 3's `path` traces them).
    skipped_shadows: u64,
    captured: usize,
    render_cpu_s: f64,
    render_wall_s: f64,
    raw_cpu_s: f64,
    raw_wall_s: f64,
    closest: usize,
    closest_cpu_s: f64,
    shadow: usize,
    shadow_cpu_s: f64,
    mismatches: usize,
    /// Raw rate ÷ cwbvh's raw rate in the same run (when cwbvh is measured).
    speedup: Option<f64>,
    /// Raw rate ÷ Embree's raw rate in the same run (when embree is measured): the
    /// issue's goal for `wide` is ≥ 1.
    vs_embree: Option<f64>,
}

impl Measured {
    fn in_render_cpu_rate(&self) -> f64 {
        self.stats.total_rays() as f64 / self.render_cpu_s
    }
    fn raw_cpu_rate(&self) -> f64 {
        self.captured as f64 / self.raw_cpu_s
    }
    fn ratio(&self) -> f64 {
        self.in_render_cpu_rate() / self.raw_cpu_rate()
    }
    fn row(&self, scene: &str, file: &Path) -> Vec<String> {
        vec![
            scene.to_string(),
            self.run.to_string(),
            self.backend.name().into(),
            self.simd.clone(),
            "ok".into(),
            String::new(),
            file.display().to_string(),
            self.triangles.to_string(),
            self.stats.rays.to_string(),
            self.stats.shadow_rays.to_string(),
            self.skipped_shadows.to_string(),
            self.captured.to_string(),
            fmt(self.render_cpu_s),
            fmt(self.render_wall_s),
            fmt(self.in_render_cpu_rate()),
            fmt(self.stats.total_rays() as f64 / self.render_wall_s),
            fmt(self.raw_cpu_s),
            fmt(self.raw_wall_s),
            fmt(self.raw_cpu_rate()),
            fmt(self.captured as f64 / self.raw_wall_s),
            fmt(self.closest as f64 / self.closest_cpu_s),
            fmt(self.shadow as f64 / self.shadow_cpu_s),
            self.mismatches.to_string(),
            fmt(self.ratio()),
            self.speedup.map_or(String::new(), fmt),
            self.vs_embree.map_or(String::new(), fmt),
        ]
    }
}

/// CPU and wall seconds of `f`.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (u0, w0) = (Usage::now(), Instant::now());
    let out = f();
    let wall = w0.elapsed().as_secs_f64();
    (out, Usage::now().cpu_s - u0.cpu_s, wall)
}

/// The SIMD path of `wide` (`accel.describe()` is `wide (avx2)`); `-` for the others
/// (`embree` picks its own ISA inside the library).
fn simd_of(scene: &Scene) -> String {
    let d = scene.accel().describe();
    match d.strip_prefix("wide (") {
        Some(r) => r.trim_end_matches(')').to_string(),
        None => "-".into(),
    }
}

fn measure_scene(name: &str, file: &Path, p: &Profile) -> Result<Vec<Measured>> {
    let defines = [
        ("res".to_string(), p.res.to_string()),
        ("max_depth".to_string(), p.max_depth.to_string()),
    ];
    let desc = load(file, &defines).with_context(|| format!("loading {}", file.display()))?;
    let scenes: Vec<(Backend, Scene)> = p
        .backends
        .iter()
        .map(|&b| Ok((b, Scene::build_with(desc.clone(), b)?)))
        .collect::<Result<_>>()?;
    let sampler = build(&SamplerConfig::named("independent"))?;
    let first = &scenes[0].1;
    kernel::validate_job(first, &sampler, p.spp)?;
    let cam = first.camera();
    let rect = Rect::new(0, 0, cam.width, cam.height);
    let mut film = vec![PixelAccum::default(); rect.area() as usize];

    let mut capture = RayCapture::new(p.max_rays);
    let mut cap_stats = KernelStats::default();
    render_rect_captured(
        first,
        &sampler,
        rect,
        0..p.spp,
        &mut film,
        &mut cap_stats,
        &mut capture,
    );
    let skipped_shadows = capture.skipped_shadows;
    let rays = capture.rays;
    let (closest, shadow): (Vec<&CapturedRay>, Vec<&CapturedRay>) =
        rays.iter().partition(|r| !r.shadow);
    let tris = first.accel().triangle_count();
    if tris == 0 {
        bail!("{name}: no triangles, nothing for the BVH to trace");
    }
    eprintln!(
        "{name}: {tris} triangles, {} closest-hit + {} shadow rays, {} captured with {}",
        cap_stats.rays,
        cap_stats.shadow_rays,
        rays.len(),
        first.accel().describe()
    );
    // Each backend's own image and counts: the capture's for the capturing backend.
    let mut expected: Vec<Option<(KernelStats, Vec<PixelAccum>)>> = vec![None; scenes.len()];
    expected[0] = Some((cap_stats, film.clone()));

    let mut out = Vec::new();
    for run in 0..p.runs {
        let (mut cwbvh_rate, mut embree_rate) = (None, None);
        let mut this_run = Vec::new();
        for (k, (backend, scene)) in scenes.iter().enumerate() {
            let accel = scene.accel();
            film.fill(PixelAccum::default());
            let mut stats = KernelStats::default();
            let ((), render_cpu_s, render_wall_s) = timed(|| {
                kernel::render_rect(scene, &sampler, rect, 0..p.spp, &mut film, &mut stats)
            });
            match &expected[k] {
                Some((s, f)) if *s != stats || *f != film => bail!(
                    "{name} run {run} {backend}: the render differs from this backend's first render"
                ),
                Some(_) => {}
                None => expected[k] = Some((stats, film.clone())),
            }
            let (mismatches, raw_cpu_s, raw_wall_s) = timed(|| {
                rays.iter()
                    .filter(|r| {
                        let hit = if r.shadow {
                            accel.occluded_raw(&r.ray)
                        } else {
                            accel.closest_raw(&r.ray).is_some()
                        };
                        hit != r.hit
                    })
                    .count()
            });
            let allowed = if k == 0 { 0 } else { rays.len() / 10_000 };
            if mismatches > allowed {
                bail!(
                    "{name} run {run} {backend}: {mismatches} of {} retraced rays disagree with \
                     the capture render (at most {allowed} allowed)",
                    rays.len()
                );
            }
            let (h, closest_cpu_s, _) = timed(|| {
                closest
                    .iter()
                    .filter(|r| accel.closest_raw(&r.ray).is_some())
                    .count()
            });
            let (o, shadow_cpu_s, _) =
                timed(|| shadow.iter().filter(|r| accel.occluded_raw(&r.ray)).count());
            black_box((h, o));
            if [render_cpu_s, raw_cpu_s, closest_cpu_s, shadow_cpu_s]
                .iter()
                .any(|t| *t <= 0.0)
            {
                bail!(
                    "{name} run {run}: a timed pass took no measurable CPU time; raise the \
                     profile's res or spp"
                );
            }
            let m = Measured {
                run,
                backend: *backend,
                simd: simd_of(scene),
                triangles: tris,
                stats,
                skipped_shadows,
                captured: rays.len(),
                render_cpu_s,
                render_wall_s,
                raw_cpu_s,
                raw_wall_s,
                closest: closest.len(),
                closest_cpu_s,
                shadow: shadow.len(),
                shadow_cpu_s,
                mismatches,
                speedup: None,
                vs_embree: None,
            };
            match backend {
                Backend::Cwbvh => cwbvh_rate = Some(m.raw_cpu_rate()),
                Backend::Embree => embree_rate = Some(m.raw_cpu_rate()),
                Backend::Wide => {}
            }
            this_run.push(m);
        }
        for m in &mut this_run {
            m.speedup = cwbvh_rate.map(|c| m.raw_cpu_rate() / c);
            m.vs_embree = embree_rate.map(|e| m.raw_cpu_rate() / e);
        }
        out.extend(this_run);
    }
    Ok(out)
}
