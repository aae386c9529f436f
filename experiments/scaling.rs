//! `scaling`: strong scaling of every scheduler — threads (1 … cores and oversubscribed) ×
//! work-unit sizes × scenes, offline (many spp in one call) and interactive (frames of
//! 1 spp, timed by their median latency) — and, when built with `--features mpi`, MPI
//! ranks × threads by launching `ptlab render` under `mpiexec` and reading its `--stats`.
//!
//! Definitions (Amdahl/strong scaling, as in the CyclesPhi slides): for a fixed job,
//! `T(p)` is the best of `repeats` timed runs at `p` workers (best-of, because other
//! processes on a shared machine only ever add time), speedup `S(p) = T(1)/T(p)` of the
//! same scheduler configuration, parallel efficiency `E(p) = S(p)/p`; imbalance and
//! overhead are `RunStats::summary`'s (`docs/stats-format.md`). Oversubscribed counts
//! (p > cores) are bounded by `E ≤ cores/p`. The fitted strong-scaling slope is the
//! least-squares slope of `log T` on `log p` over `p ≤ cores` (ideal −1).
//!
//! ```text
//! cargo run --release --features mpi --bin scaling -- --profile quick [--out reports]
//! ```
//!
//! Outputs (under `--out`, default `reports/`):
//! * `results/scaling/<profile>.csv` — one row per timed run (scene, mode, backend,
//!   scheduler, ranks, threads, repeat), appended and flushed; a rerun skips done rows;
//! * `results/scaling/<profile>.json` — provenance (commit, config, machine, load average,
//!   crate version, MPI availability);
//! * `results/scaling/<profile>_summary.csv` — T, S, E, imbalance, overhead per
//!   configuration; `<profile>_slopes.csv` — strong-scaling slope and E at `cores`;
//! * `results/scaling/<profile>_traces/*.json` — per-unit `--stats` traces (offline, first
//!   scene, `gantt_threads` threads, first repeat);
//! * `figures/scaling_speedup_<scene>_<mode>`, `scaling_unit_<scene>_<mode>`,
//!   `scaling_mpi_<scene>`, `scaling_gantt_<policy>` (`.svg` + `.png`).
//!
//! Every run's film hash is recorded, and all runs of one (scene, mode) must agree — the
//! determinism contract checked on the benchmark itself (MPI runs included).

#[path = "common/mod.rs"]
mod common;
#[path = "scaling_netns.rs"]
mod netns;

use anyhow::{Context, Result, bail};
use common::*;
use ptlab::film::Film;
use ptlab::plot::{Chart, Gantt, LegendPosition, Series};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::sampler::registry::{self, AnySampler, SamplerConfig};
use ptlab::scene::Scene;
use ptlab::sched::{AnyScheduler, RenderJob, RunStats, Scheduler, render_interactive, thread_pool};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One profile of `experiments/configs/scaling.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// `data/scenes/<name>/scene.xml`, rendered at `res`×`res`.
    pub scenes: Vec<String>,
    pub res: u32,
    /// Thread counts (1 … cores, and oversubscribed).
    pub threads: Vec<usize>,
    pub repeats: u32,
    /// Samples per pixel of the offline mode (one scheduler call).
    pub offline_spp: u32,
    /// 1-spp frames of the interactive mode; its time is their median latency.
    pub interactive_frames: u32,
    /// Scheduler arguments as `ptlab render` takes them (`dynamic-rows --chunk 4`); the
    /// variants of one policy are its work-unit sizes, and a policy's first variant is the
    /// one drawn in the speedup plots and the Gantt charts.
    pub schedulers: Vec<String>,
    /// Thread count of the Gantt traces and the efficiency-vs-unit-size plots.
    pub gantt_threads: usize,
    #[serde(default)]
    pub mpi: Option<MpiProfile>,
}

/// The MPI part of a profile (run only when built with `--features mpi`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpiProfile {
    pub scenes: Vec<String>,
    pub ranks: Vec<u32>,
    /// Threads per rank.
    pub threads: Vec<usize>,
    /// Master–worker protocols (`cyclesphi`, `blocking-rounds`, `async`) for the offline mode; the interactive
    /// mode runs `mpi-static-rows`.
    pub protocols: Vec<String>,
    /// Master–worker job shape (`rows:N`, `tile:WxH`).
    pub job: String,
    pub repeats: u32,
    /// `mpiexec` launcher (MPICH's does not pin ranks to cores).
    #[serde(default = "default_mpiexec")]
    pub mpiexec: String,
    /// Whether the interactive mode (`mpi-static-rows`) runs too.
    #[serde(default = "yes")]
    pub interactive: bool,
    /// Emulated-host links (`scripts/netns-cluster up --link`, e.g. `rate 50mbit`): when
    /// given, every run goes through `netns-cluster run` once per link, one rank per
    /// host, and is set beside the simulator's prediction (`scaling_netns.rs`).
    #[serde(default)]
    pub netns_links: Vec<String>,
    /// Scheduler variants as `ptlab render` takes them (`mpi-static-rows --frame-format
    /// u8`), each run on `max(ranks)` emulated hosts at every link and set beside the
    /// simulator's prediction for the same setup (`<profile>_beyond.csv`,
    /// `scaling_netns::beyond`). The first must be an offline master–worker variant
    /// whose master does not render: its per-pixel costs are the interactive variants'.
    #[serde(default)]
    pub netns_beyond: Vec<String>,
    /// Claims to check among the `netns_beyond` variants: `[baseline, policy]` pairs
    /// (`<profile>_beyond_claims.csv`: measured and simulated baseline ÷ policy time).
    #[serde(default)]
    pub netns_claims: Vec<[String; 2]>,
}

