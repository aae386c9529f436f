//! Report section of the `interactive` experiment: frame-latency distributions per
//! scheduler, thread count and MPI rank count.

use crate::common::read_rows;
use crate::{field, figure, json_list, num, pick_profile, provenance, provenance_line, table};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

pub fn section(results: &Path) -> Result<Option<String>> {
    let dir = results.join("interactive");
    let Some(profile) = pick_profile(&dir) else {
        return Ok(None);
    };
    let summary_path = dir.join(format!("{profile}_summary.csv"));
    if !summary_path.is_file() {
        return Ok(None);
    }
    let prov = provenance(&dir, &profile)?;
    let rows = read_rows(&summary_path)?;
    let c = &prov["config"];
    let mut s = String::from("## Interactive: frame latency per scheduler and rank count\n\n");
    let _ = writeln!(
        s,
        "**Question.** In interactive mode every frame adds one sample per pixel; how long \
         does a frame take, and how is that latency distributed, per scheduler, thread count \
         and MPI rank count? (The CyclesPhi slides' 750 ms → 14 ms per frame, at this \
         machine's scale.)\n"
    );
    let _ = writeln!(
        s,
        "**Configuration.** Scenes {} at {}²; {} recorded 1-spp frames per run after {} \
         warm-up frames; threads {}; MPI `mpi-static-rows` ({}). Latency = wall time of a \
         frame (MPI: rank 0's, Gatherv included); nearest-rank percentiles.\n",
        json_list(&c["scenes"]),
        c["res"],
        c["frames"],
        c["warmup_frames"],
        json_list(&c["threads"]),
        prov["mpi"].as_str().unwrap_or("?"),
    );
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r["scene"].clone(),
                format!("`{}`", r["scheduler"]),
                r["ranks"].clone(),
                r["threads"].clone(),
                num(field(r, "mean_ms"), 3),
                num(field(r, "p50_ms"), 3),
                num(field(r, "p90_ms"), 3),
                num(field(r, "p99_ms"), 3),
                num(field(r, "max_ms"), 3),
            ]
        })
        .collect();
    s.push_str(&table(
        &[
            "scene",
            "scheduler",
            "ranks",
            "threads",
            "mean ms",
            "p50 ms",
            "p90 ms",
            "p99 ms",
            "max ms",
        ],
        &body,
    ));
    s.push('\n');
    // The headline: the best 1-worker median against the best median of any run.
    let p50 = |r: &&std::collections::BTreeMap<String, String>| field(r, "p50_ms");
    let one = rows
        .iter()
        .filter(|r| r["ranks"] == "1" && r["threads"] == "1")
        .filter_map(|r| p50(&r).map(|v| (v, r)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let best = rows
        .iter()
        .filter_map(|r| p50(&r).map(|v| (v, r)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let (Some((a, ra)), Some((b, rb))) = (one, best) {
        let _ = writeln!(
            s,
            "Best median frame latency with 1 worker {} ms (`{}`) → best of all runs {} ms \
             (`{}`, {} rank(s) × {} thread(s)): {}× lower.\n",
            num(Some(a), 3),
            ra["scheduler"],
            num(Some(b), 3),
            rb["scheduler"],
            rb["ranks"],
            rb["threads"],
            num(Some(a / b), 3)
        );
    }
    for scene in c["scenes"].as_array().into_iter().flatten() {
        let scene = scene.as_str().unwrap_or("");
        for (stem, cap) in [
            (
                format!("interactive_{scene}_cdf"),
                format!("{scene}: latency CDF"),
            ),
            (
                format!("interactive_{scene}_p50"),
                format!("{scene}: median latency vs workers"),
            ),
        ] {
            if let Some(f) = figure(results, &stem, &cap) {
                s.push_str(&f);
                s.push('\n');
            }
        }
    }
    let _ = writeln!(s, "{}\n", provenance_line(&prov));
    Ok(Some(s))
}
