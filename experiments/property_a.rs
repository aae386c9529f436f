//! `property-a`: Sobol's properties A and A′ on the Joe–Kuo table, and whether a dimension
//! set lacking property A renders worse.
//!
//! 1. For every prefix `d ≤ max_d_a` (A) and `d ≤ max_d_a_prime` (A′) of the table, the
//!    library's analytic GF(2)-rank check (`sampler::sobol::property_a`) says whether the
//!    first `d` dimensions have the property → `<profile>_prefixes.csv` and
//!    `figures/property_a_prefixes.{svg,png}`.
//! 2. The research question of the CyclesPhi slides: render a scene with Owen-scrambled
//!    Sobol (same seeds, same randomisation) where the kernel's first `check_dims`
//!    dimensions are fed by a set **with** property A (the identity map) and by sets
//!    **without** it, and compare MSE and its log-log slope. `auto-fail` in the config
//!    stands for the first `offset:K` (K ≥ `search_from`) whose set `K+1 … K+check_dims`
//!    fails the analytic check, `auto-pass` for the first K ≥ 1 whose set passes it (a
//!    control off the identity); the CSV records every map's check result.
//!    → `<profile>.csv` (resumable, like `convergence`), `<profile>_slopes.csv` (rewritten
//!    after every replicate),
//!    `figures/property_a_<scene>.{svg,png}` (+ `_time`).
//!
//! ```text
//! cargo run --release --bin property-a -- --profile quick [--out reports]
//! ```
//!
//! Testing aid: `PTLAB_EXPERIMENT_MAX_ROWS=N` stops after N rows of the render CSV (exit 3).

#[path = "common/mod.rs"]
mod common;

use anyhow::{Context, Result, bail};
use common::*;
use ptlab::plot::{Chart, LegendPosition, Series};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::sampler::registry::{self, SamplerConfig};
use ptlab::sampler::sobol::DimensionMap;
use ptlab::sampler::sobol::property_a::{Property, analytic_prefixes, analytic_set};

use common::config::PropertyAProfile as Profile;

const HEADER: [&str; 14] = [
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
    "dim_map",
    "set_has_property_a",
    "sampler_desc",
    "git_commit",
];

/// The 0-based Sobol dimensions `map` feeds the kernel's first `n` dimensions.
fn mapped_set(map: &DimensionMap, n: usize) -> Result<Vec<usize>> {
    (0..n as u32)
        .map(|d| {
            map.map(d)
                .with_context(|| format!("dim_map {map} pads kernel dimension {d}"))
        })
        .collect()
}

/// The first `offset:K`, K ≥ `from`, whose `n` dimensions have property A iff `want`.
/// `auto-fail` is the set lacking it; `auto-pass` (searched from K ≥ 1) is a control that
/// also leaves the identity's dimensions yet keeps property A, so a difference between
/// `auto-fail` and `auto-pass` is not merely "other dimensions".
fn auto_offset(from: u32, n: usize, want: bool) -> Result<DimensionMap> {
    let table = ptlab::sampler::sobol::NUM_DIMENSIONS as u32;
    for k in from..table - n as u32 {
        let m = DimensionMap::Offset(k);
        if analytic_set(Property::A, &mapped_set(&m, n)?)? == want {
            return Ok(m);
        }
    }
    bail!(
        "no offset ≥ {from} gives a {n}-dimensional set {} property A",
        if want { "with" } else { "without" }
    )
}