fn yes() -> bool {
    true
}

fn default_mpiexec() -> String {
    "mpiexec.mpich".into()
}

const HEADER: [&str; 17] = [
    "scene",
    "mode",
    "backend",
    "scheduler",
    "ranks",
    "threads",
    "repeat",
    "policy",
    "units",
    "unit_pixels",
    "time_s",
    "imbalance",
    "overhead_fraction",
    "samples_per_s",
    "film_hash",
    "resolution",
    "git_commit",
];
const KEY_COLS: usize = 7;

/// `<profile>_links.csv` (netns profiles): each emulated-host run beside the simulator's
/// prediction for its link (`scaling_netns.rs`); messages and bytes as `CommStats` count
/// them, summed over the workers; `veth_bytes`: every host's veth, as sent on the wire.
const LINKS_HEADER: [&str; 21] = [
    "scene",
    "mode",
    "backend",
    "scheduler",
    "ranks",
    "threads",
    "repeat",
    "link",
    "rate_bit_per_s",
    "latency_s",
    "measured_s",
    "simulated_s",
    "time_error",
    "messages",
    "simulated_messages",
    "bytes",
    "simulated_bytes",
    "rounds",
    "veth_bytes",
    "loadavg",
    "git_commit",
];

/// The policy of a scheduler name: `tile-stack(tile=32x32,order=hilbert)` → `tile-stack`.
fn policy_of(name: &str) -> String {
    name.split('(').next().unwrap_or(name).to_string()
}

fn load_scene(
    root: &Path,
    name: &str,
    res: u32,
    accel: ptlab::accel::Backend,
) -> Result<(Scene, PathBuf)> {
    let path = root.join(format!("data/scenes/{name}/scene.xml"));
    let mut desc =
        ptlab::scene::load(&path, &[]).with_context(|| format!("loading {}", path.display()))?;
    desc.film.width = res;
    desc.film.height = res;
    desc.camera.width = res;
    desc.camera.height = res;
    Ok((Scene::build_with(desc, accel)?, path))
}

/// The sampler `ptlab render` builds for the same job (independent, seed 0), so MPI film
/// hashes are comparable with this process's.
fn sampler(spp: u32) -> Result<AnySampler> {
    Ok(registry::build(&SamplerConfig {
        seed: 0,
        spp: spp as u64,
        ..SamplerConfig::named("independent")
    })?)
}

/// One timed run, as a CSV row's measured part.
struct Measured {
    units: usize,
    time_s: f64,
    imbalance: f64,
    overhead_fraction: f64,
    samples_per_s: f64,
    film_hash: u64,
}

fn offline_run(
    sched: &AnyScheduler,
    scene: &Scene,
    smp: &AnySampler,
    spp: u32,
    pool: &rayon::ThreadPool,
    threads: usize,
) -> Result<(Measured, RunStats)> {
    let cam = scene.camera();
    let mut film = Film::new(cam.width, cam.height);
    let mut job = RenderJob::new(scene, smp, 0..spp, threads);
    if sched.uses_rayon() {
        job.pool = Some(pool);
    }
    let stats = sched.render(&job, &mut film)?;
    let m = stats.summary();
    Ok((
        Measured {
            units: m.units,
            time_s: stats.wall_seconds(),
            imbalance: m.imbalance,
            overhead_fraction: m.overhead_fraction,
            samples_per_s: m.samples_per_s,
            film_hash: film.hash(),
        },
        stats,
    ))
}

