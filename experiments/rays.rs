//! `rays`: in-render ray throughput against obvhs' raw traversal rate on the same rays
//! (issue #9: "in-render ray throughput ≥ 70 % of obvhs' raw traversal rate on the same
//! scene's rays").
//!
//! Per scene, single thread, the independent sampler:
//! 1. a capture render (`kernel::capture`) records every ray the kernel traces (up to
//!    `max_rays`) in the BVH's own form, with its kind and outcome;
//! 2. then, alternating `runs` times so that drift of the machine's load hits both alike:
//!    * the normal kernel renders the same job (`kernel::render_rect`; its image and ray
//!      counts must be bit-identical to the capture render's, else the run fails): the
//!      in-render rate is its closest-hit + shadow rays over its CPU seconds;
//!    * the captured rays are traced again by obvhs alone, in the recorded order
//!      (`Accel::closest_raw` / `occluded_raw`: `ray_traverse` / `ray_traverse_miss` with
//!      the triangle callback the scene uses); each outcome must equal the render's; then
//!      closest-hit and shadow rays separately for the breakdown. The raw rate is rays over
//!      CPU seconds.
//!
//! The ratio in-render ÷ raw is formed within each run, then min/median/max over runs; it
//! is the share of the render that would remain if everything but traversal were free,
//! i.e. roughly the fraction of render time spent in the BVH. CPU seconds come from
//! `getrusage` (the process is single-threaded here), so load from other processes does
//! not shorten a rate as wall time would; wall-clock rates are in the CSV too.
//!
//! ```text
//! cargo run --release --bin rays -- --profile quick [--out reports]
//! ```
//!
//! Outputs under `--out` (default `reports/`): `results/rays/<profile>.csv` (one row per
//! scene × run), `<profile>_summary.csv` (per scene: medians, ratio min/median/max,
//! target, met), `<profile>.json` (provenance).

#[path = "common/mod.rs"]
mod common;

use anyhow::{Context, Result, bail};
use common::{ExperimentArgs, fmt, min_med_max, repo_root, write_csv, write_json};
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

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Profile {
    scenes: Vec<SceneSpec>,
    res: u32,
    spp: u32,
    max_depth: i32,
    /// Alternating (render, raw) rounds per scene.
    runs: u32,
    /// Rays captured at most (32 bytes each); later rays are counted, not retraced.
    max_rays: usize,
    /// Target of in-render ÷ raw rays per CPU-second.
    target: f64,
}

pub const HEADER: [&str; 20] = [
    "scene",
    "run",
    "status",
    "reason",
    "scene_file",
    "triangles",
    "closest_rays",
    "shadow_rays",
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
    "ratio_cpu",
];

pub const SUMMARY_HEADER: [&str; 10] = [
    "scene",
    "runs",
    "triangles",
    "in_render_rays_per_cpu_s",
    "raw_rays_per_cpu_s",
    "ratio_min",
    "ratio_median",
    "ratio_max",
    "target",
    "meets_target",
];

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "rays",
        "rays",
        "In-render ray throughput vs obvhs' raw traversal of the same rays",
    );
    let root = repo_root()?;
    let p: Profile = args.load_profile(&root)?;
    let results = args.results_dir();
    std::fs::create_dir_all(&results)?;
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut summary = Vec::new();
    for s in &p.scenes {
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
                "skipped".into(),
                format!("no scene file exists of {:?}", s.files),
            ];
            r.resize(HEADER.len(), String::new());
            rows.push(r);
            continue;
        };
        let scene_rows = measure_scene(&s.name, &file, &p)?;
        let ratios: Vec<f64> = scene_rows.iter().map(|m| m.ratio()).collect();
        let (lo, med, hi) = min_med_max(ratios);
        let first = &scene_rows[0];
        summary.push(vec![
            s.name.clone(),
            scene_rows.len().to_string(),
            first.triangles.to_string(),
            fmt(min_med_max(scene_rows.iter().map(|m| m.in_render_cpu_rate()).collect()).1),
            fmt(min_med_max(scene_rows.iter().map(|m| m.raw_cpu_rate()).collect()).1),
            fmt(lo),
            fmt(med),
            fmt(hi),
            fmt(p.target),
            (med >= p.target).to_string(),
        ]);
        eprintln!(
            "{}: in-render ÷ raw rays per CPU-s = {med:.3} (min {lo:.3}, max {hi:.3}), {:.1} s elapsed",
            s.name,
            t0.elapsed().as_secs_f64()
        );
        for (run, m) in scene_rows.iter().enumerate() {
            rows.push(m.row(&s.name, run, &file));
        }
    }
    write_csv(
        &results.join(format!("{}.csv", args.profile)),
        &HEADER,
        &rows,
    )?;
    write_csv(
        &results.join(format!("{}_summary.csv", args.profile)),
        &SUMMARY_HEADER,
        &summary,
    )?;
    write_json(
        &results.join(format!("{}.json", args.profile)),
        &serde_json::json!({
            "experiment": "rays",
            "profile": args.profile,
            "config": p,
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": Machine::detect(),
            "threads": 1,
            "sampler": "independent",
            "measurement": "one thread; CPU seconds from getrusage(RUSAGE_SELF) across the \
                normal kernel's render of the whole job (in-render) and across obvhs' \
                traversal of the captured rays in recorded order (raw); ratio within each run",
            "loadavg_end": common::loadavg(),
            "elapsed_s": t0.elapsed().as_secs_f64(),
        }),
    )?;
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