fn main() -> Result<()> {
    let args = ExperimentArgs::parse_for(
        "property-a",
        "property_a",
        "Property A / A′ prefixes, and renders with vs without property A",
    );
    let root = repo_root()?;
    let p: Profile = args.load_profile(&root)?;
    let t0 = std::time::Instant::now();
    let results = args.results_dir();
    let figures = args.out.join("figures");

    // Part 1: prefixes (deterministic and fast: always recomputed).
    let a = analytic_prefixes(Property::A, p.max_d_a)?;
    let ap = analytic_prefixes(Property::APrime, p.max_d_a_prime)?;
    let mut rows = Vec::new();
    for (prop, v) in [(Property::A, &a), (Property::APrime, &ap)] {
        for (i, &h) in v.iter().enumerate() {
            rows.push(vec![
                prop.as_str().to_string(),
                (i + 1).to_string(),
                h.to_string(),
            ]);
        }
    }
    write_csv(
        &results.join(format!("{}_prefixes.csv", args.profile)),
        &["property", "d", "holds"],
        &rows,
    )?;
    let first_fail = |v: &[bool]| v.iter().position(|h| !h).map(|i| i + 1);
    let (fa, fap) = (first_fail(&a), first_fail(&ap));
    eprintln!(
        "property A holds for prefixes d ≤ {}, A′ for d ≤ {}",
        fa.map_or(format!("{} (all checked)", p.max_d_a), |d| (d - 1)
            .to_string()),
        fap.map_or(format!("{} (all checked)", p.max_d_a_prime), |d| (d - 1)
            .to_string())
    );
    let as_points = |v: &[bool], lift: f64| -> Vec<(f64, f64)> {
        v.iter()
            .enumerate()
            .map(|(i, &h)| ((i + 1) as f64, if h { 1.0 } else { 0.0 } + lift))
            .collect()
    };
    let mut chart = Chart::new(
        "Joe–Kuo D(6) Sobol: do the first d dimensions have the property?",
        "prefix d (dimensions 1 … d)",
        "holds (1) / fails (0); A′ lifted by 0.05",
    );
    chart.log_x = true;
    chart.legend = LegendPosition::MiddleLeft;
    chart.series.push(Series::new(
        format!("property A (d ≤ {})", p.max_d_a),
        as_points(&a, 0.0),
    ));
    chart.series.push(Series::new(
        format!("property A′ (d ≤ {})", p.max_d_a_prime),
        as_points(&ap, 0.05),
    ));
    chart.write(&figures.join(figure_stem("property_a", &args.profile, "prefixes")))?;

    // Part 2: renders with vs without property A.
    let mut maps = Vec::new();
    for m in &p.maps {
        let map = match m.as_str() {
            "auto-fail" => auto_offset(p.search_from, p.check_dims, false)?,
            "auto-pass" => auto_offset(p.search_from.max(1), p.check_dims, true)?,
            _ => m.parse::<DimensionMap>()?,
        };
        let has_a = analytic_set(Property::A, &mapped_set(&map, p.check_dims)?)?;
        eprintln!(
            "map {map}: Sobol dims {:?} (1-based) {} property A",
            mapped_set(&map, p.check_dims)?
                .iter()
                .map(|d| d + 1)
                .collect::<Vec<_>>(),
            if has_a { "have" } else { "lack" }
        );
        maps.push((map, has_a));
    }
    let levels = spp_levels(p.max_spp)?;
    let rs = load_ref_scene(&root, &p.scene, p.downsample, args.accel)?;
    let json_path = results.join(format!("{}.json", args.profile));
    if let Ok(old) = std::fs::read_to_string(&json_path) {
        let old: serde_json::Value = serde_json::from_str(&old)?;
        if old.get("config") != Some(&serde_json::to_value(&p)?) {
            bail!(
                "{} was made with another configuration of this profile; move the results \
                 away to start afresh",
                json_path.display()
            );
        }
    }
    write_json(
        &json_path,
        &serde_json::json!({
            "experiment": "property_a",
            "profile": args.profile,
            "config": p,
            "resolved_maps": maps.iter().map(|(m, h)| serde_json::json!({
                "dim_map": m.to_string(), "set_has_property_a": h })).collect::<Vec<_>>(),
            "prefix_a_first_failure": fa,
            "prefix_a_prime_first_failure": fap,
            "git_commit": GIT_COMMIT,
            "crate_version": CRATE_VERSION,
            "machine": Machine::detect(),
            "references": { p.scene.clone(): rs.ref_provenance.clone() },
        }),
    )?;
    let csv_path = results.join(format!("{}.csv", args.profile));
    let mut csv = ResumableCsv::open(&csv_path, &HEADER, 3, levels.len())?;
    let cfg_of = |map: &DimensionMap| SamplerConfig {
        randomize: Some(p.randomize.clone()),
        dim_map: Some(map.clone()),
        ..SamplerConfig::named("sobol")
    };
    let labels: Vec<String> = maps
        .iter()
        .map(|(m, _)| sampler_label(&cfg_of(m)))
        .collect();
    let baseline = labels
        .first()
        .cloned()
        .context("the config lists no dimension maps")?;
    // The slopes and figure of every row so far, rewritten after each replicate (so an
    // interrupted run's rows are summarised too; the report shows the seeds).
    let summarize = |csv: &ResumableCsv| -> Result<usize> {
        let rows = csv.read_all()?;
        let slopes = fit_slopes(&rows, p.fit_min_spp, p.max_spp, &baseline)?;
        write_csv(
            &results.join(format!("{}_slopes.csv", args.profile)),
            &SLOPE_HEADER,
            &slopes,
        )?;
        plot_scene(
            &figures.join(figure_stem("property_a", &args.profile, &rs.name)),
            &rs.name,
            &rows,
            &PlotSpec {
                replicates: p.replicates,
                threads: p.threads,
                fit_min_spp: p.fit_min_spp,
                max_spp: p.max_spp,
                baseline: &baseline,
            },
        )?;
        Ok(rows.len())
    };
    // Replicate-major order: an interrupted run holds whole replicates of every map.
    for r in 0..p.replicates {
        let seed = p.seed0 + r as u64;
        let mut rendered = false;
        for ((map, has_a), label) in maps.iter().zip(&labels) {
            let cfg = cfg_of(map);
            let key = vec![rs.name.clone(), label.clone(), seed.to_string()];
            if csv.is_complete(&key) {
                continue;
            }
            rendered = true;
            let sampler = registry::build(&SamplerConfig {
                seed,
                spp: p.max_spp as u64,
                ..cfg.clone()
            })?;
            let desc = sampler.describe();
            progressive(&rs, &sampler, &levels, p.threads, |q| {
                csv.append(&[
                    rs.name.clone(),
                    label.clone(),
                    seed.to_string(),
                    q.spp.to_string(),
                    fmt(q.mse),
                    fmt(q.relmse),
                    fmt(q.mse_corrected),
                    format!("{:.6}", q.wall_s),
                    rs.width.to_string(),
                    rs.height.to_string(),
                    map.to_string(),
                    has_a.to_string(),
                    desc.clone(),
                    GIT_COMMIT.to_string(),
                ])
            })?;
            eprintln!(
                "{label} seed {seed}: done ({:.1} s elapsed)",
                t0.elapsed().as_secs_f64()
            );
        }
        if rendered && r + 1 < p.replicates {
            summarize(&csv)?;
            eprintln!("replicate {} of {}: summary written", r + 1, p.replicates);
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
