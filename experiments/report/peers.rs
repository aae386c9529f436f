//! Report section of the `peers` experiment (issue #9): ptlab's throughput relative to
//! Mitsuba 3 per scene and variant (and Blender Cycles where measured), how each peer's
//! image agrees with ptlab's, and the CPU time each renderer needs to reach a relMSE
//! target against the Mitsuba references. Reads `results/peers/<profile>_ratios.csv`,
//! `<profile>_agreement.csv` and `<profile>_time_to_error.csv`. Shared with the `peers`
//! binary (which writes `<profile>.md`); the report's choice of profile and its findings
//! are `peers_summary.rs`.

#![allow(dead_code)] // the peers binary uses `section_for`, the report binary also `g`

use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

/// Columns of `<profile>_ratios.csv` (written by `experiments/peers.rs`).
pub const RATIO_HEADER: [&str; 12] = [
    "scene",
    "peer",
    "metric",
    "runs",
    "ptlab_median",
    "peer_median",
    "ratio_min",
    "ratio_median",
    "ratio_max",
    "target",
    "meets_target",
    // Which ptlab: `ptlab` (the default backend) or `ptlab-<accel>`; files written before
    // the column existed are all `ptlab`.
    "ours",
];

/// Columns of `<profile>_agreement.csv` (peer image vs ptlab's of the same run).
pub const AGREEMENT_HEADER: [&str; 10] = [
    "scene",
    "run",
    "peer",
    "status",
    "reason",
    "mean_ratio_r",
    "mean_ratio_g",
    "mean_ratio_b",
    "mean_ratio",
    "relmse_vs_ptlab",
];

/// Columns of `<profile>_time_to_error.csv`.
pub const TTE_HEADER: [&str; 5] = ["scene", "renderer", "relmse_target", "cpu_s", "method"];

/// A rate or ratio for the tables: millions above 10⁴, else three decimals.
pub fn g(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => {
            if x.abs() >= 1e4 {
                format!("{:.3} M", x / 1e6)
            } else {
                format!("{x:.3}")
            }
        }
        _ => "–".into(),
    }
}

/// The section for one profile, `None` when its ratio table is missing.
pub fn section_for(results: &Path, profile: &str) -> Result<Option<String>> {
    let dir = results.join("peers");
    let ratios = dir.join(format!("{profile}_ratios.csv"));
    if !ratios.is_file() {
        return Ok(None);
    }
    let mut s = String::new();
    let title = if profile == "cycles" {
        "ptlab vs Mitsuba 3 and Blender Cycles"
    } else {
        "ptlab vs Mitsuba 3"
    };
    writeln!(s, "## Peers: {title} (profile `{profile}`)\n")?;
    let prov: serde_json::Value = std::fs::read_to_string(dir.join(format!("{profile}.json")))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    let cfg = &prov["config"];
    if !cfg.is_null() {
        writeln!(
            s,
            "{}×{} px, {} spp, `max_depth` {}, {} threads, independent sampler, {} alternating runs; \
             rates are samples per CPU-second of the render call (getrusage, all threads), \
             Mitsuba's JIT variants after a warm-up render. Machine: {} (widest vector ISA: {}); load average at the end: {}.\n",
            cfg["res"],
            cfg["res"],
            cfg["spp"],
            cfg["max_depth"],
            cfg["threads"],
            cfg["runs"],
            prov["machine"]["cpu_model"].as_str().unwrap_or("?"),
            prov["machine"]["vector_isa"]
                .as_str()
                .unwrap_or("not recorded"),
            prov["loadavg_end"].as_str().unwrap_or("?"),
        )?;
    }
    // Which backend and SIMD path each ptlab renderer ran (issue #15 asks every figure to
    // say), from the runs' own provenance; files from before the column have none.
    let runs = dir.join(format!("{profile}.csv"));
    if runs.is_file() {
        let mut seen = std::collections::BTreeMap::new();
        for r in crate::common::read_rows(&runs)? {
            if let Some(a) = r.get("accel").filter(|a| !a.is_empty()) {
                // The kernel form too, where the runs record it (files before the column
                // have none).
                let what = match r.get("kernel").filter(|k| !k.is_empty()) {
                    Some(k) => format!("{a}, {k} kernel"),
                    None => a.clone(),
                };
                seen.entry(r["renderer"].clone()).or_insert(what);
            }
        }
        if !seen.is_empty() {
            let list: Vec<String> = seen.iter().map(|(k, v)| format!("`{k}` = {v}")).collect();
            writeln!(
                s,
                "ptlab's acceleration backends (SIMD path) and kernel forms: {}.\n",
                list.join(", ")
            )?;
        }
    }
    if let Some(r) = prov["mitsuba_skipped"].as_str() {
        writeln!(s, "**Mitsuba peers skipped:** {r}\n")?;
    }
    if let Some(r) = prov["cycles_skipped"].as_str() {
        writeln!(s, "**Cycles peer skipped:** {r}\n")?;
    }
    writeln!(
        s,
        "| scene | ptlab (backend) | peer | ptlab M samples/CPU-s | peer M samples/CPU-s | ratio min | median | max | target | met |"
    )?;
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|")?;
    for r in crate::common::read_rows(&ratios)?
        .iter()
        .filter(|r| r["metric"] == "samples_per_cpu_s")
    {
        let m = |k: &str| {
            r[k].parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .map_or("–".into(), |x| format!("{:.3}", x / 1e6))
        };
        writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r["scene"],
            r.get("ours").map_or("ptlab", String::as_str),
            r["peer"],
            m("ptlab_median"),
            m("peer_median"),
            g(&r["ratio_min"]),
            g(&r["ratio_median"]),
            g(&r["ratio_max"]),
            g(&r["target"]),
            if r["meets_target"].is_empty() {
                "–"
            } else {
                &r["meets_target"]
            },
        )?;
    }
    let agree = dir.join(format!("{profile}_agreement.csv"));
    if agree.is_file() {
        let rows = crate::common::read_rows(&agree)?;
        if !rows.is_empty() {
            writeln!(
                s,
                "\nEach peer's image against ptlab's of the same run (mean ratio = peer ÷ \
                 ptlab, averaged over R, G, B; relMSE with ptlab's image as the reference, \
                 both noisy, so Mitsuba's value is what agreeing renderers reach):\n"
            )?;
            writeln!(s, "| scene | run | peer | mean ratio R | G | B | relMSE |")?;
            writeln!(s, "|---|---|---|---|---|---|---|")?;
            for r in &rows {
                writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} |",
                    r["scene"],
                    r["run"],
                    r["peer"],
                    g(&r["mean_ratio_r"]),
                    g(&r["mean_ratio_g"]),
                    g(&r["mean_ratio_b"]),
                    g(&r["relmse_vs_ptlab"]),
                )?;
            }
        }
    }
    let tte = dir.join(format!("{profile}_time_to_error.csv"));
    if tte.is_file() {
        let t = crate::common::read_rows(&tte)?;
        if let Some(first) = t.first() {
            writeln!(
                s,
                "\nCPU seconds to reach relMSE {} against the Mitsuba reference (one render \
                 per spp level, interpolated: no interval, indicative only):\n",
                g(&first["relmse_target"])
            )?;
            writeln!(s, "| scene | renderer | CPU s | how |")?;
            writeln!(s, "|---|---|---|---|")?;
            for r in &t {
                writeln!(
                    s,
                    "| {} | {} | {} | {} |",
                    r["scene"],
                    r["renderer"],
                    g(&r["cpu_s"]),
                    r["method"]
                )?;
            }
        }
    }
    Ok(Some(s))
}
