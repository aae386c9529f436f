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
//! anyhow::Result<Option<Section>>` (Markdown, figure links relative to `<out>/`, and the
//! findings the one-page summary lists; `None` when that experiment has no results);
//! adding one is a `mod` line and a [`SECTIONS`] entry.
//!
//! The report mixes profiles: each section reports the most research-grade profile it
//! has results of — `medium`, else `full`, else `quick` ([`PROFILES`]) — and says which,
//! and which others exist. Comparisons carry intervals ([`stats`]).

#[path = "../common/mod.rs"]
mod common;

mod compare;
mod convergence;
mod interactive;
mod peers;
mod peers_summary;
mod property_a;
mod rays;
mod scaling;
mod simulate;
mod stats;

use anyhow::{Context, Result};
use clap::Parser;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One section of the report: its Markdown and its findings, one Markdown bullet each
/// (without the leading `* `), which the summary lists with a link to the section.
pub struct Section {
    /// The profile whose results the section reports.
    pub profile: String,
    pub body: String,
    pub findings: Vec<String>,
}

impl Section {
    pub fn new(profile: &str, body: String, findings: Vec<String>) -> Section {
        Section {
            profile: profile.to_string(),
            body,
            findings,
        }
    }
}

type Generator = fn(&Path) -> Result<Option<Section>>;

/// The report's sections, in order: (results folder, generator). The folder is also the
/// section's HTML anchor (`#convergence`, …), which the summary links.
const SECTIONS: &[(&str, Generator)] = &[
    ("convergence", convergence::section),
    ("property_a", property_a::section),
    ("scaling", scaling::section),
    ("interactive", interactive::section),
    ("simulate", simulate_section),
    ("peers", peers_summary::section),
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

/// Profiles in order of preference when an experiment has results of several: the
/// research profile (`medium`: 128²–256², 5–8 replicates, sized to run in an hour), then
/// the paper profile (`full`), then CI's (`quick`) and the tests' (`tiny`).
pub const PROFILES: [&str; 4] = ["medium", "full", "quick", "tiny"];

/// The profile whose results a section reports: the first of [`PROFILES`] with a
/// `<profile>.json` provenance file and the file `<profile><finished>` in `dir` (the
/// output its binary writes last, e.g. `_slopes.csv`), so that a profile whose run is
/// still going, or was interrupted, gives way to the next one.
pub fn pick_profile(dir: &Path, finished: &str) -> Option<String> {
    PROFILES
        .iter()
        .find(|p| {
            dir.join(format!("{p}.json")).is_file() && dir.join(format!("{p}{finished}")).is_file()
        })
        .map(|p| p.to_string())
}

/// [`pick_profile`] for the error experiments: a profile whose slopes file exists but
/// whose every (scene, sampler) has fewer than two replicate seeds (an interrupted run's
/// first replicate) gives way to the next, since it cannot carry an interval.
pub fn pick_error_profile(dir: &Path) -> Option<String> {
    PROFILES
        .iter()
        .find(|p| {
            let slopes = dir.join(format!("{p}_slopes.csv"));
            dir.join(format!("{p}.json")).is_file()
                && common::read_rows(&slopes).is_ok_and(|rows| {
                    rows.iter()
                        .filter(|r| r["seed"] == "mean")
                        .filter_map(|r| r["replicates"].parse::<u32>().ok())
                        .min()
                        .is_some_and(|n| n >= 2)
                })
        })
        .map(|p| p.to_string())
}

/// The profiles of [`PROFILES`] with results in `dir`.
pub fn available_profiles(dir: &Path) -> Vec<&'static str> {
    PROFILES
        .iter()
        .copied()
        .filter(|p| dir.join(format!("{p}.json")).is_file())
        .collect()
}

/// The sentence under a section's title saying which profile it reports and why.
pub fn profile_note(dir: &Path, chosen: &str) -> String {
    let others: Vec<String> = available_profiles(dir)
        .into_iter()
        .filter(|p| *p != chosen)
        .map(|p| {
            let before =
                PROFILES.iter().position(|q| *q == p) < PROFILES.iter().position(|q| *q == chosen);
            if before {
                format!("`{p}` (not finished: its run is going on or was interrupted; resume it)")
            } else {
                format!("`{p}`")
            }
        })
        .collect();
    format!(
        "*Profile:* **`{chosen}`** (the report takes `medium`, else `full`, else `quick`; {}).\n",
        if others.is_empty() {
            "no other profile has results".to_string()
        } else {
            format!("results also exist for {}", others.join(", "))
        }
    )
}

