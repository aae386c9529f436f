//! `interactive`: frame-latency distributions of the interactive (progressive, 1 spp per
//! frame) mode per scheduler and thread count, and per MPI rank count (`mpi-static-rows`,
//! when built with `--features mpi`) — the slides' "750 ms → 14 ms per frame" figure, at
//! this machine's scale.
//!
//! A frame's latency is its wall time as `sched::render_interactive` measures it (film
//! clearing included) or, under MPI, rank 0's frame time including the Gatherv of the
//! frame (`interactive.frame_seconds` of `ptlab render --stats`). Percentiles are nearest-
//! rank (`sched::interactive::percentile`), as `ptlab render --interactive` reports them.
//! The first `warmup_frames` frames of every run are rendered but not recorded (page-in,
//! pool start-up, `balanced-rows`' pilot frame).
//!
//! ```text
//! cargo run --release --features mpi --bin interactive -- --profile quick [--out reports]
//! ```
//!
//! Outputs (under `--out`, default `reports/`): `results/interactive/<profile>.csv` (one row
//! per recorded frame; resumes by dropping partial runs), `<profile>.json` (provenance,
//! load average), `<profile>_summary.csv` (mean, p50, p90, p99, max per run), and
//! `figures/interactive_<scene>_cdf` (latency CDFs) and `interactive_<scene>_p50`
//! (median latency vs workers, log-log, with the linear ideal).

#[path = "common/mod.rs"]
mod common;

