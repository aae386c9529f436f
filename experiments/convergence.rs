//! `convergence`: error against the Mitsuba references as a function of samples per pixel,
//! for every scene × sampler × replicate seed of a config profile.
//!
//! Each (scene, sampler, seed) is **one progressive render**: samples `[2^k, 2^(k+1))`
//! are added to the same film and the image is compared with the reference after every
//! power of two. Because the kernel accumulates each pixel's samples in index order, the
//! prefix after `n` samples is bit-identical to a fresh `n`-spp render, so one render
//! gives the whole curve at the cost of its largest point. Mitsuba's fixed-count samplers
//! (`stratified`, `multijitter`, `orthogonal`, `ldsampler`) build their pattern for one
//! sample count, so a prefix is not their pattern: each of their valid counts up to
//! `fixed_max_spp` (squares, any power of two, prime squares, powers of four) is a fresh
//! render ([`fixed_levels`]).
//!
//! ```text
//! cargo run --release --bin convergence -- --profile quick [--out reports]
//! ```
//!
//! Outputs (under `--out`, default `reports/`):
//! * `results/convergence/<profile>.csv` — one row per (scene, sampler, seed, spp), appended
//!   and flushed as it goes; a rerun skips complete (scene, sampler, seed) combos and redoes
//!   partial ones (their rows are removed first, atomically);
//! * `results/convergence/<profile>.json` — provenance (git commit, config, machine, crate
//!   version, every reference's provenance JSON);
//! * `results/convergence/<profile>_slopes.csv` (rewritten after every replicate, so that an
//!   interrupted run's rows are summarised too) — least-squares log-log slope of MSE vs spp
//!   over spp ≥ `fit_min_spp`, per replicate and as mean ± t·sd/√R over replicates, and
//!   each sampler's MSE at the largest spp relative to the independent sampler's;
//! * `figures/convergence_<scene>.{svg,png}` (MSE vs spp, with reference slopes −1, −1.5,
//!   −2) and `figures/convergence_<scene>_time.{svg,png}` (MSE vs render seconds: the
//!   equal-time comparison).
//!
//! Testing aid: `PTLAB_EXPERIMENT_MAX_ROWS=N` stops the process after N rows (exit code 3),
//! a deterministic interruption for the resume test.

#[path = "common/mod.rs"]
mod common;

use anyhow::{Result, bail};
use common::*;
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::sampler::registry::{self, SamplerConfig};
use std::collections::BTreeMap;

use common::config::ConvergenceProfile as Profile;

const HEADER: [&str; 12] = [
    "scene",
    "sampler",
    "seed",
    "spp",
    "mse",
    "relmse",
    "mse_corrected",
    "wall_s",
    "width",
    "height",
    "sampler_desc",
    "git_commit",
];

