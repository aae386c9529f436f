//! Report section of the `convergence` experiment: fitted MSE slopes per scene × sampler,
//! the independent sampler's slope against the Monte Carlo rate −1, and every sampler's
//! MSE against independent sampling's with its 95 % interval over seeds
//! ([`crate::compare`]); a ratio whose interval contains 1 is reported as within the noise.

use crate::common::read_rows;
use crate::compare::Curves;
use crate::stats::ratio_verdict;
use crate::{
    Section, field, fig_stem, figure, num, pick_error_profile, profile_note, provenance,
    provenance_line, table,
};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

pub fn section(results: &Path) -> Result<Option<Section>> {
    let dir = results.join("convergence");
    let Some(profile) = pick_error_profile(&dir) else {
        return Ok(None);
    };
    let prov = provenance(&dir, &profile)?;
    let slopes_path = dir.join(format!("{profile}_slopes.csv"));
    if !slopes_path.is_file() {
        return Ok(None);
    }
    let rows = read_rows(&slopes_path)?;
    let c = &prov["config"];
    let max_spp = c["max_spp"].as_u64().unwrap_or(0);
    let mut s = String::from("## Convergence: error vs samples per pixel\n\n");
    s.push_str(&profile_note(&dir, &profile));
    s.push('\n');
    let _ = writeln!(
        s,
        "**Question.** How fast does the MSE against the Mitsuba 3 reference fall with the \
         number of samples per pixel, per sampler, and how much lower is it for QMC samplers \
         than for independent sampling at equal spp?\n"
    );
    let samplers: Vec<String> = c["samplers"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|v| {
                    let mut n = v["name"].as_str().unwrap_or("?").to_string();
                    if let Some(r) = v["randomize"].as_str() {
                        n.push_str(&format!(" ({r})"));
                    }
                    n
                })
                .collect()
        })
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "**Configuration.** Scenes {}; samplers {}; 1 … {max_spp} spp (powers of two, one \
         progressive render per replicate); {} replicate seeds; reference resolution / {}; \
         slopes fitted by least squares on log MSE vs log spp over spp ≥ {}, mean ± 95 % \
         t-interval over replicates. *Corrected* subtracts the reference's own noise floor.\n",
        c["scenes"]
            .as_array()
            .map(|a| a
                .iter()
                .filter_map(|v| v.as_str())
                .collect::<Vec<_>>()
                .join(", "))
            .unwrap_or_default(),
        samplers.join(", "),
        c["replicates"],
        c["downsample"],
        c["fit_min_spp"]
    );
    let fit_min = c["fit_min_spp"].as_u64().unwrap_or(1) as u32;
    let means: Vec<_> = rows.iter().filter(|r| r["seed"] == "mean").collect();
    if let Some(note) = crate::partial_note(&means, &c["replicates"], &profile, "convergence") {
        s.push_str(&note);
    }
    let body: Vec<Vec<String>> = means
        .iter()
        .map(|r| {
            vec![
                r["scene"].clone(),
                r["sampler"].clone(),
                format!(
                    "{} ± {}",
                    num(field(r, "slope"), 3),
                    num(field(r, "slope_ci95"), 2)
                ),
                num(field(r, "slope_corrected"), 3),
                num(field(r, "mse_at_max_spp"), 3),
                num(field(r, "mse_ratio_vs_baseline"), 3),
            ]
        })
        .collect();
    s.push_str(&table(
        &[
            "scene",
            "sampler",
            "MSE slope (± CI95)",
            "corrected slope",
            &format!("MSE at {max_spp} spp"),
            "MSE / independent",
        ],
        &body,
    ));
    s.push('\n');
    let _ = writeln!(
        s,
        "MSE vs spp is a property of the samples alone (bit-identical on any machine and \
         load); only the equal-time figures' seconds depend on the machine and its load.\n"
    );
    let curves = Curves::read(&dir.join(format!("{profile}.csv")))?;
    let mut findings = Vec::new();
    let scenes: Vec<String> = {
        let mut v: Vec<String> = means.iter().map(|r| r["scene"].clone()).collect();
        v.dedup();
        v
    };
    let _ = writeln!(
        s,
        "**Comparisons with independent sampling** (same scene, same spp: the compared \
         sampler's largest, independent's MSE interpolated log-log where that is not a power \
         of two). *MSE ratio* is the ratio of geometric means over seeds with its 95 % Welch \
         interval on log MSE; *slope difference* is the compared sampler's mean slope minus \
         independent's, 95 % Welch interval. A ratio whose interval contains 1 is *within \
         the noise*.\n"
    );
    let mut body = Vec::new();
    for scene in &scenes {
        let mut best: Option<(String, crate::stats::Interval, u32)> = None;
        for r in means.iter().filter(|r| &r["scene"] == scene) {
            let sampler = &r["sampler"];
            if sampler == "independent" {
                continue;
            }
            let Some(cmp) = curves.compare(&rows, scene, sampler, "independent") else {
                continue;
            };
            let verdict = cmp.ratio.as_ref().map_or("–".to_string(), |i| {
                ratio_verdict(i, "lower error", "higher error")
            });
            if let Some(i) = cmp.ratio
                && best.as_ref().is_none_or(|b| i.value < b.1.value)
            {
                best = Some((sampler.clone(), i, cmp.spp));
            }
            body.push(vec![
                scene.clone(),
                format!("`{sampler}`"),
                cmp.spp.to_string(),
                format!("{}/{}", cmp.n.0, cmp.n.1),
                cmp.ratio.map_or("–".into(), |i| i.show(3)),
                cmp.slope_diff.map_or("–".into(), |i| i.show(2)),
                verdict,
            ]);
        }
        let fig = fig_stem("convergence", &profile, scene);
        let fig_link = if figure(results, &fig, "").is_some() {
            format!(" ([figure](figures/{fig}.png))")
        } else {
            String::new()
        };
        let indep = means
            .iter()
            .find(|r| &r["scene"] == scene && r["sampler"] == "independent");
        let indep_txt = indep.map(|r| {
            let m = field(r, "slope").unwrap_or(f64::NAN);
            let h = field(r, "slope_ci95").unwrap_or(f64::NAN);
            format!(
                "independent sampling's slope {} [{}, {}] ({}−1 inside the interval; \
                 noise-floor-corrected {})",
                num(Some(m), 3),
                num(Some(m - h), 3),
                num(Some(m + h), 3),
                if contains_minus_one(m, h) {
                    ""
                } else {
                    "**not** "
                },
                num(field(r, "slope_corrected"), 3)
            ) + &if contains_minus_one(m, h) {
                String::new()
            } else {
                variance_trend(&curves.variance_per_sample(scene, "independent"), fit_min)
            }
        });
        if let Some((b, i, spp)) = &best {
            // Samplers whose interval overlaps the best one's are not separated from it.
            let tied: Vec<String> = body
                .iter()
                .filter(|row| &row[0] == scene && row[1] != format!("`{b}`"))
                .filter_map(|row| {
                    let sampler = row[1].trim_matches('`');
                    let c = curves.compare(&rows, scene, sampler, "independent")?;
                    c.ratio
                        .filter(|j| j.overlaps(i))
                        .map(|_| format!("`{sampler}`"))
                })
                .collect();
            findings.push(format!(
                "`{scene}`: lowest error `{b}`, MSE {}× independent sampling's at {spp} spp \
                 ({}){}; {}{fig_link}.",
                i.show(3),
                ratio_verdict(i, "lower", "higher"),
                if tied.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; {} overlap its interval (not separated from it)",
                        tied.join(", ")
                    )
                },
                indep_txt.clone().unwrap_or_default(),
            ));
        }
    }
    s.push_str(&table(
        &[
            "scene",
            "sampler",
            "at spp",
            "seeds",
            "MSE ÷ independent [95 % CI]",
            "slope − independent's [95 % CI]",
            "verdict",
        ],
        &body,
    ));
    s.push('\n');
    for scene in &scenes {
        for (stem, cap) in [
            (
                fig_stem("convergence", &profile, scene),
                format!("{scene}: MSE vs spp"),
            ),
            (
                fig_stem("convergence", &profile, &format!("{scene}_time")),
                format!("{scene}: MSE vs render time"),
            ),
        ] {
            if let Some(f) = figure(results, &stem, &cap) {
                s.push_str(&f);
                s.push('\n');
            }
        }
    }
    let _ = writeln!(
        s,
        "{} References: {}.\n",
        provenance_line(&prov),
        reference_line(&prov)
    );
    Ok(Some(Section::new(&profile, s, findings)))
}