/// A warning for an error experiment whose slope rows (`seed == "mean"`, with their
/// `replicates` count) hold fewer seeds than its config asks: the run was interrupted or
/// is still going, and its intervals are wider than the profile's.
pub fn partial_note(
    means: &[&std::collections::BTreeMap<String, String>],
    replicates: &serde_json::Value,
    profile: &str,
    experiment: &str,
) -> Option<String> {
    let want = replicates.as_u64()?;
    let have: Vec<u64> = means
        .iter()
        .filter_map(|r| r.get("replicates")?.parse().ok())
        .collect();
    let least = have.iter().copied().min()?;
    (least < want).then(|| {
        format!(
            "> **Partial run:** {}–{} of the profile's {want} replicate seeds so far (the \
             run is going on or was interrupted); intervals are correspondingly wider. \
             `scripts/experiments {profile} --only {experiment}` resumes it.\n\n",
            least,
            have.iter().copied().max().unwrap_or(least)
        )
    })
}

/// The stem of a figure an experiment binary wrote for `profile` (the binaries'
/// `figure_stem`: unsuffixed for `quick`/`tiny`).
pub fn fig_stem(experiment: &str, profile: &str, rest: &str) -> String {
    common::figure_stem(experiment, profile, rest)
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
        "*Provenance:* profile `{}`, commit `{}`, ptlab {}, {} ({}, {} cores, {:.0} GiB)",
        v["profile"].as_str().unwrap_or("?"),
        v["git_commit"].as_str().unwrap_or("?"),
        v["crate_version"].as_str().unwrap_or("?"),
        m["cpu_model"].as_str().unwrap_or("?"),
        m["vector_isa"]
            .as_str()
            .unwrap_or("vector ISA not recorded"),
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

/// The `simulate` section ([`simulate::section_parts`], which `tests/sim.rs` also
/// compiles alone) with the profile line every section carries.
fn simulate_section(results: &Path) -> Result<Option<Section>> {
    let dir = results.join("simulate");
    Ok(simulate::section_parts(results, &PROFILES)?.map(|p| {
        let (head, rest) = p.body.split_once('\n').unwrap_or((&p.body, ""));
        let body = format!("{head}\n\n{}{rest}", profile_note(&dir, &p.profile));
        Section::new(&p.profile, body, p.findings)
    }))
}

/// The question each section answers, for the summary (in [`SECTIONS`] order).
const QUESTIONS: &[(&str, &str)] = &[
    (
        "convergence",
        "How fast does each sampler's error against Mitsuba 3 fall with spp, and how much \
         lower is it than independent sampling's?",
    ),
    (
        "property_a",
        "Does feeding the kernel Sobol' dimensions that lack property A change the error?",
    ),
    (
        "scaling",
        "How close to linear does each scheduler scale with threads and ranks, and what \
         work-unit size is best?",
    ),
    (
        "interactive",
        "How long does a 1-spp frame take per scheduler, thread and rank count?",
    ),
    (
        "simulate",
        "Where does each scheduler stop scaling on 1…1024 cluster nodes, and does the \
         simulator reproduce CyclesPhi's published tables?",
    ),
    (
        "peers",
        "How fast is ptlab against Mitsuba 3 (and Cycles) on the same scenes?",
    ),
    (
        "rays",
        "How fast is each BVH backend on the kernel's own rays, and how much of a render is \
         traversal?",
    ),
];

fn main() -> Result<()> {
    let args = Args::parse();
    let results = args.out.join("results");
    let mut body = String::new();
    let mut missing = Vec::new();
    let mut profiles = BTreeSet::new();
    // (section, profile reported, findings)
    let mut index: Vec<(&str, String, Vec<String>)> = Vec::new();
    for (name, f) in SECTIONS {
        match f(&results).with_context(|| format!("report section `{name}`"))? {
            Some(sec) => {
                let p = sec.profile.clone();
                profiles.insert(p.clone());
                let _ = writeln!(body, "<a id=\"{name}\"></a>\n");
                body.push_str(&sec.body);
                body.push('\n');
                index.push((name, p, sec.findings));
            }
            None => missing.push(*name),
        }
    }
    let mut doc = String::from("# ptlab experiment report\n\n");
    let _ = writeln!(
        doc,
        "Generated by `cargo run --release --bin report` from the CSV and JSON files under \
         `results/` (run every experiment and this with `scripts/experiments \
         quick|medium|full`; profiles: `docs/experiments.md`). Do not edit by hand.\n"
    );
    // The one-page summary: question → answer → section and figures.
    let _ = writeln!(doc, "## Summary\n");
    let _ = writeln!(
        doc,
        "What the test bed asks, and what the committed results answer. Each section reports \
         its most research-grade profile with results (`medium`, else `full`, else `quick`); \
         the profile is named per question. Differences are stated with 95 % intervals over \
         replicates (error metrics) or min–max over repeats (timings), and called *within \
         the noise* when the interval contains no difference.\n"
    );
    for (name, p, findings) in &index {
        let q = QUESTIONS
            .iter()
            .find(|(n, _)| n == name)
            .map_or("", |(_, q)| *q);
        let _ = writeln!(
            doc,
            "**[{}](#{name})** (profile `{p}`{}) — {q}\n",
            name.replace('_', "-"),
            if p == "quick" || p == "tiny" {
                ": CI-sized, indicative only"
            } else {
                ""
            }
        );
        for f in findings {
            let _ = writeln!(doc, "* {f}");
        }
        if findings.is_empty() {
            let _ = writeln!(doc, "* (no finding stated; see the section)");
        }
        doc.push('\n');
    }
    if !missing.is_empty() {
        let _ = writeln!(doc, "Not run (no results): {}.\n", missing.join(", "));
    }
    let profiles: Vec<String> = profiles.into_iter().collect();
    if profiles.iter().any(|p| p == "quick" || p == "tiny") {
        let _ = writeln!(
            doc,
            "> Sections from the `quick` (or test-sized `tiny`) profile are CI-sized (few replicates, 64² images, \
             tens of milliseconds per timing) and indicative only; their timings come from a \
             shared 2-core machine. `scripts/experiments medium` gives the research-grade \
             numbers.\n"
        );
    }
    let _ = writeln!(
        doc,
        "| section | profile reported | profiles with results |\n|---|---|---|"
    );
    for (name, p, _) in &index {
        let _ = writeln!(
            doc,
            "| [{name}](#{name}) | `{p}` | {} |",
            available_profiles(&results.join(name))
                .iter()
                .map(|p| format!("`{p}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    doc.push('\n');
    for p in &profiles {
        let t = results.join(format!("{p}_timings.csv"));
        if t.is_file() {
            let _ = writeln!(
                doc,
                "Running times of `scripts/experiments {p}` (2 cores shared with other jobs; \
                 load averages 1/5/15 min; an experiment run in several invocations — resumed, \
                 or run alone — has its invocations summed):\n\n{}",
                timings_table(&t)?
            );
        }
    }
    doc.push_str(&body);
    let path = args.out.join("REPORT.md");
    common::write_text(&path, &doc)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// `<profile>_timings.csv` as a table: per experiment the summed seconds of its
/// invocations (`scripts/experiments` appends one row per invocation), their count and
/// the load average at the first one's start.
fn timings_table(path: &Path) -> Result<String> {
    let mut order: Vec<String> = Vec::new();
    let mut agg: std::collections::BTreeMap<String, (f64, usize, String)> = Default::default();
    for r in common::read_rows(path)? {
        let e = r["experiment"].clone();
        if e == "total" {
            continue;
        }
        let secs: f64 = r["seconds"].parse().unwrap_or(f64::NAN);
        let entry = agg.entry(e.clone()).or_insert_with(|| {
            order.push(e.clone());
            (0.0, 0, r["loadavg_at_start"].clone())
        });
        entry.0 += secs;
        entry.1 += 1;
    }
    let mut rows: Vec<Vec<String>> = order
        .iter()
        .map(|e| {
            let (secs, n, load) = &agg[e];
            vec![e.clone(), format!("{secs:.0}"), n.to_string(), load.clone()]
        })
        .collect();
    let total: f64 = agg.values().map(|v| v.0).sum();
    rows.push(vec![
        "**total**".into(),
        format!("{total:.0}"),
        String::new(),
        String::new(),
    ]);
    Ok(table(
        &[
            "experiment",
            "seconds",
            "invocations",
            "load average at start",
        ],
        &rows,
    ))
}
