//! `simulate`: predicted strong scaling of every scheduler on 1…1024 Salomon nodes, from a
//! measured cost trace (`ptlab::sim`, issue #8), and the simulator's validation against
//! this machine's measurements.
//!
//! * Offline (`spp` samples per pixel, results as f64 accumulators) and interactive (one
//!   1-spp frame, display pixels gathered) for each scheduler × node count →
//!   `<profile>_scaling.csv` (resumable: a (mode, scheduler) combo is complete when every
//!   node count has its row), with wall time, speedup and efficiency against the same
//!   scheduler on one node, imbalance, mean node idle, master utilisation, messages, bytes.
//! * `<profile>_below90.csv`: per mode and scheduler, the first node count whose efficiency
//!   is below 90 % and why (master saturation, gather bandwidth, granularity, imbalance,
//!   communication), and the 64-node efficiency.
//! * Figures `simulate_<profile>_{offline,interactive}.{svg,png}`: log-log speedup vs nodes
//!   with the linear ideal and the slides' CyclesPhi points (Salomon, Tatra T87, 1920×1080)
//!   normalised to their 1-node time.
//! * A simulated trace per scheduler and mode at `trace_nodes` nodes, in the real
//!   `--stats` format (`traces/`).
//! * `--profile validate`: simulated vs measured for the runs of `scripts/sim-validate` →
//!   `validate.csv` (`ptlab::sim::validation`).
//! * `--profile cyclesphi` (`fit_to_slides`): CyclesPhi as built (`cyclesphi`: interleaved
//!   rows; `cyclesphi-contiguous`: the other reading of "one row to one node") with one
//!   per-node speed per mode and scheduler fitted to the slides' table
//!   (`ptlab::sim::slides`), then simulated at every profile node count →
//!   `cyclesphi_scaling.csv` (today's columns) and `cyclesphi_slides.csv` (slides beside
//!   simulated, with the errors); both tables are printed.
//!
//! ```text
//! cargo run --release --bin simulate -- --profile cyclesphi
//! cargo run --release --bin simulate -- --profile quick
//! scripts/sim-validate && cargo run --release --bin simulate -- --profile validate
//! ```

mod common;

