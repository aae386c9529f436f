//! The report's `peers` section: the most research-grade profile of the `peers`
//! experiment (`crate::peers::section_for`, shared with the `peers` binary), and the
//! summary's findings, each ptlab ÷ peer ratio with its min–max over runs.

use anyhow::Result;
use std::path::Path;

/// The section for the most research-grade profile present (`medium`, else `full`, else
/// `quick`, else `tiny`), with the `cycles` profile's after it; `None` when no results
/// exist.
pub fn section(results: &Path) -> Result<Option<crate::Section>> {
    let dir = results.join("peers");
    let mut out: Option<(String, &str)> = None;
    let mut findings = Vec::new();
    for p in ["medium", "full", "quick", "tiny"] {
        if let Some(s) = crate::peers::section_for(results, p)? {
            let (head, rest) = s.split_once('\n').unwrap_or((&s, ""));
            out = Some((
                format!("{head}\n\n{}{rest}", crate::profile_note(&dir, p)),
                p,
            ));
            findings = ratio_findings(&dir.join(format!("{p}_ratios.csv")), p)?;
            break;
        }
    }
    if let Some(c) = crate::peers::section_for(results, "cycles")? {
        out = Some(out.map_or((c.clone(), "cycles"), |(s, p)| (format!("{s}\n{c}"), p)));
        findings.extend(ratio_findings(&dir.join("cycles_ratios.csv"), "cycles")?);
    }
    Ok(out.map(|(s, p)| crate::Section::new(p, s, findings)))
}

/// One finding per (scene, peer): ptlab ÷ peer samples per CPU-second as median
/// [min–max] over the alternating runs, "faster"/"slower" only when the whole range is on
/// one side of 1, and the target met in every run, in none, or inside the range.
fn ratio_findings(path: &Path, profile: &str) -> Result<Vec<String>> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for r in crate::common::read_rows(path)?
        .iter()
        .filter(|r| r["metric"] == "samples_per_cpu_s")
    {
        let f = |k: &str| r[k].parse::<f64>().ok().filter(|x| x.is_finite());
        let (Some(lo), Some(mid), Some(hi)) = (f("ratio_min"), f("ratio_median"), f("ratio_max"))
        else {
            continue;
        };
        let side = if lo > 1.0 {
            "ptlab faster in every run"
        } else if hi < 1.0 {
            "ptlab slower in every run"
        } else {
            "within the noise (the range contains 1)"
        };
        let target = f("target").map_or(String::new(), |t| {
            format!(
                "; target {t}×: {}",
                if lo >= t {
                    "met in every run"
                } else if hi < t {
                    "missed in every run"
                } else {
                    "inside the range"
                }
            )
        });
        out.push(format!(
            "`{}` vs `{}`: ptlab ÷ peer samples per CPU-second {} [{}, {}] over {} runs — \
             {side}{target} (profile `{profile}`, [section](#peers)).",
            r["scene"],
            r["peer"],
            crate::peers::g(&mid.to_string()),
            crate::peers::g(&lo.to_string()),
            crate::peers::g(&hi.to_string()),
            r["runs"]
        ));
    }
    Ok(out)
}
