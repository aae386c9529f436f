//! Report section of the `property-a` experiment: Sobol' prefixes with property A / A′,
//! and MSE slopes of dimension maps that keep or break property A on the kernel's
//! dimensions.

use crate::common::read_rows;
use crate::{field, figure, num, pick_profile, provenance, provenance_line, table};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

pub fn section(results: &Path) -> Result<Option<String>> {
    let dir = results.join("property_a");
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
    let mut s =
        String::from("## Property A: does it matter which Sobol' dimensions the kernel gets?\n\n");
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
    let scene = c["scene"].as_str().unwrap_or("");
    for (stem, cap) in [
        (
            "property_a_prefixes".to_string(),
            "prefixes with property A / A′".to_string(),
        ),
        (
            format!("property_a_{scene}"),
            format!("{scene}: MSE vs spp per map"),
        ),
    ] {
        if let Some(f) = figure(results, &stem, &cap) {
            s.push_str(&f);
            s.push('\n');
        }
    }
    let _ = writeln!(s, "{}\n", provenance_line(&prov));
    Ok(Some(s))
}