use anyhow::{Context, Result, bail};
use common::*;
use ptlab::plot::{Chart, LegendPosition, Series};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::sim::measured::Measured;
use ptlab::sim::{Cluster, CostMap, Costs, Job, Outcome, Policy, slides, validation};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One profile of `experiments/configs/simulate.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Profile {
    trace: PathBuf,
    width: u32,
    height: u32,
    spp: u32,
    speed: f64,
    nodes: Vec<usize>,
    schedulers: Vec<String>,
    frame_bytes_per_px: u64,
    trace_nodes: usize,
    validation_dir: PathBuf,
    /// Fit each mode's per-node speed to the slides' table (`ptlab::sim::slides`)
    /// instead of using `speed` (CyclesPhi policies only).
    #[serde(default)]
    fit_to_slides: bool,
}

/// The slides' CyclesPhi strong scaling on Salomon (Tatra T87, 1920×1080) at 1…64 nodes:
/// 1024 spp offline (s) and 1 spp interactive (ms).
const SLIDES_NODES: [f64; 7] = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];
const SLIDES_OFFLINE_S: [f64; 7] = slides::OFFLINE_S;
const SLIDES_INTERACTIVE_MS: [f64; 7] = slides::INTERACTIVE_MS;

const HEADER: [&str; 16] = [
    "mode",
    "scheduler",
    "nodes",
    "policy",
    "threads_per_node",
    "wall_s",
    "speedup",
    "efficiency",
    "imbalance",
    "mean_node_idle",
    "master_utilisation",
    "work_units",
    "messages",
    "bytes",
    "spp",
    "git_commit",
];

const MODES: [&str; 2] = ["offline", "interactive"];

/// Simulated traces with more units than this are not written (a 1-pixel-chunk trace of a
/// 1080p image is two million records, hundreds of MB of JSON).
const MAX_TRACE_UNITS: usize = 10_000;

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "simulate",
        "simulate",
        "Simulated strong scaling of every scheduler",
    );
    let root = repo_root()?;
    let p: Profile = args.load_profile(&root)?;
    let out = if args.out.is_absolute() {
        args.out.clone()
    } else {
        root.join(&args.out)
    };
    let results = out.join("results/simulate");
    let figures = out.join("figures");
    std::fs::create_dir_all(&results)?;
    if args.profile == "validate" {
        return run_validate(&root.join(&p.validation_dir), &results, &args.profile, &p);
    }
    let policies: Vec<Policy> = p
        .schedulers
        .iter()
        .map(|s| Policy::parse_spec(s))
        .collect::<ptlab::Result<_>>()?;
    if p.nodes.first() != Some(&1) {
        bail!("simulate: `nodes` must start at 1 (speedups are against one node)");
    }
    let trace_path = root.join(&p.trace);
    let m = Measured::load(&trace_path)?;
    let map = CostMap::from_units(m.width, m.height, m.spp, &m.units)
        .with_context(|| format!("cost map from {}", trace_path.display()))?;
    if p.fit_to_slides {
        return run_fit_to_slides(&p, &args.profile, &policies, &map, &m, &results, &figures);
    }
    let costs = Costs::new(map, p.width, p.height, p.speed)?;
    let csv_path = results.join(format!("{}_scaling.csv", args.profile));
    let mut csv = ResumableCsv::open(&csv_path, &HEADER, 2, p.nodes.len())?;
    let traces = results.join(format!("{}_traces", args.profile));
    std::fs::create_dir_all(&traces)?;
    for mode in MODES {
        for policy in &policies {
            // mpi-static-rows renders interactive frames only.
            if mode == "offline" && matches!(policy, Policy::StaticRowsGather { .. }) {
                continue;
            }
            let key = vec![mode.to_string(), policy.label()];
            if csv.is_complete(&key) {
                continue;
            }
            let job = match mode {
                "offline" => Job::offline(p.spp),
                _ => Job::frame(p.frame_bytes_per_px),
            };
            let mut base = None;
            for &n in &p.nodes {
                let cluster = Cluster::salomon(n);
                let record = n == p.trace_nodes;
                let o = ptlab::sim::simulate(policy, &costs, &job, &cluster, record)?;
                let t = time_of(&o);
                let t1 = *base.get_or_insert(t);
                if record && o.units.len() <= MAX_TRACE_UNITS {
                    ptlab::sim::trace::write(
                        &o,
                        &traces.join(format!("{mode}_{}_n{n}.json", policy.label())),
                    )?;
                }
                csv.append(&[
                    mode.into(),
                    policy.label(),
                    n.to_string(),
                    o.policy.clone(),
                    cluster.threads.to_string(),
                    fmt(t),
                    fmt(t1 / t),
                    fmt(t1 / t / n as f64),
                    fmt(o.imbalance()),
                    fmt(o.mean_node_idle()),
                    fmt(o.master_utilisation()),
                    o.work_units.to_string(),
                    o.messages.to_string(),
                    o.bytes.to_string(),
                    job.spp().to_string(),
                    GIT_COMMIT.into(),
                ])?;
            }
        }
    }
    let rows = csv.read_all()?;
    let below = below90(&rows);
    write_csv(
        &results.join(format!("{}_below90.csv", args.profile)),
        &BELOW_HEADER,
        &below,
    )?;
    for mode in MODES {
        plot(&figures, &args.profile, mode, &rows)?;
    }
    write_json(
        &results.join(format!("{}.json", args.profile)),
        &serde_json::json!({
            "experiment": "simulate",
            "profile": args.profile,
            "config": p,
            "cost_trace": {
                "path": p.trace,
                "width": m.width, "height": m.height, "spp": m.spp,
                "scheduler": m.scheduler,
                "image_ns_per_spp": costs.map.total_ns() / costs.map.spp as f64,
            },
            "cluster": Cluster::salomon(1),
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": Machine::detect(),
        }),
    )?;
    eprintln!("wrote {} and {}", csv_path.display(), figures.display());
    Ok(())
}

/// The figure of merit: wall time (offline) or frame time (interactive), s.
fn time_of(o: &Outcome) -> f64 {
    if o.frame_ns > 0.0 {
        o.frame_ns * 1e-9
    } else {
        o.wall_ns * 1e-9
    }
}

const BELOW_HEADER: [&str; 8] = [
    "mode",
    "scheduler",
    "efficiency_64",
    "speedup_64",
    "first_below_90",
    "efficiency_there",
    "cause",
    "detail",
];

fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r.get(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

/// Why a configuration lost efficiency, from its simulated figures, first match wins:
/// master–worker with a master that only hands out jobs (at 2 nodes half the ranks render);
/// the interactive gather filling the root's time (gather bandwidth); the root's message
/// handling filling the wall (master saturation); a fixed assignment of unequal costs
/// (load imbalance of the static policies); fewer than four units per worker — per thread
/// for the shared-memory policies, per rank for the MPI ones (granularity); uneven busy
/// times (load imbalance); else per-unit communication.
fn cause(r: &BTreeMap<String, String>) -> (String, String) {
    let sched = r["scheduler"].as_str();
    let (nodes, units) = (num(r, "nodes"), num(r, "work_units"));
    let workers = if sched.starts_with("mpi-") {
        nodes
    } else {
        nodes * num(r, "threads_per_node")
    };
    let (mu, imb) = (num(r, "master_utilisation"), num(r, "imbalance"));
    let detail = format!(
        "{units} units for {workers} workers; root busy {:.0} % of the wall; imbalance {imb:.2}",
        100.0 * mu
    );
    let eff = num(r, "efficiency");
    let fixed = matches!(sched, "static-tiles" | "static-rows" | "mpi-static-rows");
    let c = if sched.starts_with("mpi-mw") && eff <= (nodes - 1.0) / nodes + 0.02 {
        "idle master (rank 0 only hands out jobs)"
    } else if mu >= 0.3 && sched == "mpi-static-rows" {
        "gather bandwidth"
    } else if mu >= 0.5 {
        "master saturation"
    } else if fixed && imb > 1.1 {
        "load imbalance (fixed assignment)"
    } else if units < 4.0 * workers {
        "granularity"
    } else if imb > 1.1 {
        "load imbalance"
    } else if mu >= 0.1 {
        "root message handling"
    } else {
        "communication latency"
    };
    (c.into(), detail)
}

fn below90(rows: &[BTreeMap<String, String>]) -> Vec<Vec<String>> {
    let mut groups: BTreeMap<(String, String), Vec<&BTreeMap<String, String>>> = BTreeMap::new();
    for r in rows {
        groups
            .entry((r["mode"].clone(), r["scheduler"].clone()))
            .or_default()
            .push(r);
    }
    let mut out = Vec::new();
    for ((mode, sched), mut g) in groups {
        g.sort_by(|a, b| num(a, "nodes").total_cmp(&num(b, "nodes")));
        let at64 = g.iter().find(|r| num(r, "nodes") == 64.0);
        let first = g.iter().find(|r| num(r, "efficiency") < 0.9);
        let (c, d) = first.map(|r| cause(r)).unwrap_or_default();
        out.push(vec![
            mode,
            sched,
            at64.map_or(String::new(), |r| r["efficiency"].clone()),
            at64.map_or(String::new(), |r| r["speedup"].clone()),
            first.map_or("none".into(), |r| r["nodes"].clone()),
            first.map_or(String::new(), |r| r["efficiency"].clone()),
            c,
            d,
        ]);
    }
    out
}

fn plot(
    figures: &Path,
    profile: &str,
    mode: &str,
    rows: &[BTreeMap<String, String>],
) -> Result<()> {
    let mut by: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let mut max_n: f64 = 1.0;
    for r in rows.iter().filter(|r| r["mode"] == mode) {
        let n = num(r, "nodes");
        max_n = max_n.max(n);
        by.entry(r["scheduler"].clone())
            .or_default()
            .push((n, num(r, "speedup")));
    }
    if by.is_empty() {
        return Ok(());
    }
    let title = match mode {
        "offline" => "Predicted scaling, offline 1024 spp (large-mesh 1920×1080, Salomon)",
        _ => "Predicted scaling, one 1-spp frame (large-mesh 1920×1080, Salomon)",
    };
    let mut chart = Chart::new(title, "nodes (24 cores each)", "speedup over 1 node").log_log();
    chart.legend = LegendPosition::UpperLeft;
    for (name, mut pts) in by {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.series.push(Series::new(name, pts));
    }
    chart.series.push(Series::guide(
        "linear ideal",
        vec![(1.0, 1.0), (max_n, max_n)],
    ));
    let slides = match mode {
        "offline" => &SLIDES_OFFLINE_S,
        _ => &SLIDES_INTERACTIVE_MS,
    };
    chart.series.push(Series::new(
        "CyclesPhi on Salomon (slides)",
        SLIDES_NODES
            .iter()
            .zip(slides)
            .map(|(&n, &t)| (n, slides[0] / t))
            .collect(),
    ));
    chart.write(&figures.join(format!("simulate_{profile}_{mode}")))?;
    Ok(())
}

const VALIDATE_HEADER: [&str; 12] = [
    "run",
    "policy",
    "workers",
    "loadavg1",
    "measured_s",
    "predicted_s",
    "error",
    "matched_s",
    "matched_error",
    "measured_imbalance",
    "predicted_imbalance",
    "git_commit",
];

fn run_validate(dir: &Path, results: &Path, profile: &str, p: &Profile) -> Result<()> {
    let (cal, rows) = validation::validate(dir)
        .with_context(|| format!("validating against {}", dir.display()))?;
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.name.clone(),
                r.policy.clone(),
                r.workers.to_string(),
                fmt(r.loadavg),
                fmt(r.measured_s),
                fmt(r.predicted_s),
                fmt(r.time_error()),
                fmt(r.matched_s),
                fmt(r.matched_error()),
                if r.measured_imbalance.is_nan() {
                    String::new()
                } else {
                    fmt(r.measured_imbalance)
                },
                fmt(r.predicted_imbalance),
                GIT_COMMIT.into(),
            ]
        })
        .collect();
    write_csv(
        &results.join(format!("{profile}.csv")),
        &VALIDATE_HEADER,
        &table,
    )?;
    let errs = validation::max_errors(&rows);
    for (group, e) in &errs {
        eprintln!(
            "{group}: max |error| blind {:.1} %, speed-matched {:.1} %, imbalance {:.3}",
            100.0 * e.blind,
            100.0 * e.matched,
            e.imbalance
        );
    }
    write_json(
        &results.join(format!("{profile}.json")),
        &serde_json::json!({
            "experiment": "simulate",
            "profile": profile,
            "config": p,
            "reference": validation::REFERENCE,
            "calibration_run": validation::CALIBRATION,
            "calibrated_process_cores": cal.cores,
            "image_ns_per_spp": cal.image_ns_per_spp,
            "max_errors": errs.iter().map(|(g, e)| (g.to_string(), serde_json::json!({
                "blind": e.blind, "matched": e.matched, "imbalance": e.imbalance,
            }))).collect::<BTreeMap<_, _>>(),
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": Machine::detect(),
        }),
    )?;
    Ok(())
}

const SLIDES_HEADER: [&str; 10] = [
    "mode",
    "scheduler",
    "nodes",
    "slides_s",
    "simulated_s",
    "error",
    "slides_efficiency",
    "simulated_efficiency",
    "speed",
    "git_commit",
];

/// `fit_to_slides` profiles: per mode and scheduler, the one calibrated per-node speed
/// (`slides::fit`), then every profile node count at that speed.
fn run_fit_to_slides(
    p: &Profile,
    profile: &str,
    policies: &[Policy],
    map: &CostMap,
    m: &Measured,
    results: &Path,
    figures: &Path,
) -> Result<()> {
    if (p.width, p.height, p.spp, p.frame_bytes_per_px)
        != (1920, 1080, slides::OFFLINE_SPP, slides::FRAME_BYTES_PER_PX)
    {
        bail!(
            "simulate: a fit_to_slides profile is the slides' benchmark: width 1920, height \
             1080, spp {}, frame_bytes_per_px {} (Cycles' half4 display buffer)",
            slides::OFFLINE_SPP,
            slides::FRAME_BYTES_PER_PX
        );
    }
    let mut table = Vec::new();
    let mut side = Vec::new();
    let mut speeds = BTreeMap::new();
    if !matches!(policies.first(), Some(Policy::CyclesPhi { .. })) {
        bail!(
            "simulate: a fit_to_slides profile's first scheduler is a CyclesPhi one (its fitted \
             per-node speed is every other scheduler's)"
        );
    }
    for mode in MODES {
        let interactive = mode == "interactive";
        // ptlab's own policies run at the per-node speed fitted for the first (CyclesPhi)
        // policy of the mode: the same Salomon nodes, so times compare directly.
        let mut baseline_speed = None;
        for policy in policies {
            let cyclesphi = matches!(policy, Policy::CyclesPhi { .. });
            let (frames_only, offline_only) = (
                matches!(policy, Policy::StaticRowsGather { .. }),
                matches!(policy, Policy::MasterWorker { .. }),
            );
            if (interactive && offline_only) || (!interactive && frames_only) {
                continue;
            }
            let fit = if cyclesphi {
                let f = slides::fit(policy, map, interactive)?;
                speeds.insert(format!("{mode}/{}", policy.label()), f.speed);
                baseline_speed.get_or_insert(f.speed);
                Some(f)
            } else {
                None
            };
            let speed = fit.as_ref().map_or(
                baseline_speed.expect("the first policy is CyclesPhi"),
                |f| f.speed,
            );
            let costs = Costs::new(map.clone(), p.width, p.height, speed)?;
            let job = slides::job(interactive);
            let traces = results.join(format!("{profile}_traces"));
            std::fs::create_dir_all(&traces)?;
            let mut t1 = None;
            for &n in &p.nodes {
                // `n` rendering nodes: CyclesPhi's clients (its master on a node of its
                // own); a master–worker master that does not render takes one more node,
                // as CyclesPhi's does; `mpi-static-rows` renders on every node.
                let ranks = match policy {
                    Policy::MasterWorker {
                        master_renders: false,
                        ..
                    } => n + 1,
                    _ => n,
                };
                let cluster = Cluster::salomon(ranks);
                let record = n == p.trace_nodes;
                let o = ptlab::sim::simulate(policy, &costs, &job, &cluster, record)?;
                let t = time_of(&o);
                let t1 = *t1.get_or_insert(t);
                if record && o.units.len() <= MAX_TRACE_UNITS {
                    ptlab::sim::trace::write(
                        &o,
                        &traces.join(format!("{mode}_{}_n{n}.json", policy.label())),
                    )?;
                }
                table.push(vec![
                    mode.into(),
                    policy.label(),
                    n.to_string(),
                    o.policy.clone(),
                    cluster.threads.to_string(),
                    fmt(t),
                    fmt(t1 / t),
                    fmt(t1 / t / n as f64),
                    fmt(o.imbalance()),
                    fmt(o.mean_node_idle()),
                    fmt(o.master_utilisation()),
                    o.work_units.to_string(),
                    o.messages.to_string(),
                    o.bytes.to_string(),
                    job.spp().to_string(),
                    GIT_COMMIT.into(),
                ]);
            }
            let Some(fit) = fit else {
                continue;
            };
            let unit = if interactive { 1e3 } else { 1.0 };
            let (es, em, err) = (
                fit.slides_efficiency(),
                fit.simulated_efficiency(),
                fit.errors(),
            );
            println!(
                "\n{mode}, {} (per-node speed {:.4} × the cost map's core; max |error| {:.1} %)",
                policy.label(),
                fit.speed,
                100.0 * fit.max_abs_error()
            );
            println!(
                "| nodes | slides {u} | simulated {u} | error | slides eff. | simulated eff. |",
                u = if interactive { "ms" } else { "s" }
            );
            println!("|---|---|---|---|---|---|");
            for (i, &n) in slides::NODES.iter().enumerate() {
                println!(
                    "| {n} | {:.0} | {:.1} | {:+.1} % | {:.3} | {:.3} |",
                    fit.slides_s[i] * unit,
                    fit.simulated_s[i] * unit,
                    100.0 * err[i],
                    es[i],
                    em[i]
                );
                side.push(vec![
                    mode.into(),
                    policy.label(),
                    n.to_string(),
                    fmt(fit.slides_s[i]),
                    fmt(fit.simulated_s[i]),
                    fmt(err[i]),
                    fmt(es[i]),
                    fmt(em[i]),
                    fmt(fit.speed),
                    GIT_COMMIT.into(),
                ]);
            }
        }
    }
    let csv_path = results.join(format!("{profile}_scaling.csv"));
    write_csv(&csv_path, &HEADER, &table)?;
    write_csv(
        &results.join(format!("{profile}_slides.csv")),
        &SLIDES_HEADER,
        &side,
    )?;
    let rows = read_rows(&csv_path)?;
    for mode in MODES {
        plot(figures, profile, mode, &rows)?;
    }
    write_json(
        &results.join(format!("{profile}.json")),
        &serde_json::json!({
            "experiment": "simulate",
            "profile": profile,
            "config": p,
            "calibration": "one per-node speed per mode and CyclesPhi scheduler, fitted to the \
                            whole slides table (minimax relative time error over 1–64 nodes); \
                            every other scheduler runs at the first CyclesPhi one's speed",
            "nodes": "rendering nodes: CyclesPhi's clients and a master–worker's workers, \
                      each with a master node of its own; mpi-static-rows renders on every node",
            "fitted_speed": speeds,
            "frame_bytes_per_px": slides::FRAME_BYTES_PER_PX,
            "cost_trace": {
                "path": p.trace,
                "width": m.width, "height": m.height, "spp": m.spp,
                "scheduler": m.scheduler,
            },
            "cluster": Cluster::salomon(1),
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": Machine::detect(),
        }),
    )?;
    eprintln!("wrote {} and {}", csv_path.display(), figures.display());
    Ok(())
}

/// Reads a CSV written by `write_csv` into rows keyed by the header.
fn read_rows(path: &Path) -> Result<Vec<BTreeMap<String, String>>> {
    let mut rdr = csv::Reader::from_path(path)?;
    let h: Vec<String> = rdr.headers()?.iter().map(str::to_string).collect();
    let mut out = Vec::new();
    for r in rdr.records() {
        let r = r?;
        out.push(
            h.iter()
                .cloned()
                .zip(r.iter().map(str::to_string))
                .collect(),
        );
    }
    Ok(out)
}
