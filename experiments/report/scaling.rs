//! Report section of the `scaling` experiment: strong-scaling slopes and parallel
//! efficiencies of every scheduler (threads, and MPI ranks × threads), with the speedup,
//! unit-size and Gantt figures.

use crate::common::read_rows;
use crate::stats::Interval;
use crate::{
    Section, field, figure, json_list, num, pick_profile, profile_note, provenance,
    provenance_line, table,
};
use anyhow::Result;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

type Row = BTreeMap<String, String>;

pub fn section(results: &Path) -> Result<Option<Section>> {
    let dir = results.join("scaling");
    let Some(profile) = pick_profile(&dir, "_summary.csv") else {
        return Ok(None);
    };
    let summary_path = dir.join(format!("{profile}_summary.csv"));
    let slopes_path = dir.join(format!("{profile}_slopes.csv"));
    if !summary_path.is_file() || !slopes_path.is_file() {
        return Ok(None);
    }
    let prov = provenance(&dir, &profile)?;
    let summary = read_rows(&summary_path)?;
    let slopes = read_rows(&slopes_path)?;
    let c = &prov["config"];
    let machine_cores = prov["machine"]["cores"].as_u64().unwrap_or(2);
    // The most threads measured without oversubscription: the efficiency columns' p.
    let cores = c["threads"]
        .as_array()
        .and_then(|a| {
            a.iter()
                .filter_map(|v| v.as_u64())
                .filter(|&t| t <= machine_cores)
                .max()
        })
        .unwrap_or(1);
    let mut s = String::from("## Scaling: schedulers × threads × work-unit sizes\n\n");
    s.push_str(&profile_note(&dir, &profile));
    s.push('\n');
    // Per-repeat times (the summary holds the best of them): the efficiency's min–max
    // range over repeats, T(1) and T(p) each taken at their extremes.
    let raw_path = dir.join(format!("{profile}.csv"));
    let raw = if raw_path.is_file() {
        read_rows(&raw_path)?
    } else {
        Vec::new()
    };
    let times = |scene: &str, mode: &str, sched: &str, threads: u64| -> Vec<f64> {
        raw.iter()
            .filter(|r| {
                r["scene"] == scene
                    && r["mode"] == mode
                    && r["backend"] == "threads"
                    && r["scheduler"] == sched
                    && r["threads"] == threads.to_string()
            })
            .filter_map(|r| field(r, "time_s"))
            .collect()
    };
    let e_range = |scene: &str, mode: &str, sched: &str, p: u64, best: f64| -> Option<Interval> {
        let t1 = times(scene, mode, sched, 1);
        let tp = times(scene, mode, sched, p);
        if t1.is_empty() || tp.is_empty() {
            return None;
        }
        let mn = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let mx = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Interval {
            value: best,
            lo: mn(&t1) / (p as f64 * mx(&tp)),
            hi: mx(&t1) / (p as f64 * mn(&tp)),
        })
    };
    let mut findings = Vec::new();
    let _ = writeln!(
        s,
        "**Question.** How close to linear does each scheduler scale with workers (threads, \
         and MPI ranks × threads), offline (many spp) and interactive (1 spp per frame), and \
         how does the work-unit size trade load balance against per-unit overhead?\n"
    );
    let _ = writeln!(
        s,
        "**Configuration.** Scenes {} at {}²; threads {} ({machine_cores} cores: larger counts are \
         oversubscribed, E ≤ {machine_cores}/p); offline = {} spp in one call, interactive = median \
         latency of {} 1-spp frames; best of {} repeats; independent sampler. Speedup \
         S(p) = T(1)/T(p) of the same configuration, efficiency E = S/p, slope = least-squares \
         slope of log T on log p over p ≤ {machine_cores} (ideal −1). MPI: {}.\n",
        json_list(&c["scenes"]),
        c["res"],
        json_list(&c["threads"]),
        c["offline_spp"],
        c["interactive_frames"],
        c["repeats"],
        prov["mpi"].as_str().unwrap_or("?"),
    );
    let slope_of = |scene: &str, mode: &str, backend: &str, sched: &str, tpr: &str| {
        slopes.iter().find(|r| {
            r["scene"] == scene
                && r["mode"] == mode
                && r["backend"] == backend
                && r["scheduler"] == sched
                && r["threads_per_rank"] == tpr
        })
    };
    let find = |scene: &str, mode: &str, sched: &str, threads: u64| -> Option<&Row> {
        summary.iter().find(|r| {
            r["scene"] == scene
                && r["mode"] == mode
                && r["backend"] == "threads"
                && r["scheduler"] == sched
                && r["threads"] == threads.to_string()
        })
    };
    let mut scenes: Vec<String> = summary.iter().map(|r| r["scene"].clone()).collect();
    scenes.dedup();
    let max_t = c["threads"]
        .as_array()
        .and_then(|a| a.iter().filter_map(|v| v.as_u64()).max())
        .unwrap_or(cores);
    for scene in &scenes {
        let mut scheds: Vec<String> = Vec::new();
        for r in summary
            .iter()
            .filter(|r| &r["scene"] == scene && r["backend"] == "threads")
        {
            if !scheds.contains(&r["scheduler"]) {
                scheds.push(r["scheduler"].clone());
            }
        }
        let _ = writeln!(s, "### `{scene}` (threads)\n");
        let mut ranges: Vec<(String, Option<Interval>, Option<Interval>)> = Vec::new();
        let body: Vec<Vec<String>> = scheds
            .iter()
            .map(|sched| {
                let off = find(scene, "offline", sched, cores);
                let int = find(scene, "interactive", sched, cores);
                let over = find(scene, "offline", sched, max_t);
                let eo = off
                    .and_then(|r| field(r, "efficiency"))
                    .and_then(|e| e_range(scene, "offline", sched, cores, e));
                let ei = int
                    .and_then(|r| field(r, "efficiency"))
                    .and_then(|e| e_range(scene, "interactive", sched, cores, e));
                ranges.push((sched.clone(), eo, ei));
                vec![
                    format!("`{sched}`"),
                    num(off.and_then(|r| field(r, "unit_pixels")), 3),
                    num(off.and_then(|r| field(r, "time_s")).map(|t| t * 1e3), 3),
                    num(
                        slope_of(scene, "offline", "threads", sched, "")
                            .and_then(|r| field(r, "strong_scaling_slope")),
                        3,
                    ),
                    eo.map_or_else(
                        || num(off.and_then(|r| field(r, "efficiency")), 3),
                        |i| i.show(3),
                    ),
                    num(off.and_then(|r| field(r, "imbalance")), 3),
                    num(
                        off.and_then(|r| field(r, "overhead_fraction"))
                            .map(|f| 100.0 * f),
                        2,
                    ),
                    num(over.and_then(|r| field(r, "efficiency")), 3),
                    num(int.and_then(|r| field(r, "time_s")).map(|t| t * 1e3), 3),
                    ei.map_or_else(
                        || num(int.and_then(|r| field(r, "efficiency")), 3),
                        |i| i.show(3),
                    ),
                ]
            })
            .collect();
        for (k, mode) in [(1usize, "offline"), (2, "interactive")] {
            let pick = |r: &(String, Option<Interval>, Option<Interval>)| {
                if k == 1 { r.1 } else { r.2 }
            };
            let with: Vec<(&String, Interval)> = ranges
                .iter()
                .filter_map(|r| pick(r).map(|i| (&r.0, i)))
                .collect();
            let best = with.iter().max_by(|a, b| a.1.value.total_cmp(&b.1.value));
            let worst = with.iter().min_by(|a, b| a.1.value.total_cmp(&b.1.value));
            if let (Some((b, bi)), Some((w, wi))) = (best, worst) {
                let tied = with
                    .iter()
                    .filter(|(n, i)| n != b && i.overlaps(bi))
                    .count();
                let fig = crate::fig_stem("scaling", &profile, &format!("speedup_{scene}_{mode}"));
                findings.push(format!(
                    "`{scene}` {mode}, {cores} threads: highest efficiency `{b}` {} \
                     (best of {} repeats [min–max]); {} of the other {} variants overlap that \
                     range (not separated from it); lowest `{w}` {}{} \
                     ([figure](figures/{fig}.png)).",
                    bi.show(3),
                    c["repeats"],
                    tied,
                    with.len() - 1,
                    wi.show(3),
                    if wi.overlaps(bi) {
                        " — within the noise of the highest"
                    } else {
                        " — separated from the highest"
                    },
                ));
            }
        }
        s.push_str(&table(
            &[
                "scheduler",
                "px/unit",
                &format!("offline T({cores}) ms"),
                "offline slope",
                &format!("offline E({cores}) [min–max]"),
                &format!("imbalance ({cores}t)"),
                &format!("overhead % ({cores}t)"),
                &format!("offline E({max_t})"),
                &format!("interactive T({cores}) ms"),
                &format!("interactive E({cores}) [min–max]"),
            ],
            &body,
        ));
        s.push('\n');
        for mode in ["offline", "interactive"] {
            for (stem, cap) in [
                (
                    crate::fig_stem("scaling", &profile, &format!("speedup_{scene}_{mode}")),
                    format!("{scene} {mode}: speedup vs threads"),
                ),
                (
                    crate::fig_stem("scaling", &profile, &format!("unit_{scene}_{mode}")),
                    format!("{scene} {mode}: efficiency vs unit size"),
                ),
            ] {
                if let Some(f) = figure(results, &stem, &cap) {
                    s.push_str(&f);
                    s.push('\n');
                }
            }
        }
    }
    let mpi: Vec<&Row> = summary.iter().filter(|r| r["backend"] == "mpi").collect();
    if !mpi.is_empty() {
        let _ = writeln!(
            s,
            "### MPI (ranks × threads per rank)\n\nWorkers = ranks × threads; speedup against \
             the same scheduler at 1 rank × 1 thread. Master–worker without `--master-renders` \
             keeps rank 0 for coordination when ranks > 1 (CyclesPhi's layout), and ranks \
             beyond {machine_cores} are oversubscribed, so E falls by construction here. \
             `rounds` in results measured before issue #14 is today's `blocking-rounds` \
             (rounds that wait for every job), not CyclesPhi's protocol (`cyclesphi`).\n"
        );
        let body: Vec<Vec<String>> = mpi
            .iter()
            .map(|r| {
                vec![
                    r["scene"].clone(),
                    r["mode"].clone(),
                    format!("`{}`", r["scheduler"]),
                    r["ranks"].clone(),
                    r["threads"].clone(),
                    num(field(r, "time_s").map(|t| t * 1e3), 3),
                    num(field(r, "speedup"), 3),
                    num(field(r, "efficiency"), 3),
                ]
            })
            .collect();
        s.push_str(&table(
            &[
                "scene",
                "mode",
                "scheduler",
                "ranks",
                "thr/rank",
                "T ms",
                "speedup",
                "E",
            ],
            &body,
        ));
        s.push('\n');
        for scene in c["mpi"]["scenes"].as_array().into_iter().flatten() {
            let scene = scene.as_str().unwrap_or("");
            if let Some(f) = figure(
                results,
                &crate::fig_stem("scaling", &profile, &format!("mpi_{scene}")),
                &format!("{scene}: MPI speedup"),
            ) {
                s.push_str(&f);
                s.push('\n');
            }
        }
    }
    let figs = results.parent().map(|o| o.join("figures"));
    // This profile's Gantt charts: `scaling_gantt_<policy>` (quick) or
    // `scaling_<profile>_gantt_<policy>`.
    let gantt_prefix = crate::fig_stem("scaling", &profile, "gantt_");
    let mut gantts: Vec<String> = figs
        .and_then(|d| std::fs::read_dir(d).ok())
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| n.starts_with(&gantt_prefix) && n.ends_with(".png"))
        .map(|n| n.trim_end_matches(".png").to_string())
        .collect();
    gantts.sort();
    if !gantts.is_empty() {
        let _ = writeln!(
            s,
            "### Gantt charts (first scene, offline, {} threads, from the `--stats` traces)\n",
            c["gantt_threads"]
        );
        for g in gantts {
            let cap = g.trim_start_matches(&gantt_prefix).to_string();
            if let Some(f) = figure(results, &g, &cap) {
                s.push_str(&f);
                s.push('\n');
            }
        }
    }
    let _ = writeln!(s, "{}\n", provenance_line(&prov));
    Ok(Some(Section::new(&profile, s, findings)))
}
