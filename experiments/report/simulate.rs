//! Report section of the `simulate` experiment (issue #8): predicted strong scaling of
//! every scheduler on 1…1024 Salomon nodes beside the slides' CyclesPhi points, where each
//! falls below 90 % efficiency and why, and the simulator's validation errors on this
//! machine. Reads `results/simulate/<profile>_*.csv` (`medium`, else `full`, else `quick`)
//! and `validate.csv`.

use std::collections::BTreeMap;
use std::path::Path;

type Row = BTreeMap<String, String>;

fn read(path: &Path) -> anyhow::Result<Option<Vec<Row>>> {
    if !path.exists() {
        return Ok(None);
    }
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
    Ok(Some(out))
}

fn num(r: &Row, k: &str) -> f64 {
    r.get(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

fn pct(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{:.0} %", 100.0 * v)
    }
}

/// The section's Markdown, or `None` when the experiment has not been run. `results` is
/// the `reports/results` directory; figure links are relative to `reports/`.
/// The Markdown alone, for `tests/sim.rs` (the report calls [`section_parts`]).
#[allow(dead_code)]
pub fn section(results: &Path) -> anyhow::Result<Option<String>> {
    Ok(section_parts(results, &["medium", "full", "quick"])?.map(|p| p.body))
}

/// A section's parts: the profile it reports, its Markdown and its findings (the report's
/// `Section`; this file is also compiled alone by `tests/sim.rs`, hence no crate types).
#[allow(dead_code)] // `tests/sim.rs` reads only `body`
pub struct Parts {
    pub profile: String,
    pub body: String,
    pub findings: Vec<String>,
}

/// The section for the first of `profiles` with a scaling table.
pub fn section_parts(results: &Path, profiles: &[&str]) -> anyhow::Result<Option<Parts>> {
    let dir = results.join("simulate");
    let Some(profile) = profiles
        .iter()
        .copied()
        .find(|p| dir.join(format!("{p}_scaling.csv")).is_file())
    else {
        return Ok(None);
    };
    let Some(rows) = read(&dir.join(format!("{profile}_scaling.csv")))? else {
        return Ok(None);
    };
    let below = read(&dir.join(format!("{profile}_below90.csv")))?.unwrap_or_default();
    let mut md = String::new();
    md.push_str("## Simulated strong scaling to 1024 nodes\n\n");
    md.push_str(
        "A simulation is deterministic: it has no replicates and no timing noise. Its \
         uncertainty is the model's, which the validation below bounds on this machine and \
         the CyclesPhi reproduction bounds against the slides.\n\n",
    );
    let mut findings = Vec::new();
    for mode in ["offline", "interactive"] {
        let of: Vec<&Row> = below.iter().filter(|r| r["mode"] == mode).collect();
        let first = |r: &Row| r["first_below_90"].parse::<f64>().unwrap_or(f64::INFINITY);
        let best = of.iter().max_by(|a, b| first(a).total_cmp(&first(b)));
        let worst = of.iter().min_by(|a, b| first(a).total_cmp(&first(b)));
        if let (Some(b), Some(w)) = (best, worst) {
            let when = |r: &Row| {
                if r["first_below_90"].is_empty() {
                    "never (to 1024 nodes)".to_string()
                } else {
                    format!("at {} nodes", r["first_below_90"])
                }
            };
            findings.push(format!(
                "{mode} ({}): `{}` stays longest above 90 % efficiency (falls below {}; \
                 {} at 64 nodes); `{}` falls first, {} ({}) \
                 ([figure](figures/simulate_{profile}_{mode}.png)).",
                if mode == "offline" {
                    "1920×1080, 1024 spp"
                } else {
                    "1-spp frames"
                },
                b["scheduler"],
                when(b),
                pct(num(b, "efficiency_64")),
                w["scheduler"],
                when(w),
                w["cause"],
            ));
        }
    }
    if let Some(fit) = read(&dir.join("cyclesphi_slides.csv"))? {
        for mode in ["offline", "interactive"] {
            let g: Vec<&Row> = fit
                .iter()
                .filter(|r| r["mode"] == mode && r["scheduler"] == "cyclesphi")
                .collect();
            if !g.is_empty() {
                let worst = g.iter().fold(0.0f64, |a, r| a.max(num(r, "error").abs()));
                findings.push(format!(
                    "CyclesPhi as built, {mode}: the slides' Salomon times reproduced within \
                     {:.1} % at every node count 1–64 with one fitted per-node speed \
                     ([section](#simulate)).",
                    100.0 * worst
                ));
            }
        }
    }
    md.push_str(
        "`simulate` (`src/sim/`) replays every scheduler's decisions in simulated time from a \
         measured per-pixel cost map (a 1-thread `dynamic-pixels --chunk 16` trace of \
         `large-mesh` at 192×108, rescaled to 1920×1080) on Salomon nodes (24 cores, one \
         rank per node, InfiniBand FDR56: α = 1.5 µs, β = 6 GB/s, sourced in \
         `src/sim/network.rs`). Speedup is against the same scheduler on one node; the \
         dashed line is the linear ideal, the dotted one the slides' CyclesPhi times on \
         Salomon (Tatra T87, 1920×1080) normalised to their 1-node time. Shared-memory \
         schedulers beyond one node are their distributed analogues (module docs of \
         `ptlab::sim`). Core speed is this machine's (`speed = 1`): absolute times are \
         indicative, speedups and efficiencies are the result.\n\n",
    );
    for mode in ["offline", "interactive"] {
        md.push_str(&format!(
            "![{mode} strong scaling](figures/simulate_{profile}_{mode}.svg)\n\n"
        ));
    }
    // Efficiency table at selected node counts.
    let picks = [2.0, 8.0, 64.0, 256.0, 1024.0];
    for mode in ["offline", "interactive"] {
        let mut by: BTreeMap<String, BTreeMap<u64, f64>> = BTreeMap::new();
        let mut t1: BTreeMap<String, f64> = BTreeMap::new();
        for r in rows.iter().filter(|r| r["mode"] == mode) {
            let n = num(r, "nodes");
            by.entry(r["scheduler"].clone())
                .or_default()
                .insert(n as u64, num(r, "efficiency"));
            if n == 1.0 {
                t1.insert(r["scheduler"].clone(), num(r, "wall_s"));
            }
        }
        let unit = if mode == "offline" { "s" } else { "ms" };
        let scale = if mode == "offline" { 1.0 } else { 1e3 };
        md.push_str(&format!(
            "**{mode}** ({}) — parallel efficiency by node count\n\n| scheduler | 1 node ({unit}) |",
            if mode == "offline" { "1024 spp" } else { "one 1-spp frame" }
        ));
        for n in picks {
            md.push_str(&format!(" {n} |"));
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---|".repeat(picks.len()));
        md.push('\n');
        for (s, e) in &by {
            md.push_str(&format!(
                "| {s} | {:.1} |",
                t1.get(s).copied().unwrap_or(f64::NAN) * scale
            ));
            for n in picks {
                md.push_str(&format!(
                    " {} |",
                    pct(e.get(&(n as u64)).copied().unwrap_or(f64::NAN))
                ));
            }
            md.push('\n');
        }
        let slides = if mode == "offline" {
            494.0 / (8.0 * 64.0)
        } else {
            750.0 / (14.0 * 64.0)
        };
        md.push_str(&format!(
            "\nCyclesPhi on Salomon (slides), 64 nodes: {}. `mpi-mw-blocking-rounds` is \
             ptlab's rounds that wait for every job (called `rounds`, and wrongly \
             CyclesPhi's, before issue #14); CyclesPhi's own protocol is reproduced below.\n\n",
            pct(slides)
        ));
    }
    if let Some(fit) = read(&dir.join("cyclesphi_slides.csv"))? {
        md.push_str(&cyclesphi_section(&fit));
    }
    if !below.is_empty() {
        md.push_str(
            "**Where efficiency first falls below 90 %, and why** (from the simulated root \
             utilisation, units per node and imbalance at that node count)\n\n\
             | mode | scheduler | 64-node efficiency | first < 90 % | there | cause | detail |\n\
             |---|---|---|---|---|---|---|\n",
        );
        for r in &below {
            md.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                r["mode"],
                r["scheduler"],
                pct(num(r, "efficiency_64")),
                r["first_below_90"],
                pct(num(r, "efficiency_there")),
                r["cause"],
                r["detail"]
            ));
        }
        md.push('\n');
    }
    if let Some(v) = read(&dir.join("validate.csv"))? {
        let (mut worst, mut worst_m): (BTreeMap<&str, f64>, BTreeMap<&str, f64>) =
            Default::default();
        for r in &v {
            let g = if r["run"].starts_with("mpi-") {
                "MPI"
            } else {
                "shared-memory"
            };
            let e = worst.entry(g).or_default();
            *e = e.max(num(r, "error").abs());
            let e = worst_m.entry(g).or_default();
            *e = e.max(num(r, "matched_error").abs());
        }
        md.push_str(
            "**Validation on this machine** (`scripts/sim-validate`, then `simulate --profile \
             validate`; large-mesh 96², 32 spp; shared-memory schedulers at 1–2 threads, MPI \
             master–worker and static rows at 1–4 ranks, oversubscribed on 2 cores loaded by \
             other jobs). *Blind*: one calibrated core share for every run; *speed-matched*: \
             each run's own rendering speed, testing the scheduling model alone. Largest \
             errors of the wall (or frame) time:\n\n| group | blind | speed-matched |\n|---|---|---|\n",
        );
        for (g, e) in &worst {
            md.push_str(&format!("| {g} | {} | {} |\n", pct(*e), pct(worst_m[g])));
        }
        md.push_str("\nPer run: `results/simulate/validate.csv`.\n\n");
        if let (Some(b), Some(m)) = (worst.get("shared-memory"), worst_m.get("shared-memory")) {
            findings.push(format!(
                "Simulator against this machine's measurements (shared-memory schedulers): \
                 largest wall-time error {} blind, {} speed-matched.",
                pct(*b),
                pct(*m)
            ));
        }
    }
    Ok(Some(Parts {
        profile: profile.to_string(),
        body: md,
        findings,
    }))
}