fn contains_minus_one(slope: f64, half_width: f64) -> bool {
    crate::stats::Interval {
        value: slope,
        lo: slope - half_width,
        hi: slope + half_width,
    }
    .contains(-1.0)
}

/// Why independent sampling's slope misses −1, read from MSE × spp (see
/// `Curves::variance_per_sample`): its value at the fit's first sample count and over the
/// last octave. Settled over the last octave after rising: heavy tails, not a bias; still
/// doubling: a bias or the reference's noise floor.
fn variance_trend(v: &[(u32, f64)], fit_min: u32) -> String {
    let fitted: Vec<&(u32, f64)> = v.iter().filter(|(n, _)| *n >= fit_min).collect();
    let (Some(&&(n0, a)), Some(&&(n2, c))) = (fitted.first(), fitted.last()) else {
        return String::new();
    };
    let Some(&&(n1, b)) = fitted.iter().rev().nth(1) else {
        return String::new();
    };
    let reading = if c / b > 1.5 {
        "still rising over the last octave: a bias or the reference's noise floor"
    } else if c / a > 1.3 {
        "rising at low spp, then settled: a heavy-tailed integrand (rare bright paths that \
         small sample counts miss make low-spp MSE an underestimate), not a bias"
    } else if c / a < 1.0 / 1.3 {
        "falling with spp: low-spp outliers dominate the fit"
    } else {
        "flat within 30 %: the slope's interval is narrow rather than the estimator off"
    };
    format!(
        "; MSE × spp {} at {n0} spp, {} at {n1}, {} at {n2} — {reading}",
        num(Some(a), 3),
        num(Some(b), 3),
        num(Some(c), 3)
    )
}