/// One run of one scene.
struct Measured {
    triangles: usize,
    stats: KernelStats,
    captured: usize,
    render_cpu_s: f64,
    render_wall_s: f64,
    raw_cpu_s: f64,
    raw_wall_s: f64,
    closest: usize,
    closest_cpu_s: f64,
    shadow: usize,
    shadow_cpu_s: f64,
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
    fn row(&self, scene: &str, run: usize, file: &Path) -> Vec<String> {
        vec![
            scene.to_string(),
            run.to_string(),
            "ok".into(),
            String::new(),
            file.display().to_string(),
            self.triangles.to_string(),
            self.stats.rays.to_string(),
            self.stats.shadow_rays.to_string(),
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
            fmt(self.ratio()),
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

fn measure_scene(name: &str, file: &Path, p: &Profile) -> Result<Vec<Measured>> {
    let defines = [
        ("res".to_string(), p.res.to_string()),
        ("max_depth".to_string(), p.max_depth.to_string()),
    ];
    let desc = load(file, &defines).with_context(|| format!("loading {}", file.display()))?;
    let scene = Scene::build(desc)?;
    let sampler = build(&SamplerConfig::named("independent"))?;
    kernel::validate_job(&scene, &sampler, p.spp)?;
    let cam = scene.camera();
    let rect = Rect::new(0, 0, cam.width, cam.height);
    let mut film = vec![PixelAccum::default(); rect.area() as usize];

    let mut capture = RayCapture::new(p.max_rays);
    let mut cap_stats = KernelStats::default();
    render_rect_captured(
        &scene,
        &sampler,
        rect,
        0..p.spp,
        &mut film,
        &mut cap_stats,
        &mut capture,
    );
    let cap_film = film.clone();
    let rays = capture.rays;
    let (closest, shadow): (Vec<&CapturedRay>, Vec<&CapturedRay>) =
        rays.iter().partition(|r| !r.shadow);
    let accel = scene.accel();
    if accel.triangle_count() == 0 {
        bail!("{name}: no triangles, nothing for the BVH to trace");
    }
    eprintln!(
        "{name}: {} triangles, {} closest-hit + {} shadow rays, {} captured",
        accel.triangle_count(),
        cap_stats.rays,
        cap_stats.shadow_rays,
        rays.len()
    );

    let mut out = Vec::new();
    for run in 0..p.runs {
        film.fill(PixelAccum::default());
        let mut stats = KernelStats::default();
        let ((), render_cpu_s, render_wall_s) =
            timed(|| kernel::render_rect(&scene, &sampler, rect, 0..p.spp, &mut film, &mut stats));
        if stats != cap_stats || film != cap_film {
            bail!("{name} run {run}: the capture render differs from the normal render");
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
        if mismatches > 0 {
            bail!(
                "{name} run {run}: {mismatches} of {} retraced rays disagree with the render",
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
        out.push(Measured {
            triangles: accel.triangle_count(),
            stats,
            captured: rays.len(),
            render_cpu_s,
            render_wall_s,
            raw_cpu_s,
            raw_wall_s,
            closest: closest.len(),
            closest_cpu_s,
            shadow: shadow.len(),
            shadow_cpu_s,
        });
    }
    Ok(out)
}
