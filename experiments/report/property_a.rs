//! Report section of the `property-a` experiment: Sobol' prefixes with property A / A′,
//! and MSE slopes of dimension maps that keep or break property A on the kernel's
//! dimensions.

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
    let dir = results.join("property_a");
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
    let mut s =
        String::from("## Property A: does it matter which Sobol' dimensions the kernel gets?\n\n");
    s.push_str(&profile_note(&dir, &profile));
    s.push('\n');
    let _ = writeln!(
        s,
        "**Question.** Sobol' points have property A (every elementary 2-D interval of the \
         finest grid holds one point) only for some pairs of dimensions. Does feeding the \
         path tracer's 2-D decisions from dimension pairs that lack it change the error?\n"
    );
    let _ = writeln!(
        s,
        "**Configuration.** Scene `{}`, Sobol' with `{}` randomisation, dimension maps {}; \
         1 … {} spp; {} replicates; reference resolution / {}. Property A first fails at \
         dimension {} (checked to {}), A′ at {} (checked to {}).\n",
        c["scene"].as_str().unwrap_or("?"),
        c["randomize"].as_str().unwrap_or("?"),
        prov["resolved_maps"]
            .as_array()
            .map(|a| a
                .iter()
                .map(|m| format!(
                    "`{}` ({})",
                    m["dim_map"].as_str().unwrap_or("?"),
                    if m["set_has_property_a"].as_bool() == Some(true) {
                        "has A"
                    } else {
                        "lacks A"
                    }
                ))
                .collect::<Vec<_>>()
                .join(", "))
            .unwrap_or_default(),
        c["max_spp"],
        c["replicates"],
        c["downsample"],
        prov["prefix_a_first_failure"],
        c["max_d_a"],
        prov["prefix_a_prime_first_failure"],
        c["max_d_a_prime"],
    );
    let body: Vec<Vec<String>> = rows
        .iter()
        .filter(|r| r["seed"] == "mean")
        .map(|r| {
            vec![
                r["sampler"].clone(),
                format!(
                    "{} ± {}",
                    num(field(r, "slope"), 3),
                    num(field(r, "slope_ci95"), 2)
                ),
                num(field(r, "mse_at_max_spp"), 3),
                num(field(r, "mse_ratio_vs_baseline"), 3),
            ]
        })
        .collect();
    s.push_str(&table(
        &[
            "dimension map",
            "MSE slope (± CI95)",
            "MSE at max spp",
            "MSE / identity",
        ],
        &body,
    ));
    s.push('\n');
    let scene = c["scene"].as_str().unwrap_or("").to_string();
    // Every map against the first (the identity, which has property A).
    let curves = Curves::read(&dir.join(format!("{profile}.csv")))?;
    let means: Vec<_> = rows.iter().filter(|r| r["seed"] == "mean").collect();
    if let Some(note) = crate::partial_note(&means, &c["replicates"], &profile, "property-a") {
        s.push_str(&note);
    }
    let baseline = means
        .first()
        .map(|r| r["sampler"].clone())
        .unwrap_or_default();
    let has_a = |label: &str| -> Option<bool> {
        let map = label.split_once('[')?.1.trim_end_matches(']');
        prov["resolved_maps"]
            .as_array()?
            .iter()
            .find(|m| m["dim_map"].as_str() == Some(map))
            .and_then(|m| m["set_has_property_a"].as_bool())
    };
    let mut findings = Vec::new();
    let mut cmp_rows = Vec::new();
    for r in means.iter().skip(1) {
        let label = &r["sampler"];
        let Some(cmp) = curves.compare(&rows, &scene, label, &baseline) else {
            continue;
        };
        let verdict = cmp.ratio.as_ref().map_or("–".to_string(), |i| {
            ratio_verdict(i, "lower error", "higher error")
        });
        let a = match has_a(label) {
            Some(true) => "has A",
            Some(false) => "lacks A",
            None => "?",
        };
        cmp_rows.push(vec![
            format!("`{label}` ({a})"),
            cmp.spp.to_string(),
            cmp.ratio.map_or("–".into(), |i| i.show(3)),
            cmp.slope_diff.map_or("–".into(), |i| i.show(2)),
            verdict.clone(),
        ]);
        if let Some(i) = cmp.ratio {
            let fig = fig_stem("property_a", &profile, &scene);
            findings.push(format!(
                "`{label}` ({a}) against `{baseline}` (has A) on `{scene}`: MSE ratio {} at \
                 {} spp — {verdict}; slope difference {} ([figure](figures/{fig}.png)).",
                i.show(3),
                cmp.spp,
                cmp.slope_diff.map_or("–".into(), |d| d.show(2)),
            ));
        }
    }
    if !cmp_rows.is_empty() {
        let _ = writeln!(
            s,
            "**Comparisons with `{baseline}`** (95 % Welch intervals over seeds: MSE as the \
             ratio of geometric means, slopes as the difference of means; *within the noise* \
             when the ratio's interval contains 1):\n"
        );
        s.push_str(&table(
            &[
                "dimension map",
                "at spp",
                "MSE ÷ baseline [95 % CI]",
                "slope − baseline's [95 % CI]",
                "verdict",
            ],
            &cmp_rows,
        ));
        s.push('\n');
    }
    for (stem, cap) in [
        (
            fig_stem("property_a", &profile, "prefixes"),
            "prefixes with property A / A′".to_string(),
        ),
        (
            fig_stem("property_a", &profile, &scene),
            format!("{scene}: MSE vs spp per map"),
        ),
    ] {
        if let Some(f) = figure(results, &stem, &cap) {
            s.push_str(&f);
            s.push('\n');
        }
    }
    let _ = writeln!(s, "{}\n", provenance_line(&prov));
    Ok(Some(Section::new(&profile, s, findings)))
}
