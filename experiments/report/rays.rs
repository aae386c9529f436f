//! Report section of the `rays` experiment (issues #9, #15): every backend's raw traversal
//! of the same captured rays, its speedup over obvhs' CWBVH (≥ 2.5 target for `wide`), and
//! in-render ray throughput against it (≥ 0.70 target). Reads
//! `results/rays/<profile>_summary.csv` and `<profile>.csv`, and, for the same ratio of
//! Mitsuba 3's kernel, the peers experiment's `results/peers/<profile>_ratios.csv`.

use crate::common::{min_med_max, read_rows};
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

type Row = std::collections::BTreeMap<String, String>;

fn field(r: &Row, k: &str) -> Option<f64> {
    r.get(k)?.parse::<f64>().ok().filter(|x| x.is_finite())
}

/// The interval a results row gives as `<k>_median`, `<k>_min` and `<k>_max`.
fn interval(r: &Row, k: &str) -> Option<Interval> {
    let g = |x: &str| r.get(&format!("{k}_{x}"))?.parse::<f64>().ok();
    Some(Interval {
        value: g("median")?,
        lo: g("min")?,
        hi: g("max")?,
    })
}

/// Min, median and max of the finite values of `v` ([`min_med_max`]); `None` if there are
/// none.
fn spread(v: Vec<f64>) -> Option<Interval> {
    let (lo, value, hi) = min_med_max(v);
    value.is_finite().then_some(Interval { value, lo, hi })
}

