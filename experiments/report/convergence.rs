//! Report section of the `convergence` experiment: fitted MSE slopes per scene × sampler,
//! the independent sampler's slope against the Monte Carlo rate −1, and how far
//! Owen-scrambled Sobol' beats independent sampling at the largest spp.

use crate::common::read_rows;
use crate::{field, figure, num, pick_profile, provenance, provenance_line, table};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

pub fn section(results: &Path) -> Result<Option<String>> {
    let dir = results.join("convergence");
    let Some(profile) = pick_profile(&dir) else {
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
    let means: Vec<_> = rows.iter().filter(|r| r["seed"] == "mean").collect();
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
    let _ = writeln!(s, "**Checks.**\n");
    let scenes: Vec<String> = {
        let mut v: Vec<String> = means.iter().map(|r| r["scene"].clone()).collect();
        v.dedup();
        v
    };
    for scene in &scenes {
        let get = |sampler: &str| {
            means
                .iter()
                .find(|r| &r["scene"] == scene && r["sampler"] == sampler)
        };
        if let Some(r) = get("independent") {
            let slope = field(r, "slope").unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "* `{scene}`: independent sampler's slope {} — {} of −1 (Monte Carlo's \
                 O(1/N) variance).",
                num(Some(slope), 3),
                if (slope + 1.0).abs() <= 0.1 {
                    "within ±0.1"
                } else {
                    "**not** within ±0.1"
                }
            );
        }
        if let Some(r) = get("sobol-owen") {
            let ratio = field(r, "mse_ratio_vs_baseline").unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "* `{scene}`: Owen-scrambled Sobol' slope {} ± {}; at {max_spp} spp its MSE \
                 is {}× lower than independent sampling's.",
                num(field(r, "slope"), 3),
                num(field(r, "slope_ci95"), 2),
                num(Some(1.0 / ratio), 3)
            );
        }
    }
    s.push('\n');
    for scene in &scenes {
        for (stem, cap) in [
            (
                format!("convergence_{scene}"),
                format!("{scene}: MSE vs spp"),
            ),
            (
                format!("convergence_{scene}_time"),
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
    Ok(Some(s))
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
