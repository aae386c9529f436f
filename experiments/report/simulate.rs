//! Report section of the `simulate` experiment (issue #8): predicted strong scaling of
//! every scheduler on 1…1024 Salomon nodes beside the slides' CyclesPhi points, where each
//! falls below 90 % efficiency and why, and the simulator's validation errors on this
//! machine. Reads `results/simulate/{quick,full}_*.csv` and `validate.csv`.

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
pub fn section(results: &Path) -> anyhow::Result<Option<String>> {
    let dir = results.join("simulate");
    let profile = if dir.join("full_scaling.csv").exists() {
        "full"
    } else {
        "quick"
    };
    let Some(rows) = read(&dir.join(format!("{profile}_scaling.csv")))? else {
        return Ok(None);
    };
    let below = read(&dir.join(format!("{profile}_below90.csv")))?.unwrap_or_default();
    let mut md = String::new();
    md.push_str("## Simulated strong scaling to 1024 nodes\n\n");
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
            "\nCyclesPhi on Salomon (slides), 64 nodes: {}.\n\n",
            pct(slides)
        ));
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
    }
    Ok(Some(md))
}
