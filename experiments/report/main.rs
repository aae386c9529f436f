//! `report`: regenerates `<out>/REPORT.md` (default `reports/REPORT.md`) from the
//! experiments' CSV and JSON results under `<out>/results/`, linking the figures under
//! `<out>/figures/`. Nothing is measured here: every number in the report is read from a
//! result file, so the report can always be rebuilt and never disagrees with the CSVs.
//!
//! ```text
//! cargo run --release --bin report [-- --out reports]
//! ```
//!
//! Each section is one module with `pub fn section(results: &Path) ->
//! anyhow::Result<Option<String>>` (Markdown, figure links relative to `<out>/`, `None`
//! when that experiment has no results); adding one is a `mod` line and a [`SECTIONS`]
//! entry.

#[path = "../common/mod.rs"]
mod common;

mod convergence;
mod interactive;
mod peers;
mod property_a;
mod rays;
mod scaling;
mod simulate;

use anyhow::{Context, Result};
use clap::Parser;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

type Section = fn(&Path) -> Result<Option<String>>;

/// The report's sections, in order: (results folder, generator).
const SECTIONS: &[(&str, Section)] = &[
    ("convergence", convergence::section),
    ("property_a", property_a::section),
    ("scaling", scaling::section),
    ("interactive", interactive::section),
    ("simulate", simulate::section),
    ("peers", peers::section),
    ("rays", rays::section),
];

#[derive(Parser)]
#[command(
    name = "report",
    about = "Regenerates REPORT.md from the experiment results"
)]
struct Args {
    /// Output root holding `results/` and `figures/`; the report is `<out>/REPORT.md`.
    #[arg(long, default_value = "reports")]
    out: PathBuf,
}

/// Profiles in order of preference when an experiment has results of several.
const PROFILES: [&str; 3] = ["full", "quick", "tiny"];

/// The profile whose results a section reports: the first of [`PROFILES`] with a
/// `<profile>.json` provenance file in `dir`.
pub fn pick_profile(dir: &Path) -> Option<String> {
    PROFILES
        .iter()
        .find(|p| dir.join(format!("{p}.json")).is_file())
        .map(|p| p.to_string())
}

/// An experiment's provenance JSON.
pub fn provenance(dir: &Path, profile: &str) -> Result<serde_json::Value> {
    let p = dir.join(format!("{profile}.json"));
    serde_json::from_str(
        &std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?,
    )
    .with_context(|| format!("parsing {}", p.display()))
}

/// One line of provenance for a section: profile, commit, machine, load average.
pub fn provenance_line(v: &serde_json::Value) -> String {
    let m = &v["machine"];
    let mut s = format!(
        "*Provenance:* profile `{}`, commit `{}`, ptlab {}, {} ({} cores, {:.0} GiB)",
        v["profile"].as_str().unwrap_or("?"),
        v["git_commit"].as_str().unwrap_or("?"),
        v["crate_version"].as_str().unwrap_or("?"),
        m["cpu_model"].as_str().unwrap_or("?"),
        m["cores"].as_u64().unwrap_or(0),
        m["memory_bytes"].as_f64().unwrap_or(0.0) / (1u64 << 30) as f64
    );
    if let Some(l) = v["loadavg_at_start"].as_str() {
        let _ = write!(s, ", load average at start {l}");
    }
    s.push('.');
    s
}

/// A Markdown table.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|", header.join(" | "));
    for _ in header {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// A figure link (relative to the report) when its PNG exists.
pub fn figure(results: &Path, stem: &str, caption: &str) -> Option<String> {
    let out = results.parent()?;
    out.join(format!("figures/{stem}.png"))
        .is_file()
        .then(|| format!("![{caption}](figures/{stem}.png)\n"))
}

/// A number with `digits` significant digits, or `–` when missing.
pub fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => {
            let mag = if x == 0.0 {
                0
            } else {
                x.abs().log10().floor() as i32
            };
            let dec = (digits as i32 - 1 - mag).max(0) as usize;
            format!("{x:.dec$}")
        }
        _ => "–".into(),
    }
}

/// A JSON array of a config as a comma-separated list (strings unquoted); empty otherwise.
pub fn json_list(v: &serde_json::Value) -> String {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|x| {
                    x.as_str()
                        .map(str::to_string)
                        .unwrap_or_else(|| x.to_string())
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default()
}

/// Parses a CSV field (empty = missing).
pub fn field(r: &std::collections::BTreeMap<String, String>, k: &str) -> Option<f64> {
    r.get(k).and_then(|v| v.parse().ok())
}

fn main() -> Result<()> {
    let args = Args::parse();
    let results = args.out.join("results");
    let mut body = String::new();
    let mut missing = Vec::new();
    let mut profiles = BTreeSet::new();
    // Sections whose results come from the `full` profile (they are reported in preference).
    let mut full_sections = Vec::new();
    for (name, f) in SECTIONS {
        match f(&results).with_context(|| format!("report section `{name}`"))? {
            Some(md) => {
                if let Some(p) = pick_profile(&results.join(name)) {
                    if p == "full" {
                        full_sections.push(*name);
                    }
                    profiles.insert(p);
                }
                body.push_str(&md);
                body.push('\n');
            }
            None => missing.push(*name),
        }
    }
    let mut doc = String::from("# ptlab experiment report\n\n");
    let profiles: Vec<String> = profiles.into_iter().collect();
    let _ = writeln!(
        doc,
        "Generated by `cargo run --release --bin report` from the CSV and JSON files under \
         `results/` (run every experiment and this with `scripts/experiments quick|full`). \
         Do not edit by hand.\n"
    );
    let partial: Vec<&String> = profiles.iter().filter(|p| *p != "full").collect();
    if !partial.is_empty() {
        let also_full = if full_sections.is_empty() {
            String::new()
        } else {
            format!(
                " except the sections {}, which come from their `full` profile",
                full_sections.join(", ")
            )
        };
        let _ = writeln!(
            doc,
            "> **This is a `{}` run**{also_full} (CI-sized profile: few replicates, small \
             images). Timings come from a shared 2-core machine and are noisy; ratios measured \
             side by side in one run are what to read. The `full` profile gives paper-quality \
             numbers.\n",
            partial
                .iter()
                .map(|p| p.as_str())
                .collect::<Vec<_>>()
                .join("`/`")
        );
    }
    if !missing.is_empty() {
        let _ = writeln!(doc, "Not run (no results): {}.\n", missing.join(", "));
    }
    for p in &profiles {
        let t = results.join(format!("{p}_timings.csv"));
        if t.is_file() {
            let rows: Vec<Vec<String>> = common::read_rows(&t)?
                .into_iter()
                .map(|r| {
                    vec![
                        r["experiment"].clone(),
                        r["seconds"].clone(),
                        r["loadavg_at_start"].clone(),
                    ]
                })
                .collect();
            let _ = writeln!(
                doc,
                "Running times of `scripts/experiments {p}` (2 cores shared with other jobs; \
                 load averages 1/5/15 min):\n\n{}",
                table(&["experiment", "seconds", "load average at start"], &rows)
            );
        }
    }
    doc.push_str(&body);
    let path = args.out.join("REPORT.md");
    common::write_text(&path, &doc)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