/// The in-render ÷ raw ratio asked of the reference: Mitsuba 3 `llvm_ad_rgb` traces with
/// Embree, so its ratio is its in-render rays per CPU-second over Embree's raw rate. Mitsuba
/// counts no rays, but it runs the same estimator (`path.cpp`: same termination, so the
/// same closest-hit rays per sample in expectation) and traces a shadow ray for every
/// emitter sample of nonzero pdf, also where the BSDF's value is zero
/// (`Scene::sample_emitter_direction` tests visibility first), which ptlab skips
/// (`skipped_shadow_rays`). So its in-render rate is ptlab-with-Embree's, times the rays it
/// traces per ray of ptlab's, times the peers experiment's `llvm_ad_rgb ÷ ptlab-embree`
/// samples per CPU-second. The interval combines the two experiments' min–max (an estimate
/// across two experiments: the peers runs use its thread count, the rays runs one thread).
/// Beside it, ptlab's own in-render rate (`wide`) over Embree's raw rate, within each rays
/// run. `None` without a peers profile that ran `ptlab-embree` and `llvm_ad_rgb`.
fn mitsuba_estimate(
    results: &Path,
    runs: &[Row],
    rays_commit: &str,
) -> Result<Option<(String, Vec<String>)>> {
    let dir = results.join("peers");
    let mut found = None;
    for p in crate::PROFILES {
        let path = dir.join(format!("{p}_ratios.csv"));
        if !path.is_file() {
            continue;
        }
        let rows = read_rows(&path)?;
        if rows.iter().any(|r| {
            r["ours"] == "ptlab-embree"
                && r["peer"] == "mitsuba-llvm_ad_rgb"
                && r["metric"] == "samples_per_cpu_s"
        }) {
            found = Some((p, rows));
            break;
        }
    }
    let Some((peers_profile, peers)) = found else {
        return Ok(None);
    };
    let peers_prov = provenance(&dir, peers_profile).unwrap_or(serde_json::Value::Null);
    let peers_commit = peers_prov["git_commit"].as_str().unwrap_or("?");
    let threads = &peers_prov["config"]["threads"];
    let mut s = String::new();
    let mut findings = Vec::new();
    writeln!(
        s,
        "\n**The same ratio for Mitsuba 3's kernel (estimated).** `llvm_ad_rgb` traces with \
         Embree, so its in-render ÷ raw is its in-render rays per CPU-second over Embree's raw \
         rate. Mitsuba counts no rays, but it runs the same estimator (same termination, so \
         the same closest-hit rays per sample in expectation), and it traces a shadow ray for \
         every emitter sample of nonzero pdf, also where the BSDF's value is zero \
         (`Scene::sample_emitter_direction` tests visibility before `path.cpp` evaluates the \
         BSDF), which ptlab skips and counts (`skipped_shadow_rays`). So its in-render rate is \
         ptlab-with-Embree's (this experiment) times Mitsuba's rays per ray of ptlab's (`rays \
         factor`: closest + shadow + skipped over closest + shadow) times `llvm_ad_rgb` ÷ \
         `ptlab-embree` samples per CPU-second (the peers experiment, profile \
         `{peers_profile}`, {threads} threads, commit `{peers_commit}`{same}). Ranges combine \
         both experiments' min–max. The last column is ptlab's in-render rate with `wide` \
         over Embree's raw rate, within each run here.\n",
        same = if peers_commit == rays_commit {
            ", the tree of the rays runs"
        } else {
            "; **not** the tree of the rays runs"
        },
    )?;
    writeln!(
        s,
        "| scene | ptlab-embree in-render ÷ embree raw | rays factor | ptlab-embree ÷ llvm_ad_rgb (samples/CPU-s) | llvm_ad_rgb in-render ÷ embree raw (est.) | ptlab (`wide`) in-render ÷ embree raw |"
    )?;
    writeln!(s, "|---|---|---|---|---|---|")?;
    let mut scenes: Vec<&str> = Vec::new();
    for r in runs.iter().filter(|r| r["status"] == "ok") {
        if !scenes.contains(&r["scene"].as_str()) {
            scenes.push(&r["scene"]);
        }
    }
    for scene in scenes {
        let of = |backend: &str, f: &dyn Fn(&Row) -> Option<f64>| {
            spread(
                runs.iter()
                    .filter(|r| {
                        r["status"] == "ok" && r["scene"] == scene && r["backend"] == backend
                    })
                    .filter_map(f)
                    .collect(),
            )
        };
        let embree = of("embree", &|r| field(r, "ratio_cpu"));
        let wide_vs_embree = of("wide", &|r| {
            Some(field(r, "ratio_cpu")? * field(r, "raw_vs_embree")?)
        });
        let q = peers
            .iter()
            .find(|r| {
                r["scene"] == scene
                    && r["ours"] == "ptlab-embree"
                    && r["peer"] == "mitsuba-llvm_ad_rgb"
                    && r["metric"] == "samples_per_cpu_s"
            })
            .and_then(|r| interval(r, "ratio"));
        let (Some(e), Some(q)) = (embree, q) else {
            continue;
        };
        // The capture's counts, the same in every row of the scene; `None` for results
        // written before the column existed.
        let factor = runs
            .iter()
            .find(|r| r["status"] == "ok" && r["scene"] == scene)
            .and_then(|r| {
                let traced = field(r, "closest_rays")? + field(r, "shadow_rays")?;
                Some((traced + field(r, "skipped_shadow_rays")?) / traced)
            });
        let k = factor.unwrap_or(1.0);
        let m = Interval {
            value: e.value * k / q.value,
            lo: e.lo * k / q.hi,
            hi: e.hi * k / q.lo,
        };
        let w = wide_vs_embree.map_or("–".into(), |w| w.show(3));
        writeln!(
            s,
            "| {scene} | {} | {} | {} | {} | {w} |",
            e.show(3),
            factor.map_or("not recorded (taken as 1)".into(), |f| format!("{f:.3}")),
            q.show(3),
            m.show(3)
        )?;
        findings.push(format!(
            "`{scene}`: Mitsuba 3 `llvm_ad_rgb`'s own in-render ÷ raw (Embree), estimated from \
             the rays and peers runs: {} (ptlab with Embree {}, at {} × Mitsuba's samples per \
             CPU-second).",
            m.show(3),
            e.show(3),
            q.show(3)
        ));
    }
    Ok(Some((s, findings)))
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
    for r in &summary {
        let target = |k: &str| r[k].parse::<f64>().ok();
        if r["backend"] == "wide"
            && let (Some(i), Some(t)) = (interval(r, "raw_speedup"), target("speedup_target"))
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
        if let (Some(i), Some(t)) = (interval(r, "ratio"), target("target"))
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
        let commit = prov["git_commit"].as_str().unwrap_or("?");
        if let Some((text, more)) = mitsuba_estimate(results, &rows, commit)? {
            s.push_str(&text);
            findings.extend(more);
        }
    }
    writeln!(s, "\n{}", provenance_line(&prov))?;
    Ok(Some(Section::new(&profile, s, findings)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(kv: &[(&str, &str)]) -> Row {
        kv.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    /// Property: Mitsuba's estimated ratio is ptlab-with-Embree's in-render ÷ raw, times the
    /// rays Mitsuba traces per ray of ptlab's (the skipped shadow rays added), over the
    /// peers' `ptlab-embree ÷ llvm_ad_rgb` speed, its range the quotient of the two ranges
    /// (low over high, high over low); ptlab's own ratio against Embree multiplies each
    /// run's in-render ÷ raw by its raw ÷ embree raw; without a peers run of both, nothing.
    #[test]
    fn mitsuba_estimate_divides_by_the_peers_speed() {
        let dir = std::env::temp_dir().join(format!("ptlab-report-rays-{}", std::process::id()));
        let peers = dir.join("peers");
        std::fs::create_dir_all(&peers).unwrap();
        let mut runs = Vec::new();
        for (ratio, wide, vs_embree) in [
            ("0.50", "0.40", "2.0"),
            ("0.52", "0.41", "1.9"),
            ("0.48", "0.39", "2.1"),
        ] {
            for (backend, r, v) in [("embree", ratio, "1.0"), ("wide", wide, vs_embree)] {
                runs.push(row(&[
                    ("scene", "s"),
                    ("status", "ok"),
                    ("backend", backend),
                    ("ratio_cpu", r),
                    ("raw_vs_embree", v),
                    ("closest_rays", "600"),
                    ("shadow_rays", "400"),
                    ("skipped_shadow_rays", "100"),
                ]));
            }
        }
        assert!(mitsuba_estimate(&dir, &runs, "c").unwrap().is_none());
        std::fs::write(
            peers.join("full_ratios.csv"),
            "scene,peer,metric,runs,ptlab_median,peer_median,ratio_min,ratio_median,ratio_max,target,meets_target,ours\n\
             s,mitsuba-llvm_ad_rgb,samples_per_cpu_s,5,1,1,0.8,1.0,1.25,2,false,ptlab-embree\n",
        )
        .unwrap();
        std::fs::write(
            peers.join("full.json"),
            r#"{"git_commit": "c", "config": {"threads": 2}}"#,
        )
        .unwrap();
        let (text, findings) = mitsuba_estimate(&dir, &runs, "c").unwrap().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let line = text.lines().find(|l| l.starts_with("| s |")).unwrap();
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        assert_eq!(cells[2], "0.500 [0.480, 0.520]");
        // (600 + 400 + 100) / (600 + 400).
        assert_eq!(cells[3], "1.100");
        assert_eq!(cells[4], "1.00 [0.800, 1.25]");
        // 1.1 × (0.50 / 1.0, 0.48 / 1.25, 0.52 / 0.8).
        assert_eq!(cells[5], "0.550 [0.422, 0.715]");
        // 0.40·2.0, 0.41·1.9, 0.39·2.1.
        assert_eq!(cells[6], "0.800 [0.779, 0.819]");
        assert!(text.contains("the tree of the rays runs"));
        assert_eq!(findings.len(), 1);
    }
}