fn interactive_run(
    sched: &AnyScheduler,
    scene: &Scene,
    smp: &AnySampler,
    frames: u32,
    pool: &rayon::ThreadPool,
    threads: usize,
) -> Result<Measured> {
    let cam = scene.camera();
    let mut film = Film::new(cam.width, cam.height);
    let mut job = RenderJob::new(scene, smp, 0..frames, threads);
    if sched.uses_rayon() {
        job.pool = Some(pool);
    }
    let st = render_interactive(sched, &job, &mut film, frames, None)?;
    let n = st.frames.len() as f64;
    let samples: u64 = st.frames.iter().map(|f| f.samples).sum();
    Ok(Measured {
        units: st.last_frame.units.len(),
        time_s: st.latency_p50_ns as f64 * 1e-9,
        imbalance: st.frames.iter().map(|f| f.imbalance).sum::<f64>() / n,
        overhead_fraction: st.frames.iter().map(|f| f.overhead_fraction).sum::<f64>() / n,
        samples_per_s: samples as f64 / (st.wall_ns as f64 * 1e-9),
        film_hash: film.hash(),
    })
}

/// Launches `ptlab render` under MPI and reads its `--stats` JSON.
#[allow(clippy::too_many_arguments)]
fn mpi_run(
    mp: &MpiProfile,
    scene_path: &Path,
    res: u32,
    ranks: u32,
    threads: usize,
    scheduler_args: &[String],
    spp: u32,
    tmp: &Path,
    launcher: Option<&netns::Hosts>,
) -> Result<(Measured, serde_json::Value, String)> {
    let stats = tmp.join("mpi-stats.json");
    let launch = match launcher {
        Some(h) => h.launcher(ranks),
        None => std::process::Command::new(&mp.mpiexec),
    };
    let mut args: Vec<String> = vec![
        "--res".into(),
        format!("{res}x{res}"),
        "--spp".into(),
        spp.to_string(),
        "--threads".into(),
        threads.to_string(),
    ];
    args.extend(scheduler_args.iter().cloned());
    let (v, stderr) = mpi_render(
        launch,
        ranks,
        scene_path,
        &args,
        &stats,
        &tmp.join("mpi.exr"),
    )?;
    let hash = v["provenance"]["film_hash"]
        .as_str()
        .and_then(|h| u64::from_str_radix(h, 16).ok())
        .context("MPI stats: no provenance.film_hash")?;
    let samples = (res as u64).pow(2) * spp as u64;
    let measured = if scheduler_args.iter().any(|a| a == "mpi-static-rows") {
        let secs: Vec<f64> = serde_json::from_value(v["interactive"]["frame_seconds"].clone())
            .context("MPI stats: no interactive.frame_seconds")?;
        let p50 = v["latency"]["p50"]
            .as_f64()
            .context("MPI stats: latency.p50")?;
        Measured {
            units: ranks as usize,
            time_s: p50,
            imbalance: f64::NAN,
            overhead_fraction: f64::NAN,
            samples_per_s: samples as f64 / secs.iter().sum::<f64>(),
            film_hash: hash,
        }
    } else {
        let run = &v["run"];
        let wall_ns = run["wall_ns"].as_f64().context("MPI stats: run.wall_ns")?;
        // Busy time per rank from the unit records (worker = rank).
        let mut busy = vec![0f64; ranks as usize];
        let units = run["units"].as_array().map_or(&[][..], |u| u.as_slice());
        for u in units {
            let w = u["worker"].as_u64().unwrap_or(0) as usize;
            let d = u["end_ns"].as_f64().unwrap_or(0.0) - u["start_ns"].as_f64().unwrap_or(0.0);
            if let Some(b) = busy.get_mut(w) {
                *b += d;
            }
        }
        let active: Vec<f64> = busy.iter().copied().filter(|&b| b > 0.0).collect();
        let mean = active.iter().sum::<f64>() / active.len().max(1) as f64;
        let max = active.iter().copied().fold(0.0, f64::max);
        let cap = wall_ns * active.len().max(1) as f64;
        Measured {
            units: units.len(),
            time_s: wall_ns * 1e-9,
            imbalance: if mean > 0.0 { max / mean } else { f64::NAN },
            overhead_fraction: (cap - active.iter().sum::<f64>()) / cap,
            samples_per_s: samples as f64 / (wall_ns * 1e-9),
            film_hash: hash,
        }
    };
    Ok((measured, v, stderr))
}

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "scaling",
        "scaling",
        "Strong scaling of every scheduler (threads, MPI ranks)",
    );
    let root = repo_root()?;
    let profile: Profile = args.load_profile(&root)?;
    if profile.threads.is_empty() || profile.threads.contains(&0) || profile.repeats == 0 {
        bail!("threads must be non-empty and ≥ 1, repeats ≥ 1");
    }
    let variants: Vec<AnyScheduler> = profile
        .schedulers
        .iter()
        .map(|s| parse_scheduler(s))
        .collect::<Result<_>>()?;
    let results = args.results_dir();
    let figures = args.out.join("figures");
    let csv_path = results.join(format!("{}.csv", args.profile));
    let json_path = results.join(format!("{}.json", args.profile));
    let traces = results.join(format!("{}_traces", args.profile));
    guard_profile(&json_path, &profile)?;
    std::fs::create_dir_all(&traces)?;

    let mpi_note = match (&profile.mpi, cfg!(feature = "mpi")) {
        (None, _) => "no MPI part in this profile".to_string(),
        (Some(_), false) => {
            "skipped: built without feature `mpi` (cargo build --release --features mpi)".into()
        }
        (Some(mp), true) => common::mpi_note(&mp.mpiexec),
    };
    let run_mpi = mpi_note.starts_with("run");
    eprintln!("scaling: MPI {mpi_note}");
    let machine = Machine::detect();
    write_json(
        &json_path,
        &serde_json::json!({
            "experiment": "scaling",
            "profile": args.profile,
            "config": profile,
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": machine,
            "loadavg_at_start": loadavg(),
            "mpi": mpi_note,
            "sampler": "independent, seed 0",
            "timing": "best of `repeats` runs; interactive mode: median frame latency",
        }),
    )?;

    let t0 = std::time::Instant::now();
    let mut csv = ResumableCsv::open(&csv_path, &HEADER, KEY_COLS, 1)?;
    let res = profile.res;
    let modes = [
        ("offline", profile.offline_spp),
        ("interactive", profile.interactive_frames),
    ];
    for (si, name) in profile.scenes.iter().enumerate() {
        let (scene, _) = load_scene(&root, name, res, args.accel)?;
        let mut warmed = false;
        for rep in 0..profile.repeats {
            for &(mode, n) in &modes {
                let smp = sampler(n)?;
                for &threads in &profile.threads {
                    let pool = thread_pool(threads)?;
                    for sched in &variants {
                        let key = [
                            name.clone(),
                            mode.to_string(),
                            "threads".into(),
                            sched.name(),
                            "1".into(),
                            threads.to_string(),
                            rep.to_string(),
                        ];
                        if csv.is_complete(&key) {
                            continue;
                        }
                        if !warmed {
                            // Page in the scene and the code once, untimed.
                            offline_run(sched, &scene, &smp, 1, &pool, threads)?;
                            warmed = true;
                        }
                        let m = if mode == "offline" {
                            let (m, stats) = offline_run(sched, &scene, &smp, n, &pool, threads)?;
                            if si == 0 && rep == 0 && threads == profile.gantt_threads {
                                stats.write_json(&traces.join(trace_name(name, &sched.name())))?;
                            }
                            m
                        } else {
                            interactive_run(sched, &scene, &smp, n, &pool, threads)?
                        };
                        csv.append(&row(&key, &policy_of(&sched.name()), &m, res))?;
                    }
                }
            }
            eprintln!(
                "{name}: repeat {rep} done ({:.1} s elapsed)",
                t0.elapsed().as_secs_f64()
            );
        }
    }
    if let (true, Some(mp)) = (run_mpi, &profile.mpi) {
        let tmp = std::env::temp_dir().join(format!("ptlab-scaling-{}", std::process::id()));
        std::fs::create_dir_all(&tmp)?;
        // Plain mpiexec on this host, or each emulated-host link in turn.
        // (A profile of `netns_beyond` variants only has no protocol sweep.)
        let sweep = !mp.protocols.is_empty() || mp.interactive;
        let links: Vec<Option<&String>> = if !sweep {
            vec![]
        } else if mp.netns_links.is_empty() {
            vec![None]
        } else {
            mp.netns_links.iter().map(Some).collect()
        };
        let mut links_csv = if mp.netns_links.is_empty() || !sweep {
            None
        } else {
            Some(ResumableCsv::open(
                &results.join(format!("{}_links.csv", args.profile)),
                &LINKS_HEADER,
                KEY_COLS,
                1,
            )?)
        };
        for link in links {
            let backend = link.map_or("mpi".to_string(), |l| format!("netns {l}"));
            let mut hosts: Option<netns::Hosts> = None;
            for name in &mp.scenes {
                let scene_path = root.join(format!("data/scenes/{name}/scene.xml"));
                let mut runs: Vec<(String, &str, Option<&str>, u32)> = mp
                    .protocols
                    .iter()
                    .map(|p| {
                        (
                            format!("mpi-master-worker({p}, {})", mp.job),
                            "offline",
                            Some(p.as_str()),
                            profile.offline_spp,
                        )
                    })
                    .collect();
                if mp.interactive {
                    runs.push((
                        "mpi-static-rows".into(),
                        "interactive",
                        None,
                        profile.interactive_frames,
                    ));
                }
                for rep in 0..mp.repeats {
                    for &ranks in &mp.ranks {
                        for &threads in &mp.threads {
                            for (label, mode, protocol, n) in &runs {
                                let key = [
                                    name.clone(),
                                    mode.to_string(),
                                    backend.clone(),
                                    label.clone(),
                                    ranks.to_string(),
                                    threads.to_string(),
                                    rep.to_string(),
                                ];
                                if csv.is_complete(&key)
                                    && links_csv.as_ref().is_none_or(|l| l.is_complete(&key))
                                {
                                    continue;
                                }
                                if let (Some(l), None) = (link, &hosts) {
                                    let max = *mp.ranks.iter().max().expect("ranks");
                                    let h = netns::Hosts::up(&root, max, l, &tmp)?;
                                    eprintln!(
                                        "scaling: {max} emulated hosts, link `{l}`, MPI half round trip {:.1} µs",
                                        h.latency_s * 1e6
                                    );
                                    hosts = Some(h);
                                }
                                let cli = if protocol.is_some() {
                                    "mpi-master-worker"
                                } else {
                                    "mpi-static-rows"
                                };
                                let mut sched: Vec<String> = ["--scheduler", cli, "--job", &mp.job]
                                    .iter()
                                    .map(|s| s.to_string())
                                    .collect();
                                if let Some(p) = protocol {
                                    sched.extend(["--protocol".to_string(), p.to_string()]);
                                }
                                let (m, stats, stderr) = mpi_run(
                                    mp,
                                    &scene_path,
                                    res,
                                    ranks,
                                    threads,
                                    &sched,
                                    *n,
                                    &tmp,
                                    hosts.as_ref(),
                                )?;
                                if let (Some(lc), Some(h), Some(p)) =
                                    (links_csv.as_mut(), &hosts, protocol)
                                {
                                    let bw = netns::rate_bytes_per_s(&h.link)?;
                                    let sim = netns::predict(
                                        &tmp.join("mpi-stats.json"),
                                        p,
                                        &mp.job,
                                        ranks,
                                        threads,
                                        h.latency_s,
                                        bw,
                                    )?;
                                    let c = netns::comm_of(&stats);
                                    let sim_s = sim.wall_ns * 1e-9;
                                    let mut r = key.to_vec();
                                    r.extend([
                                        h.link.clone(),
                                        fmt(bw * 8.0),
                                        format!("{:.4e}", h.latency_s),
                                        format!("{:.6e}", m.time_s),
                                        format!("{:.6e}", sim_s),
                                        fmt(sim_s / m.time_s - 1.0),
                                        c.messages.to_string(),
                                        sim.messages.to_string(),
                                        c.bytes.to_string(),
                                        sim.bytes.to_string(),
                                        c.rounds.to_string(),
                                        netns::veth_bytes(&stderr).to_string(),
                                        loadavg(),
                                        GIT_COMMIT.to_string(),
                                    ]);
                                    lc.append(&r)?;
                                }
                                if !csv.is_complete(&key) {
                                    csv.append(&row(&key, &policy_of(label), &m, res))?;
                                }
                            }
                        }
                    }
                    eprintln!(
                        "{name}: MPI ({backend}) repeat {rep} done ({:.1} s elapsed)",
                        t0.elapsed().as_secs_f64()
                    );
                }
            }
            drop(hosts);
        }
        if !mp.netns_beyond.is_empty() {
            netns::beyond(
                &root,
                mp,
                res,
                profile.offline_spp,
                profile.interactive_frames,
                &results.join(format!("{}_beyond.csv", args.profile)),
                &tmp,
            )?;
        }
        let _ = std::fs::remove_dir_all(&tmp);
    }

    if !csv_path.exists() {
        // A profile of `netns_beyond` variants only: its results are `<profile>_beyond.csv`.
        eprintln!("scaling: no sweep runs in profile `{}`", args.profile);
        return Ok(());
    }
    let rows = csv.read_all()?;
    check_determinism(&rows)?;
    let summary = summarize(&rows, machine.cores)?;
    write_csv(
        &results.join(format!("{}_summary.csv", args.profile)),
        &SUMMARY_HEADER,
        &summary.iter().map(SummaryRow::to_csv).collect::<Vec<_>>(),
    )?;
    let slopes = fit(&summary, machine.cores);
    write_csv(
        &results.join(format!("{}_slopes.csv", args.profile)),
        &SLOPE_COLS,
        &slopes,
    )?;
    plot(
        &args.profile,
        &profile,
        &variants,
        &summary,
        &traces,
        &figures,
    )?;
    let links = results.join(format!("{}_links.csv", args.profile));
    if links.exists() {
        plot_links(&args.profile, &read_rows(&links)?, &figures)?;
    }
    eprintln!(
        "wrote {} ({} rows) in {:.1} s",
        csv_path.display(),
        rows.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Measured against simulated wall time of the emulated-host runs, one series per protocol
/// and link, with the y = x line and the ±15 % band of issue #14.
fn plot_links(name: &str, rows: &[BTreeMap<String, String>], figures: &Path) -> Result<()> {
    let mut c = Chart::new(
        "emulated hosts: measured vs simulated wall time",
        "simulated (s)",
        "measured (s)",
    )
    .log_log();
    c.legend = LegendPosition::UpperLeft;
    let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for r in rows {
        let (Ok(sim), Ok(meas)) = (
            r["simulated_s"].parse::<f64>(),
            r["measured_s"].parse::<f64>(),
        ) else {
            continue;
        };
        lo = lo.min(sim.min(meas));
        hi = hi.max(sim.max(meas));
        series
            .entry(format!(
                "{}, {}",
                r["scheduler"].replace("mpi-master-worker", "mw"),
                r["link"]
            ))
            .or_default()
            .push((sim, meas));
    }
    if series.is_empty() {
        return Ok(());
    }
    for (n, pts) in series {
        c.series.push(Series::new(n, pts));
    }
    let (lo, hi) = (lo * 0.8, hi * 1.25);
    c.series.push(Series::guide(
        "measured = simulated",
        vec![(lo, lo), (hi, hi)],
    ));
    c.series.push(Series::guide(
        "±15 %",
        vec![(lo, lo * 1.15), (hi, hi * 1.15)],
    ));
    c.series
        .push(Series::guide("", vec![(lo, lo * 0.85), (hi, hi * 0.85)]));
    c.write(&figures.join(figure_stem("scaling", name, "measured_vs_simulated")))?;
    Ok(())
}

fn trace_name(scene: &str, sched: &str) -> String {
    let s: String = sched
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{scene}_{s}.json")
}

fn row(key: &[String; 7], policy: &str, m: &Measured, res: u32) -> Vec<String> {
    let mut r = key.to_vec();
    r.extend([
        policy.to_string(),
        m.units.to_string(),
        fmt((res as f64).powi(2) / m.units.max(1) as f64),
        format!("{:.6e}", m.time_s),
        fmt(m.imbalance),
        fmt(m.overhead_fraction),
        fmt(m.samples_per_s),
        format!("{:016x}", m.film_hash),
        format!("{res}x{res}"),
        GIT_COMMIT.to_string(),
    ]);
    r
}

/// Every run of one (scene, mode) must have produced the same film.
fn check_determinism(rows: &[BTreeMap<String, String>]) -> Result<()> {
    let mut seen: BTreeMap<(String, String), (String, String)> = BTreeMap::new();
    for r in rows {
        let k = (r["scene"].clone(), r["mode"].clone());
        let who = format!("{} {}r×{}t", r["scheduler"], r["ranks"], r["threads"]);
        match seen.get(&k) {
            None => {
                seen.insert(k, (r["film_hash"].clone(), who));
            }
            Some((h, first)) if *h != r["film_hash"] => bail!(
                "determinism violated on {} {}: {who} gave film {} but {first} gave {h}",
                k.0,
                k.1,
                r["film_hash"]
            ),
            _ => {}
        }
    }
    Ok(())
}

const SUMMARY_HEADER: [&str; 14] = [
    "scene",
    "mode",
    "backend",
    "scheduler",
    "policy",
    "ranks",
    "threads",
    "workers",
    "unit_pixels",
    "time_s",
    "speedup",
    "efficiency",
    "imbalance",
    "overhead_fraction",
];

/// One configuration's best-of-repeats time and what derives from it.
#[derive(Clone, Debug)]
struct SummaryRow {
    scene: String,
    mode: String,
    backend: String,
    scheduler: String,
    policy: String,
    ranks: u32,
    threads: usize,
    unit_pixels: f64,
    time_s: f64,
    speedup: f64,
    imbalance: f64,
    overhead_fraction: f64,
}

impl SummaryRow {
    fn workers(&self) -> usize {
        self.ranks as usize * self.threads
    }
    fn efficiency(&self) -> f64 {
        self.speedup / self.workers() as f64
    }
    fn to_csv(&self) -> Vec<String> {
        vec![
            self.scene.clone(),
            self.mode.clone(),
            self.backend.clone(),
            self.scheduler.clone(),
            self.policy.clone(),
            self.ranks.to_string(),
            self.threads.to_string(),
            self.workers().to_string(),
            fmt(self.unit_pixels),
            fmt(self.time_s),
            fmt(self.speedup),
            fmt(self.efficiency()),
            fmt(self.imbalance),
            fmt(self.overhead_fraction),
        ]
    }
}

/// Best-of-repeats per configuration; speedup against the same scheduler's 1-worker
/// (1 rank × 1 thread) time.
fn summarize(rows: &[BTreeMap<String, String>], _cores: usize) -> Result<Vec<SummaryRow>> {
    let num = |r: &BTreeMap<String, String>, k: &str| -> Result<f64> {
        let v = &r[k];
        if v.is_empty() {
            return Ok(f64::NAN);
        }
        v.parse().with_context(|| format!("column {k}: `{v}`"))
    };
    type Key = (String, String, String, String, u32, usize);
    let mut best: BTreeMap<Key, (f64, &BTreeMap<String, String>)> = BTreeMap::new();
    for r in rows {
        let k = (
            r["scene"].clone(),
            r["mode"].clone(),
            r["backend"].clone(),
            r["scheduler"].clone(),
            r["ranks"].parse()?,
            r["threads"].parse()?,
        );
        let t = num(r, "time_s")?;
        if best.get(&k).is_none_or(|b| t < b.0) {
            best.insert(k, (t, r));
        }
    }
    let mut out = Vec::new();
    for (k, (t, r)) in &best {
        let base = best
            .get(&(k.0.clone(), k.1.clone(), k.2.clone(), k.3.clone(), 1, 1))
            .map_or(f64::NAN, |b| b.0);
        out.push(SummaryRow {
            scene: k.0.clone(),
            mode: k.1.clone(),
            backend: k.2.clone(),
            scheduler: k.3.clone(),
            policy: r["policy"].clone(),
            ranks: k.4,
            threads: k.5,
            unit_pixels: num(r, "unit_pixels")?,
            time_s: *t,
            speedup: base / t,
            imbalance: num(r, "imbalance")?,
            overhead_fraction: num(r, "overhead_fraction")?,
        });
    }
    Ok(out)
}

const SLOPE_COLS: [&str; 8] = [
    "scene",
    "mode",
    "backend",
    "scheduler",
    "threads_per_rank",
    "strong_scaling_slope",
    "workers_at_cores",
    "efficiency_at_cores",
];

/// Per configuration series (ranks × threads for MPI with threads per rank fixed): the
/// log-log slope of time vs workers over workers ≤ cores, and E at the most workers ≤ cores.
fn fit(summary: &[SummaryRow], cores: usize) -> Vec<Vec<String>> {
    let mut series: BTreeMap<(String, String, String, String, usize), Vec<&SummaryRow>> =
        BTreeMap::new();
    for s in summary {
        let tpr = if s.backend == "mpi" { s.threads } else { 0 };
        series
            .entry((
                s.scene.clone(),
                s.mode.clone(),
                s.backend.clone(),
                s.scheduler.clone(),
                tpr,
            ))
            .or_default()
            .push(s);
    }
    let mut out = Vec::new();
    for (k, v) in series {
        // MPI series hold their ranks at fixed threads per rank; the 1×1 base belongs to
        // the threads-per-rank = 1 series only.
        let pts: Vec<(f64, f64)> = v
            .iter()
            .filter(|s| s.workers() <= cores)
            .map(|s| (s.workers() as f64, s.time_s))
            .collect();
        let at = v
            .iter()
            .filter(|s| s.workers() <= cores)
            .max_by_key(|s| s.workers());
        out.push(vec![
            k.0,
            k.1,
            k.2.clone(),
            k.3,
            if k.2 == "mpi" {
                k.4.to_string()
            } else {
                String::new()
            },
            fmt(loglog_slope(&pts).unwrap_or(f64::NAN)),
            at.map_or(String::new(), |s| s.workers().to_string()),
            fmt(at.map_or(f64::NAN, |s| s.efficiency())),
        ]);
    }
    out
}

/// The figures, named by [`figure_stem`] so that each profile's sit beside the others'.
fn plot(
    name: &str,
    profile: &Profile,
    variants: &[AnyScheduler],
    summary: &[SummaryRow],
    traces: &Path,
    figures: &Path,
) -> Result<()> {
    // A policy's first variant in the config is its plotted default.
    let mut defaults: Vec<String> = Vec::new();
    for v in variants {
        if !defaults
            .iter()
            .any(|d| policy_of(d) == policy_of(&v.name()))
        {
            defaults.push(v.name());
        }
    }
    let max_t = *profile.threads.iter().max().unwrap_or(&1) as f64;
    for scene in &profile.scenes {
        for mode in ["offline", "interactive"] {
            let of =
                |s: &&SummaryRow| s.scene == *scene && s.mode == mode && s.backend == "threads";
            let mut sp = Chart::new(
                &format!("{scene}, {mode}: speedup vs threads"),
                "threads",
                "speedup T(1)/T(p)",
            )
            .log_log();
            sp.legend = LegendPosition::UpperLeft;
            for d in &defaults {
                let mut pts: Vec<(f64, f64)> = summary
                    .iter()
                    .filter(of)
                    .filter(|s| &s.scheduler == d)
                    .map(|s| (s.threads as f64, s.speedup))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                sp.series.push(Series::new(d.clone(), pts));
            }
            sp.series.push(Series::guide(
                "linear ideal",
                vec![(1.0, 1.0), (max_t, max_t)],
            ));
            sp.write(&figures.join(figure_stem(
                "scaling",
                name,
                &format!("speedup_{scene}_{mode}"),
            )))?;

            let mut eff = Chart::new(
                &format!(
                    "{scene}, {mode}: efficiency at {} threads vs work-unit size",
                    profile.gantt_threads
                ),
                "pixels per work unit (mean)",
                "parallel efficiency S/p",
            );
            eff.log_x = true;
            eff.legend = LegendPosition::LowerRight;
            let mut by_policy: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
            for s in summary
                .iter()
                .filter(of)
                .filter(|s| s.threads == profile.gantt_threads)
            {
                by_policy
                    .entry(s.policy.clone())
                    .or_default()
                    .push((s.unit_pixels, s.efficiency()));
            }
            for (p, mut pts) in by_policy {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                eff.series.push(Series::new(p, pts));
            }
            eff.write(&figures.join(figure_stem(
                "scaling",
                name,
                &format!("unit_{scene}_{mode}"),
            )))?;
        }
    }
    if let Some(mp) = &profile.mpi {
        for scene in &mp.scenes {
            let mut c = Chart::new(
                &format!("{scene}: MPI speedup vs ranks × threads"),
                "workers (ranks × threads per rank)",
                "speedup vs 1 rank × 1 thread",
            )
            .log_log();
            c.legend = LegendPosition::UpperLeft;
            let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
            for s in summary
                .iter()
                .filter(|s| &s.scene == scene && s.backend == "mpi")
            {
                series
                    .entry(format!("{} ({} thr/rank)", s.scheduler, s.threads))
                    .or_default()
                    .push((s.workers() as f64, s.speedup));
            }
            if series.is_empty() {
                continue;
            }
            let mut max_w: f64 = 1.0;
            for (n, mut pts) in series {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                max_w = pts.iter().map(|p| p.0).fold(max_w, f64::max);
                c.series.push(Series::new(n, pts));
            }
            c.series.push(Series::guide(
                "linear ideal",
                vec![(1.0, 1.0), (max_w, max_w)],
            ));
            c.write(&figures.join(figure_stem("scaling", name, &format!("mpi_{scene}"))))?;
        }
    }
    // One Gantt chart per policy, from its default variant's trace file.
    if let Some(scene) = profile.scenes.first() {
        for d in &defaults {
            let path = traces.join(trace_name(scene, d));
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let st: RunStats = serde_json::from_str(&text)
                .with_context(|| format!("parsing {}", path.display()))?;
            let m = st.summary();
            let g = Gantt::from_units(
                &format!(
                    "{scene}: {d}, {} threads (imbalance {:.3}, overhead {:.1} %)",
                    st.threads,
                    m.imbalance,
                    100.0 * m.overhead_fraction
                ),
                st.threads as u32,
                st.wall_ns,
                st.units.iter().map(|u| (u.worker, u.start_ns, u.end_ns)),
            );
            g.write(&figures.join(figure_stem(
                "scaling",
                name,
                &format!("gantt_{}", policy_of(d)),
            )))?;
        }
    }
    Ok(())
}
