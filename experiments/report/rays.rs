//! Report section of the `rays` experiment (issues #9, #15): every backend's raw traversal
//! of the same captured rays, its speedup over obvhs' CWBVH (≥ 2.5 target for `wide`), and
//! in-render ray throughput against it (≥ 0.70 target). Reads
//! `results/rays/<profile>_summary.csv` and `<profile>.csv`.

use crate::common::read_rows;
use crate::stats::Interval;
use crate::{Section, pick_profile, profile_note, provenance, provenance_line};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

fn mrays(v: &str) -> String {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .map_or("–".into(), |x| format!("{:.2}", x / 1e6))
}

fn ratio(v: &str) -> String {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .map_or("–".into(), |x| format!("{x:.3}"))
}

/// A min–max range against a target: met in every run, in none, or the target inside.
fn against(i: &Interval, target: f64) -> &'static str {
    if i.lo >= target {
        "met in every run"
    } else if i.hi < target {
        "missed in every run"
    } else {
        "the target lies inside the range (within the noise)"
    }
}

pub fn section(results: &Path) -> Result<Option<Section>> {
    let dir = results.join("rays");
    let Some(profile) = pick_profile(&dir, "_summary.csv") else {
        return Ok(None);
    };
    let summary_path = dir.join(format!("{profile}_summary.csv"));
    if !summary_path.is_file() {
        return Ok(None);
    }
    let prov = provenance(&dir, &profile)?;
    let c = &prov["config"];
    let mut s = String::from("## Rays: in-render vs raw traversal throughput\n\n");
    s.push_str(&profile_note(&dir, &profile));
    s.push('\n');
    writeln!(
        s,
        "**Question.** How fast does each acceleration backend trace the rays the renderer \
         actually traces (issue #15's target: `wide` raw ≥ {} × cwbvh raw), and how close \
         does the renderer come to that raw rate (issue #9's target: in-render ≥ {} × raw)?\n",
        c["speedup_target"], c["target"]
    )?;
    writeln!(
        s,
        "**Method.** One thread, {res}×{res} px, {spp} spp, `max_depth` {md}, independent \
         sampler. A capture render with the first backend records every ray the kernel traces \
         (closest-hit and shadow, in order); then, {runs} times, each backend in turn \
         renders the same job with the normal kernel (image and ray counts checked \
         bit-identical run to run) and alone traces the recorded rays (`Accel::closest_raw` \
         / `occluded_raw`; outcomes checked against the capture: exactly for the capturing \
         backend, up to 10⁻⁴ edge cases for the others). Rates are rays per CPU-second \
         (getrusage); ratios are formed within each run. In-render ÷ raw is about the share \
         of render time spent in traversal: the rest is hit-point reconstruction, BSDF and \
         emitter evaluation, sampling and film accumulation. `simd` is the node-test path \
         `wide` ran; the CPU is in the provenance line.\n",
        res = c["res"],
        spp = c["spp"],
        md = c["max_depth"],
        runs = c["runs"],
    )?;
    writeln!(
        s,
        "| scene | backend | triangles | simd | in-render M rays/CPU-s | raw M rays/CPU-s | raw ÷ cwbvh min | median | max | in-render ÷ raw min | median | max | target | met |"
    )?;
    writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    let summary = read_rows(&summary_path)?;
    let mut findings = Vec::new();
    let iv = |r: &std::collections::BTreeMap<String, String>, k: &str| -> Option<Interval> {
        let g = |x: &str| r[&format!("{k}_{x}")].parse::<f64>().ok();
        Some(Interval {
            value: g("median")?,
            lo: g("min")?,
            hi: g("max")?,
        })
    };
    for r in &summary {
        let target = |k: &str| r[k].parse::<f64>().ok();
        if r["backend"] == "wide"
            && let (Some(i), Some(t)) = (iv(r, "raw_speedup"), target("speedup_target"))
        {
            findings.push(format!(
                "`{}` ({} triangles): `wide` raw ÷ `cwbvh` raw {} (median [min–max] over \
                     runs): {} ({t}×){}.",
                r["scene"],
                r["triangles"],
                i.show(3),
                against(&i, t),
                if i.lo > 1.0 {
                    "; faster than cwbvh in every run"
                } else {
                    ""
                }
            ));
        }
        if let (Some(i), Some(t)) = (iv(r, "ratio"), target("target"))
            && r["backend"] == "wide"
        {
            findings.push(format!(
                "`{}`: in-render ÷ raw with `wide` {}: {} ({t}).",
                r["scene"],
                i.show(3),
                against(&i, t)
            ));
        }
    }
    for r in summary {
        writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r["scene"],
            r["backend"],
            r["triangles"],
            r["simd"],
            mrays(&r["in_render_rays_per_cpu_s"]),
            mrays(&r["raw_rays_per_cpu_s"]),
            ratio(&r["raw_speedup_min"]),
            ratio(&r["raw_speedup_median"]),
            ratio(&r["raw_speedup_max"]),
            ratio(&r["ratio_min"]),
            ratio(&r["ratio_median"]),
            ratio(&r["ratio_max"]),
            ratio(&r["target"]),
            r["meets_target"],
        )?;
    }
    let runs = dir.join(format!("{profile}.csv"));
    if runs.is_file() {
        let rows = read_rows(&runs)?;
        writeln!(
            s,
            "\nRaw rates by kind (median run, M rays/CPU-s) and the rays traced per scene:\n"
        )?;
        writeln!(
            s,
            "| scene | backend | closest-hit rays | shadow rays | raw closest-hit | raw shadow | raw mismatches |"
        )?;
        writeln!(s, "|---|---|---|---|---|---|---|")?;
        let mut seen = Vec::new();
        for r in rows.iter().filter(|r| r["status"] == "ok") {
            let key = (r["scene"].clone(), r["backend"].clone());
            if seen.contains(&key) {
                continue;
            }
            seen.push(key);
            let mut of: Vec<&_> = rows
                .iter()
                .filter(|x| x["scene"] == r["scene"] && x["backend"] == r["backend"])
                .collect();
            of.sort_by(|a, b| {
                let k = |x: &&std::collections::BTreeMap<String, String>| {
                    x["ratio_cpu"].parse::<f64>().unwrap_or(f64::NAN)
                };
                k(a).total_cmp(&k(b))
            });
            let m = of[of.len() / 2];
            writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                m["scene"],
                m["backend"],
                m["closest_rays"],
                m["shadow_rays"],
                mrays(&m["raw_closest_per_cpu_s"]),
                mrays(&m["raw_shadow_per_cpu_s"]),
                m["raw_mismatches"],
            )?;
        }
        for r in rows.iter().filter(|r| r["status"] == "skipped") {
            writeln!(s, "\n*{} skipped:* {}", r["scene"], r["reason"])?;
        }
    }
    writeln!(s, "\n{}", provenance_line(&prov))?;
    Ok(Some(Section::new(&profile, s, findings)))
}