/// The Mitsuba references' provenance, one phrase per scene.
pub fn reference_line(prov: &serde_json::Value) -> String {
    let Some(refs) = prov["references"].as_object() else {
        return "none recorded".into();
    };
    refs.iter()
        .map(|(k, v)| {
            let mut parts = vec![format!("`{k}`")];
            for key in ["mitsuba_version", "variant", "spp", "width", "scene_hash"] {
                if let Some(x) = v.get(key) {
                    let x = x
                        .as_str()
                        .map(str::to_string)
                        .unwrap_or_else(|| x.to_string());
                    parts.push(format!("{key} {x}"));
                }
            }
            parts.join(" ")
        })
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::variance_trend;

    /// MSE = b² + σ²/N (a biased estimator): MSE × spp doubles per octave at the top, and
    /// the reading says bias. MSE = σ²/N with σ² rising from 8 to 14 and then flat (rare
    /// paths found only past 64 spp): heavy tails, not a bias.
    #[test]
    fn variance_trend_tells_bias_from_heavy_tails() {
        let biased: Vec<(u32, f64)> = (0..11)
            .map(|k| {
                let n = 1u32 << k;
                (n, n as f64 * (0.01 + 1.0 / n as f64))
            })
            .collect();
        assert!(variance_trend(&biased, 4).contains("a bias or the reference"));
        let heavy: Vec<(u32, f64)> = (0..11)
            .map(|k| (1u32 << k, if k < 6 { 8.0 + k as f64 } else { 14.0 }))
            .collect();
        assert!(variance_trend(&heavy, 4).contains("heavy-tailed"));
        let flat: Vec<(u32, f64)> = (0..11).map(|k| (1u32 << k, 5.0)).collect();
        assert!(variance_trend(&flat, 4).contains("flat within"));
    }
}