use anyhow::{Context, Result, bail};
use common::*;
use ptlab::film::Film;
use ptlab::plot::{Chart, LegendPosition, Series};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::sampler::registry::{self, SamplerConfig};
use ptlab::sched::interactive::percentile;
use ptlab::sched::{AnyScheduler, RenderJob, render_interactive, thread_pool};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One profile of `experiments/configs/interactive.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub scenes: Vec<String>,
    /// Rendered at `res`×`res`.
    pub res: u32,
    /// Recorded frames per run (after the warm-up frames).
    pub frames: u32,
    pub warmup_frames: u32,
    pub threads: Vec<usize>,
    /// Scheduler arguments as `ptlab render` takes them.
    pub schedulers: Vec<String>,
    #[serde(default)]
    pub mpi: Option<MpiProfile>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpiProfile {
    pub ranks: Vec<u32>,
    /// Threads per rank.
    pub threads: Vec<usize>,
    /// Gathered pixel format (`f32`, `f16`, `u8`).
    pub frame_format: String,
    #[serde(default = "default_mpiexec")]
    pub mpiexec: String,
}

fn default_mpiexec() -> String {
    "mpiexec.mpich".into()
}

const HEADER: [&str; 9] = [
    "scene",
    "backend",
    "scheduler",
    "ranks",
    "threads",
    "frame",
    "latency_s",
    "resolution",
    "git_commit",
];
const KEY_COLS: usize = 5;

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "interactive",
        "interactive",
        "Frame-latency distributions per scheduler",
    );
    let root = repo_root()?;
    let profile: Profile = args.load_profile(&root)?;
    if profile.frames == 0 || profile.threads.is_empty() || profile.threads.contains(&0) {
        bail!("frames ≥ 1 and thread counts ≥ 1 required");
    }
    let variants: Vec<AnyScheduler> = profile
        .schedulers
        .iter()
        .map(|s| parse_scheduler(s))
        .collect::<Result<_>>()?;
    let results = args.results_dir();
    let csv_path = results.join(format!("{}.csv", args.profile));
    let json_path = results.join(format!("{}.json", args.profile));
    guard_profile(&json_path, &profile)?;

    let mpi_note = match (&profile.mpi, cfg!(feature = "mpi")) {
        (None, _) => "no MPI part in this profile".to_string(),
        (Some(_), false) => "skipped: built without feature `mpi`".into(),
        (Some(mp), true) => mpi_note(&mp.mpiexec),
    };
    eprintln!("interactive: MPI {mpi_note}");
    let machine = Machine::detect();
    write_json(
        &json_path,
        &serde_json::json!({
            "experiment": "interactive",
            "profile": args.profile,
            "config": profile,
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": machine,
            "loadavg_at_start": loadavg(),
            "mpi": mpi_note,
            "sampler": "independent, seed 0",
            "latency": "wall time per 1-spp frame; MPI: rank 0's frame time incl. Gatherv",
        }),
    )?;

    let t0 = std::time::Instant::now();
    let total = profile.warmup_frames + profile.frames;
    let per_run = profile.frames as usize;
    let mut csv = ResumableCsv::open(&csv_path, &HEADER, KEY_COLS, per_run)?;
    let sampler = registry::build(&SamplerConfig {
        seed: 0,
        spp: total as u64,
        ..SamplerConfig::named("independent")
    })?;
    let res = profile.res;
    let rstr = format!("{res}x{res}");
    for name in &profile.scenes {
        let path = root.join(format!("data/scenes/{name}/scene.xml"));
        let mut desc = ptlab::scene::load(&path, &[])
            .with_context(|| format!("loading {}", path.display()))?;
        desc.film.width = res;
        desc.film.height = res;
        desc.camera.width = res;
        desc.camera.height = res;
        let scene = ptlab::scene::Scene::build_with(desc, args.accel)?;
        for &threads in &profile.threads {
            let pool = thread_pool(threads)?;
            for sched in &variants {
                let key = [
                    name.clone(),
                    "threads".to_string(),
                    ptlab::sched::Scheduler::name(sched),
                    "1".into(),
                    threads.to_string(),
                ];
                if csv.is_complete(&key) {
                    continue;
                }
                let mut film = Film::new(res, res);
                let mut job = RenderJob::new(&scene, &sampler, 0..total, threads);
                if sched.uses_rayon() {
                    job.pool = Some(&pool);
                }
                let st = render_interactive(sched, &job, &mut film, total, None)?;
                let lat: Vec<f64> = st
                    .frames
                    .iter()
                    .skip(profile.warmup_frames as usize)
                    .map(|f| f.latency_ns as f64 * 1e-9)
                    .collect();
                append_run(&mut csv, &key, &lat, &rstr)?;
            }
            eprintln!(
                "{name}: {threads} threads done ({:.1} s elapsed)",
                t0.elapsed().as_secs_f64()
            );
        }
        if let (true, Some(mp)) = (mpi_note.starts_with("run"), &profile.mpi) {
            for &ranks in &mp.ranks {
                for &threads in &mp.threads {
                    let key = [
                        name.clone(),
                        "mpi".to_string(),
                        format!("mpi-static-rows({})", mp.frame_format),
                        ranks.to_string(),
                        threads.to_string(),
                    ];
                    if csv.is_complete(&key) {
                        continue;
                    }
                    let lat = mpi_frames(mp, &path, res, ranks, threads, total)?;
                    let lat: Vec<f64> = lat
                        .into_iter()
                        .skip(profile.warmup_frames as usize)
                        .collect();
                    append_run(&mut csv, &key, &lat, &rstr)?;
                }
            }
            eprintln!(
                "{name}: MPI done ({:.1} s elapsed)",
                t0.elapsed().as_secs_f64()
            );
        }
    }

    let rows = csv.read_all()?;
    let summary = summarize(&rows)?;
    write_csv(
        &results.join(format!("{}_summary.csv", args.profile)),
        &SUMMARY_HEADER,
        &summary.iter().map(|s| s.to_csv()).collect::<Vec<_>>(),
    )?;
    plot(
        &args.profile,
        &profile,
        &rows,
        &summary,
        &args.out.join("figures"),
    )?;
    eprintln!(
        "wrote {} ({} rows) in {:.1} s",
        csv_path.display(),
        rows.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn append_run(csv: &mut ResumableCsv, key: &[String; 5], lat: &[f64], res: &str) -> Result<()> {
    for (i, l) in lat.iter().enumerate() {
        let mut r = key.to_vec();
        r.extend([
            i.to_string(),
            format!("{l:.6e}"),
            res.to_string(),
            GIT_COMMIT.to_string(),
        ]);
        csv.append(&r)?;
    }
    Ok(())
}

/// Frame latencies (s) of one `mpi-static-rows` run of `frames` frames.
fn mpi_frames(
    mp: &MpiProfile,
    scene: &Path,
    res: u32,
    ranks: u32,
    threads: usize,
    frames: u32,
) -> Result<Vec<f64>> {
    let tmp = std::env::temp_dir().join(format!("ptlab-interactive-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let stats = tmp.join("stats.json");
    let args: Vec<String> = [
        "--res",
        &format!("{res}x{res}"),
        "--spp",
        &frames.to_string(),
        "--threads",
        &threads.to_string(),
        "--scheduler",
        "mpi-static-rows",
        "--frame-format",
        &mp.frame_format,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (v, _) = mpi_render(
        std::process::Command::new(&mp.mpiexec),
        ranks,
        scene,
        &args,
        &stats,
        &tmp.join("out.exr"),
    )?;
    let secs: Vec<f64> = serde_json::from_value(v["interactive"]["frame_seconds"].clone())
        .context("MPI stats: no interactive.frame_seconds")?;
    let _ = std::fs::remove_dir_all(&tmp);
    if secs.len() != frames as usize {
        bail!("MPI run recorded {} frames, {frames} expected", secs.len());
    }
    Ok(secs)
}

const SUMMARY_HEADER: [&str; 11] = [
    "scene",
    "backend",
    "scheduler",
    "ranks",
    "threads",
    "frames",
    "mean_ms",
    "p50_ms",
    "p90_ms",
    "p99_ms",
    "max_ms",
];

struct Summary {
    key: [String; 5],
    /// Sorted latencies, ns.
    sorted: Vec<u64>,
}

impl Summary {
    fn pct_ms(&self, p: f64) -> f64 {
        percentile(&self.sorted, p) as f64 * 1e-6
    }
    fn mean_ms(&self) -> f64 {
        self.sorted.iter().sum::<u64>() as f64 / self.sorted.len().max(1) as f64 * 1e-6
    }
    fn workers(&self) -> usize {
        self.key[3].parse::<usize>().unwrap_or(1) * self.key[4].parse::<usize>().unwrap_or(1)
    }
    fn to_csv(&self) -> Vec<String> {
        let mut r = self.key.to_vec();
        r.extend([
            self.sorted.len().to_string(),
            fmt(self.mean_ms()),
            fmt(self.pct_ms(50.0)),
            fmt(self.pct_ms(90.0)),
            fmt(self.pct_ms(99.0)),
            fmt(self.pct_ms(100.0)),
        ]);
        r
    }
}

fn summarize(rows: &[BTreeMap<String, String>]) -> Result<Vec<Summary>> {
    let mut by: BTreeMap<[String; 5], Vec<u64>> = BTreeMap::new();
    for r in rows {
        let k = [
            r["scene"].clone(),
            r["backend"].clone(),
            r["scheduler"].clone(),
            r["ranks"].clone(),
            r["threads"].clone(),
        ];
        let s: f64 = r["latency_s"]
            .parse()
            .with_context(|| format!("latency_s `{}`", r["latency_s"]))?;
        by.entry(k).or_default().push((s * 1e9).round() as u64);
    }
    Ok(by
        .into_iter()
        .map(|(key, mut sorted)| {
            sorted.sort_unstable();
            Summary { key, sorted }
        })
        .collect())
}

/// The figures, named by [`figure_stem`] so that each profile's sit beside the others'.
fn plot(
    name: &str,
    profile: &Profile,
    _rows: &[BTreeMap<String, String>],
    summary: &[Summary],
    figures: &Path,
) -> Result<()> {
    let max_t = *profile.threads.iter().max().unwrap_or(&1);
    for scene in &profile.scenes {
        let mut cdf = Chart::new(
            &format!("{scene}: frame latency CDF (1 spp per frame)"),
            "frame latency (ms)",
            "fraction of frames ≤ latency",
        );
        cdf.log_x = true;
        cdf.legend = LegendPosition::LowerRight;
        let mut p50 = Chart::new(
            &format!("{scene}: median frame latency vs workers"),
            "workers (threads, or ranks × threads)",
            "median frame latency (ms)",
        )
        .log_log();
        let mut by_sched: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        let mut first: Option<(f64, f64)> = None;
        for s in summary.iter().filter(|s| &s.key[0] == scene) {
            // CDFs: every scheduler at the most threads, the MPI runs at each rank count
            // with one thread per rank, and one 1-thread baseline.
            let threads: usize = s.key[4].parse().unwrap_or(1);
            let show = if s.key[1] == "mpi" {
                threads == 1
            } else {
                threads == max_t || (threads == 1 && s.key[2].starts_with("dynamic-rows"))
            };
            if show {
                let n = s.sorted.len() as f64;
                let pts = s
                    .sorted
                    .iter()
                    .enumerate()
                    .map(|(i, &ns)| (ns as f64 * 1e-6, (i + 1) as f64 / n))
                    .collect();
                let label = if s.key[1] == "mpi" {
                    format!("{} {} ranks", s.key[2], s.key[3])
                } else {
                    format!("{} {}t", s.key[2], threads)
                };
                cdf.series.push(Series::new(label, pts));
            }
            let label = if s.key[1] == "mpi" {
                format!("{} ({} thr/rank)", s.key[2], s.key[4])
            } else {
                s.key[2].clone()
            };
            let pt = (s.workers() as f64, s.pct_ms(50.0));
            if s.workers() == 1 && first.is_none() {
                first = Some(pt);
            }
            by_sched.entry(label).or_default().push(pt);
        }
        if cdf.series.is_empty() {
            continue;
        }
        cdf.write(&figures.join(figure_stem("interactive", name, &format!("{scene}_cdf"))))?;
        let mut max_w: f64 = 1.0;
        for (n, mut pts) in by_sched {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            max_w = pts.iter().map(|p| p.0).fold(max_w, f64::max);
            p50.series.push(Series::new(n, pts));
        }
        if let Some((_, y1)) = first {
            p50.series.push(Series::guide(
                "linear ideal",
                vec![(1.0, y1), (max_w, y1 / max_w)],
            ));
        }
        p50.write(&figures.join(figure_stem("interactive", name, &format!("{scene}_p50"))))?;
    }
    Ok(())
}
