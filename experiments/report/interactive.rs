//! Report section of the `interactive` experiment: frame-latency distributions per
//! scheduler, thread count and MPI rank count.

use crate::common::read_rows;
use crate::stats::median_ci;
use crate::{
    Section, field, fig_stem, figure, json_list, num, pick_profile, profile_note, provenance,
    provenance_line, table,
};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

pub fn section(results: &Path) -> Result<Option<Section>> {
    let dir = results.join("interactive");
    let Some(profile) = pick_profile(&dir, "_summary.csv") else {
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
    s.push_str(&profile_note(&dir, &profile));
    s.push('\n');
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
    // The headline: the best 1-worker median against the best median of any run, each
    // with the order-statistic 95 % interval of the median over its frames.
    let raw_path = dir.join(format!("{profile}.csv"));
    let raw = if raw_path.is_file() {
        read_rows(&raw_path)?
    } else {
        Vec::new()
    };
    let median_of = |r: &std::collections::BTreeMap<String, String>| {
        let lat: Vec<f64> = raw
            .iter()
            .filter(|x| {
                ["scene", "backend", "scheduler", "ranks", "threads"]
                    .iter()
                    .all(|k| x.get(*k) == r.get(*k))
            })
            .filter_map(|x| field(x, "latency_s").map(|v| v * 1e3))
            .collect();
        median_ci(&lat)
    };
    let mut findings = Vec::new();
    let mut scenes: Vec<String> = rows.iter().map(|r| r["scene"].clone()).collect();
    scenes.dedup();
    for scene in &scenes {
        let p50 = |r: &&std::collections::BTreeMap<String, String>| field(r, "p50_ms");
        let of_scene = || rows.iter().filter(|r| &r["scene"] == scene);
        let one = of_scene()
            .filter(|r| r["ranks"] == "1" && r["threads"] == "1")
            .filter_map(|r| p50(&r).map(|v| (v, r)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let best = of_scene()
            .filter_map(|r| p50(&r).map(|v| (v, r)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let (Some((a, ra)), Some((b, rb))) = (one, best) {
            let (ia, ib) = (median_of(ra), median_of(rb));
            let show = |v: f64, i: Option<crate::stats::Interval>| {
                i.map_or(num(Some(v), 3), |i| i.show(3))
            };
            // Runs whose median interval overlaps the best one's are not separated from it.
            let tied = ib.map_or(0, |ib| {
                of_scene()
                    .filter(|r| !std::ptr::eq(*r, rb))
                    .filter_map(median_of)
                    .filter(|i| i.overlaps(&ib))
                    .count()
            });
            let separated = match (ia, ib) {
                (Some(x), Some(y)) if !x.overlaps(&y) => "separated",
                (Some(_), Some(_)) => "**within the noise**",
                _ => "no interval",
            };
            let line = format!(
                "`{scene}`: best median frame latency with 1 worker {} ms (`{}`) → best of \
                 all runs {} ms (`{}`, {} rank(s) × {} thread(s)), {}× lower ({separated}; \
                 medians with their 95 % order-statistic intervals over frames); {tied} other \
                 runs' intervals overlap the best one's",
                show(a, ia),
                ra["scheduler"],
                show(b, ib),
                rb["scheduler"],
                rb["ranks"],
                rb["threads"],
                num(Some(a / b), 3)
            );
            let _ = writeln!(s, "{line}.\n");
            let fig = fig_stem("interactive", &profile, &format!("{scene}_cdf"));
            findings.push(format!("{line} ([figure](figures/{fig}.png))."));
        }
    }
    for scene in c["scenes"].as_array().into_iter().flatten() {
        let scene = scene.as_str().unwrap_or("");
        for (stem, cap) in [
            (
                fig_stem("interactive", &profile, &format!("{scene}_cdf")),
                format!("{scene}: latency CDF"),
            ),
            (
                fig_stem("interactive", &profile, &format!("{scene}_p50")),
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
    Ok(Some(Section::new(&profile, s, findings)))
}