/// The slides' tables beside the simulated CyclesPhi (`cyclesphi_slides.csv` of
/// `simulate --profile cyclesphi`), with where each residual comes from.
fn cyclesphi_section(rows: &[Row]) -> String {
    let mut md = String::from(
        "### CyclesPhi reproduced: the slides' Salomon tables\n\n\
         `simulate --profile cyclesphi` models CyclesPhi as `sched::mpi` builds it \
         (`src/sim/policies/cyclesphi.rs`): n rendering clients plus the master on a node of \
         its own (the slides' node count is the clients: 2 nodes are 1.98× one); offline, \
         one-row jobs rendered pixel by pixel (`dynamic, 1`) while the communication thread \
         loops through Gatherv (samples) → Gatherv (row) → Gatherv (rendered rows) → \
         Scatterv (next row) without waiting for any job, each round's time from its \
         message sizes in the α–β FDR model, new rows picked up at the render task's 100 µs \
         poll; interactive, per frame Bcast → every client's fixed rows at 1 spp → Gatherv \
         of half4 display pixels (8 B/px: Cycles' `DisplayBuffer::rgba_half`, which the \
         slides' kernel fills with `omp_convert_to_half_float`) through the root's adapter. \
         **One number is calibrated per mode**: the per-node compute speed over today's \
         large-mesh cost map, fitted to the whole table (the speed minimising the largest \
         relative time error over 1–64 nodes); nothing else is fitted.\n\n",
    );
    let mut groups: BTreeMap<(String, String), Vec<&Row>> = BTreeMap::new();
    for r in rows {
        groups
            .entry((r["mode"].clone(), r["scheduler"].clone()))
            .or_default()
            .push(r);
    }
    for ((mode, sched), g) in groups.iter().rev() {
        let interactive = mode == "interactive";
        let (unit, scale) = if interactive { ("ms", 1e3) } else { ("s", 1.0) };
        let worst = g.iter().fold(0.0f64, |a, r| a.max(num(r, "error").abs()));
        md.push_str(&format!(
            "**{mode}, `{sched}`** (per-node speed {:.3} × the cost map's core; largest time \
             error {:.1} %)\n\n| nodes | slides ({unit}) | simulated ({unit}) | error | slides \
             efficiency | simulated efficiency |\n|---|---|---|---|---|---|\n",
            num(g[0], "speed"),
            100.0 * worst
        ));
        for r in g {
            md.push_str(&format!(
                "| {} | {:.0} | {:.1} | {:+.1} % | {:.3} | {:.3} |\n",
                r["nodes"],
                num(r, "slides_s") * scale,
                num(r, "simulated_s") * scale,
                100.0 * num(r, "error"),
                num(r, "slides_efficiency"),
                num(r, "simulated_efficiency")
            ));
        }
        md.push('\n');
    }
    md.push_str(
        "Where the residuals come from. *Offline*: the slides' times are rounded to whole \
         seconds (8 s at 64 nodes is 7.5–8.5 s, ±6 %), and their 8–32-node efficiencies \
         above 1 (up to 1.05) are superlinear effects no protocol model has (caches); the \
         model's own loss at 64 nodes (97 %) is the tail of 16–17 rows per client, the \
         collective loop costing microseconds per round. *Interactive*: the frame is \
         compute / n plus a gather of the whole half4 frame (16.6 MB, ≈ 2.8 ms through one \
         6 GB/s FDR adapter) that does not shrink with n — that constant is what takes the \
         64-node efficiency to 83 %, as on the slides — while the slides' 16–32-node \
         superlinearity (up to 1.09) is again outside any protocol model, so the fit \
         balances +7 % there against −7 % at one node. *Interleaved vs contiguous*: with \
         contiguous bands the clients holding the expensive terrain rows do more work than \
         those holding the cheap sky (simulated efficiency 66 % already at 4 nodes, 58 % at \
         64), and no single speed brings that table within 28 %; interleaved rows reproduce it, so interleaving is the reading the numbers \
         support and `mpi-static-rows --rows interleaved` is the default. 128–1024 nodes \
         (`results/simulate/cyclesphi_scaling.csv`) extrapolate the same model.\n\n",
    );
    md
}