/// The sample counts a fixed-count sampler is rendered at (each afresh), up to `max`;
/// `None` for the progressive samplers.
fn fixed_levels(cfg: &SamplerConfig, max: u32) -> Option<Vec<u32>> {
    let pow2 = (0..=max.max(1).ilog2()).map(|k| 1u32 << k);
    let is_prime = |p: u32| {
        p >= 2
            && (2..p)
                .take_while(|d| d * d <= p)
                .all(|d| !p.is_multiple_of(d))
    };
    Some(match cfg.name.as_str() {
        "multijitter" => pow2.collect(),
        "stratified" | "ldsampler" => pow2.filter(|n| n.trailing_zeros() % 2 == 0).collect(),
        "orthogonal" => {
            let t = cfg.strength.unwrap_or(2);
            (2u32..)
                .filter(|&p| is_prime(p))
                .map(|p| p.saturating_pow(t))
                .take_while(|&n| n <= max)
                .collect()
        }
        _ => return None,
    })
}

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "convergence",
        "convergence",
        "MSE vs spp against the Mitsuba references",
    );
    let root = repo_root()?;
    let profile: Profile = args.load_profile(&root)?;
    let levels = spp_levels(profile.max_spp)?;
    let results = args.results_dir();
    let csv_path = results.join(format!("{}.csv", args.profile));
    let json_path = results.join(format!("{}.json", args.profile));
    guard_config(&json_path, &profile)?;

    let t0 = std::time::Instant::now();
    let mut scenes = Vec::new();
    for s in &profile.scenes {
        scenes.push(load_ref_scene(&root, s, profile.downsample, args.accel)?);
    }
    let provenance = serde_json::json!({
        "experiment": "convergence",
        "profile": args.profile,
        "config": profile,
        "git_commit": GIT_COMMIT,
        "crate_version": CRATE_VERSION,
        "machine": Machine::detect(),
        "references": scenes.iter().map(|s| (s.name.clone(), s.ref_provenance.clone()))
            .collect::<BTreeMap<_, _>>(),
        "downsample_note": "downsample f > 1: rendered at reference resolution / f, reference box-filtered f×f",
    });
    write_json(&json_path, &provenance)?;

    let fixed_max = profile.fixed_max_spp.unwrap_or(profile.max_spp);
    let counts: BTreeMap<String, usize> = profile
        .samplers
        .iter()
        .map(|c| {
            let n = fixed_levels(c, fixed_max).map_or(levels.len(), |l| l.len());
            (sampler_label(c), n)
        })
        .collect();
    let per_combo = |k: &[String]| counts.get(&k[1]).copied().unwrap_or(levels.len());
    let mut csv = ResumableCsv::open_with(&csv_path, &HEADER, 3, &per_combo)?;
    // The slopes and figures of every row so far (rewritten after each replicate, so an
    // interrupted run's partial results are summarised too; the report shows the seeds).
    let summarize = |csv: &ResumableCsv| -> Result<usize> {
        let rows = csv.read_all()?;
        let slopes = fit_slopes(&rows, profile.fit_min_spp, profile.max_spp, "independent")?;
        write_csv(
            &results.join(format!("{}_slopes.csv", args.profile)),
            &SLOPE_HEADER,
            &slopes,
        )?;
        for rs in &scenes {
            plot_scene(
                &args
                    .out
                    .join("figures")
                    .join(figure_stem("convergence", &args.profile, &rs.name)),
                &rs.name,
                &rows,
                &PlotSpec {
                    replicates: profile.replicates,
                    threads: profile.threads,
                    fit_min_spp: profile.fit_min_spp,
                    max_spp: profile.max_spp,
                    baseline: "independent",
                },
            )?;
        }
        Ok(rows.len())
    };
    // Replicate-major order: an interrupted run holds whole replicates of every (scene,
    // sampler), so its partial results already compare every sampler (on fewer seeds).
    for r in 0..profile.replicates {
        let seed = profile.seed0 + r as u64;
        let mut rendered = false;
        for rs in &scenes {
            for cfg in &profile.samplers {
                let label = sampler_label(cfg);
                let fixed = fixed_levels(cfg, fixed_max);
                let key = vec![rs.name.clone(), label.clone(), seed.to_string()];
                if csv.is_complete(&key) {
                    continue;
                }
                // (sampler, the levels it is evaluated at): one progressive render, or one
                // fresh render per level for the fixed-count samplers.
                rendered = true;
                let runs: Vec<(u32, Vec<u32>)> = match &fixed {
                    None => vec![(profile.max_spp, levels.clone())],
                    Some(l) => l.iter().map(|&n| (n, vec![n])).collect(),
                };
                for (spp, lv) in runs {
                    let sampler = registry::build(&SamplerConfig {
                        seed,
                        spp: spp as u64,
                        ..cfg.clone()
                    })?;
                    let desc = sampler.describe();
                    progressive(rs, &sampler, &lv, profile.threads, |p| {
                        csv.append(&[
                            rs.name.clone(),
                            label.clone(),
                            seed.to_string(),
                            p.spp.to_string(),
                            fmt(p.mse),
                            fmt(p.relmse),
                            fmt(p.mse_corrected),
                            format!("{:.6}", p.wall_s),
                            rs.width.to_string(),
                            rs.height.to_string(),
                            desc.clone(),
                            GIT_COMMIT.to_string(),
                        ])
                    })?;
                }
                eprintln!(
                    "{} {label} seed {seed}: done ({:.1} s elapsed)",
                    rs.name,
                    t0.elapsed().as_secs_f64()
                );
            }
        }
        if rendered && r + 1 < profile.replicates {
            summarize(&csv)?;
            eprintln!(
                "replicate {} of {}: summary written",
                r + 1,
                profile.replicates
            );
        }
    }
    let n = summarize(&csv)?;
    eprintln!(
        "wrote {} ({n} rows) in {:.1} s",
        csv_path.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Refuses to resume into results made with a different profile configuration: rows of
/// two configurations under one file name would be silently mixed.
fn guard_config(json_path: &std::path::Path, profile: &Profile) -> Result<()> {
    if let Ok(text) = std::fs::read_to_string(json_path) {
        let old: serde_json::Value = serde_json::from_str(&text)?;
        if old.get("config") != Some(&serde_json::to_value(profile)?) {
            bail!(
                "{} was made with another configuration of this profile; move the results \
                 away (or delete them) to start afresh",
                json_path.display()
            );
        }
    }
    Ok(())
}
