//! `ptlab sampler …`: point-set tools over the samplers the renderer uses.
//!
//! Dimension numbers on this command line are **1-based**, as Joe & Kuo (and SciPy's
//! documentation) number Sobol dimensions: dimension 1 is the van der Corput sequence.
//! Ranges are inclusive: `--dims 1..8` is dimensions 1 to 8; a single number `D` means
//! `1..D`.

use super::discrepancy;
use super::registry::{SamplerConfig, build, list};
use super::sobol::property_a::{self, Property};
use super::sobol::tvalue;
use super::{SampleKey, Sampler};
use anyhow::{Context, bail};
use std::io::Write;

/// An inclusive, 1-based dimension range: `a..b` or `D` (= `1..D`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DimRange {
    pub first: u32,
    pub last: u32,
}

impl std::str::FromStr for DimRange {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: expected an inclusive 1-based range `a..b` or a count `D`");
        let (first, last) = match s.split_once("..") {
            Some((a, b)) => (
                a.trim().parse().map_err(|_| bad())?,
                b.trim()
                    .trim_start_matches('=')
                    .parse()
                    .map_err(|_| bad())?,
            ),
            None => (1, s.trim().parse().map_err(|_| bad())?),
        };
        if first == 0 || last < first {
            return Err(bad());
        }
        Ok(DimRange { first, last })
    }
}

/// A comma-separated list of 1-based dimensions, e.g. `1,5,9`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DimList(pub Vec<u32>);

impl std::str::FromStr for DimList {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let v: Result<Vec<u32>, _> = s.split(',').map(|t| t.trim().parse::<u32>()).collect();
        match v {
            Ok(v) if !v.is_empty() && v.iter().all(|&d| d >= 1) => Ok(DimList(v)),
            _ => Err(format!(
                "`{s}`: expected 1-based dimensions separated by commas, e.g. 1,5,9"
            )),
        }
    }
}

/// A pixel `x,y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pixel(pub [u32; 2]);

impl std::str::FromStr for Pixel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (a, b) = s
            .split_once(',')
            .ok_or_else(|| format!("`{s}`: expected x,y"))?;
        Ok(Pixel([
            a.trim()
                .parse()
                .map_err(|_| format!("`{s}`: expected x,y"))?,
            b.trim()
                .parse()
                .map_err(|_| format!("`{s}`: expected x,y"))?,
        ]))
    }
}

const CHECK_HELP: &str = "\
Methods: `analytic` = GF(2) rank of the leading-bit matrix of the direction numbers (every
prefix 1..D in one incremental elimination, and each --set); `empirical` = generate the first
2^d (A) or 4^d (A') points and count one point per elementary cube (only while the cube count
is at most 2^20: d <= 20 for A, d <= 10 for A').

JSON keys: property (\"a\"|\"a-prime\"); prefixes {from, to}; first_failure {analytic,
empirical} (1-based prefix length or null); failures (analytic prefix lengths without the
property); agree (analytic and empirical agree wherever both ran); results: list of
{kind (\"prefix\"|\"set\"), dims (for a prefix: [1, d]; for a set: the listed dims),
method (\"analytic\"|\"empirical\"), holds (bool)}.";

const POINTS_HELP: &str = "\
Prints n points of one pixel (default 0,0), one per line: the sample index, then one value per
dimension. For sobol the default decorrelation here is `none`, so `--randomize none` prints the
plain Joe-Kuo sequence (first point 0). --csv writes a header `index,d1,d2,...`.";

const TVALUE_HELP: &str = "\
The t-value of the 2D projection (i,j) of the first 2^m unscrambled Sobol points: the smallest
t such that they form a (t,m,2)-net (the quantity Joe & Kuo 2008 minimise).
JSON keys: dims [i, j]; m; t; profile (t for m' = 1..m).";

const DISCREPANCY_HELP: &str = "\
Discrepancy of the first n points (pixel 0,0) in dimensions 1..D: the L2-star discrepancy by
Warnock's formula (O(n^2 D)), and the star discrepancy - exact over the critical grid when
(n+1)^D * n * D <= 2e8, otherwise lower/upper bounds from a regular grid.
JSON keys: sampler; description; n; dims; l2_star; star {lower, upper, method
(\"exact-critical-grid\" | \"regular-grid k=K\")}.";

/// The `ptlab sampler` subcommands.
#[derive(clap::Subcommand, Debug, Clone, PartialEq, Eq)]
pub enum SamplerCommand {
    /// List the samplers with their limits.
    List,
    /// Print points of a sampler.
    #[command(after_help = POINTS_HELP)]
    Points {
        /// Sampler name (see `ptlab sampler list`).
        #[arg(long, default_value = "sobol")]
        sampler: String,
        /// Randomisation (sampler-specific: sobol none|xor|cp|owen|owen-lk|owen-exact).
        #[arg(long)]
        randomize: Option<String>,
        /// 1-based inclusive dimension range.
        #[arg(long, default_value = "1..2")]
        dims: DimRange,
        /// Number of points.
        #[arg(long, default_value_t = 1024)]
        n: u64,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// CSV output with a header line.
        #[arg(long)]
        csv: bool,
        /// Per-pixel decorrelation (sobol: none|shuffle; default none here).
        #[arg(long)]
        decorrelation: Option<String>,
        /// Sobol dimension map (identity | offset:K | list:1,5,9).
        #[arg(long)]
        dim_map: Option<String>,
        /// Pixel whose samples to print.
        #[arg(long, default_value = "0,0")]
        pixel: Pixel,
    },
    /// Check Sobol's property A or A′ of the Joe–Kuo table.
    #[command(after_help = CHECK_HELP)]
    Check {
        /// `a` or `a-prime`.
        #[arg(long)]
        property: String,
        /// Prefixes to check: every prefix length d in this 1-based range (`1..D`).
        #[arg(long, default_value = "1..1200")]
        dims: DimRange,
        /// Explicit dimension sets, e.g. `--set 1,5,9` (repeatable).
        #[arg(long = "set")]
        sets: Vec<DimList>,
        /// JSON output (keys below).
        #[arg(long)]
        json: bool,
        /// Skip the empirical counts.
        #[arg(long)]
        no_empirical: bool,
    },
    /// t-value of a 2D projection of the Sobol sequence.
    #[command(after_help = TVALUE_HELP)]
    Tvalue {
        /// Two 1-based dimensions `i,j`.
        #[arg(long)]
        dims: DimList,
        /// log2 of the number of points.
        #[arg(long)]
        m: u32,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
    /// L2-star and star discrepancy of a sampler's points.
    #[command(after_help = DISCREPANCY_HELP)]
    Discrepancy {
        /// Sampler name.
        #[arg(long, default_value = "sobol")]
        sampler: String,
        /// Randomisation.
        #[arg(long)]
        randomize: Option<String>,
        /// Number of points.
        #[arg(long)]
        n: u64,
        /// Number of dimensions D (dimensions 1..D).
        #[arg(long)]
        dims: u32,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
}

/// The sampler configuration of `ptlab sampler points` / `discrepancy` for `n` points: sobol
/// defaults to no per-pixel decorrelation here (the plain sequence), `spp` is `n`.
pub fn tool_config(
    sampler: &str,
    randomize: &Option<String>,
    decorrelation: &Option<String>,
    dim_map: &Option<String>,
    seed: u64,
    n: u64,
) -> anyhow::Result<SamplerConfig> {
    let mut cfg = SamplerConfig::named(sampler);
    cfg.randomize = randomize.clone();
    cfg.seed = seed;
    cfg.spp = n.max(1);
    cfg.decorrelation = match (sampler, decorrelation) {
        ("sobol", None) => Some("none".into()),
        (_, d) => d.clone(),
    };
    cfg.dim_map = dim_map.as_deref().map(str::parse).transpose()?;
    Ok(cfg)
}

/// Points of dimensions `first..first+count` (0-based) of pixel `pixel`, as f64 rows.
fn points(s: &impl Sampler, pixel: [u32; 2], n: u64, first: u32, count: u32) -> Vec<f64> {
    let mut out = Vec::with_capacity((n * count as u64) as usize);
    for i in 0..n {
        let key = SampleKey {
            pixel,
            index: i as u32,
        };
        for d in first..first + count {
            out.push(s.sample_1d(key, d) as f64);
        }
    }
    out
}

/// Runs one subcommand, writing its report to `out`.
pub fn run(cmd: &SamplerCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match cmd {
        SamplerCommand::List => {
            for (name, desc) in list() {
                writeln!(out, "{name:<12} {desc}")?;
            }
        }
        SamplerCommand::Points {
            sampler,
            randomize,
            dims,
            n,
            seed,
            csv,
            decorrelation,
            dim_map,
            pixel,
        } => {
            let cfg = tool_config(sampler, randomize, decorrelation, dim_map, *seed, *n)?;
            let s = build(&cfg)?;
            s.validate(*n, dims.last)
                .with_context(|| format!("`{}`", s.describe()))?;
            let sep = if *csv { "," } else { " " };
            if *csv {
                let names: Vec<String> =
                    (dims.first..=dims.last).map(|d| format!("d{d}")).collect();
                writeln!(out, "index,{}", names.join(","))?;
            }
            for i in 0..*n {
                let key = SampleKey {
                    pixel: pixel.0,
                    index: i as u32,
                };
                write!(out, "{i}")?;
                for d in dims.first - 1..dims.last {
                    write!(out, "{sep}{}", s.sample_1d(key, d))?;
                }
                writeln!(out)?;
            }
        }
        SamplerCommand::Check {
            property,
            dims,
            sets,
            json,
            no_empirical,
        } => {
            let prop: Property = property.parse()?;
            let report = check(prop, *dims, sets, !no_empirical)?;
            if *json {
                serde_json::to_writer_pretty(&mut *out, &report)?;
                writeln!(out)?;
            } else {
                write_check_text(&report, out)?;
            }
        }
        SamplerCommand::Tvalue { dims, m, json } => {
            let [i, j] = dims.0[..] else {
                bail!("--dims takes exactly two dimensions i,j");
            };
            let profile: Vec<u32> = (1..=*m)
                .map(|mm| tvalue::t_value(i as usize - 1, j as usize - 1, mm))
                .collect::<crate::Result<_>>()?;
            let t = *profile.last().context("m must be at least 1")?;
            if *json {
                let v = serde_json::json!({"dims": [i, j], "m": m, "t": t, "profile": profile});
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                writeln!(out, "dims ({i},{j}), m = {m}: t = {t}  (a ({t},{m},2)-net)")?;
                writeln!(out, "t for m = 1..{m}: {profile:?}")?;
            }
        }
        SamplerCommand::Discrepancy {
            sampler,
            randomize,
            n,
            dims,
            seed,
            json,
        } => {
            if *dims == 0 || *n == 0 {
                bail!("--n and --dims must be at least 1");
            }
            let cfg = tool_config(sampler, randomize, &None, &None, *seed, *n)?;
            let s = build(&cfg)?;
            s.validate(*n, *dims)
                .with_context(|| format!("`{}`", s.describe()))?;
            let pts = points(&s, [0, 0], *n, 0, *dims);
            let d = *dims as usize;
            let l2 = discrepancy::l2_star(&pts, d);
            let star = discrepancy::star(&pts, d);
            if *json {
                let v = serde_json::json!({
                    "sampler": s.name(), "description": s.describe(), "n": n, "dims": dims,
                    "l2_star": l2, "star": star,
                });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                writeln!(out, "{}: n = {n}, dims 1..{dims}", s.describe())?;
                writeln!(out, "L2-star discrepancy (Warnock): {l2:.6e}")?;
                if star.lower == star.upper {
                    writeln!(
                        out,
                        "star discrepancy: {:.6e} ({})",
                        star.lower, star.method
                    )?;
                } else {
                    writeln!(
                        out,
                        "star discrepancy: {:.6e} ≤ D* ≤ {:.6e} ({})",
                        star.lower, star.upper, star.method
                    )?;
                }
            }
        }
    }
    Ok(())
}

/// One result of `check`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct CheckResult {
    pub kind: &'static str,
    pub dims: Vec<u32>,
    pub method: &'static str,
    pub holds: bool,
}

/// The report of `check` (also its JSON form; keys in `--help`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct CheckReport {
    pub property: &'static str,
    pub prefixes: serde_json::Value,
    pub first_failure: serde_json::Value,
    pub failures: Vec<u32>,
    pub agree: bool,
    pub results: Vec<CheckResult>,
}

/// Runs the analytic (and where feasible empirical) check of `prop` for every prefix in
/// `dims` and for every set.
pub fn check(
    prop: Property,
    dims: DimRange,
    sets: &[DimList],
    empirical: bool,
) -> anyhow::Result<CheckReport> {
    let analytic = property_a::analytic_prefixes(prop, dims.last as usize)?;
    let mut results = Vec::new();
    let mut agree = true;
    let (mut first_a, mut first_e) = (None, None);
    let mut failures = Vec::new();
    for d in dims.first..=dims.last {
        let holds = analytic[d as usize - 1];
        if !holds {
            first_a.get_or_insert(d);
            failures.push(d);
        }
        results.push(CheckResult {
            kind: "prefix",
            dims: vec![1, d],
            method: "analytic",
            holds,
        });
        if empirical && property_a::empirical_feasible(prop, d as usize) {
            let set: Vec<usize> = (0..d as usize).collect();
            if let Some(e) = property_a::empirical_set(prop, &set)? {
                agree &= e == holds;
                if !e {
                    first_e.get_or_insert(d);
                }
                results.push(CheckResult {
                    kind: "prefix",
                    dims: vec![1, d],
                    method: "empirical",
                    holds: e,
                });
            }
        }
    }
    for set in sets {
        let zero: Vec<usize> = set.0.iter().map(|&d| d as usize - 1).collect();
        let a = property_a::analytic_set(prop, &zero)?;
        results.push(CheckResult {
            kind: "set",
            dims: set.0.clone(),
            method: "analytic",
            holds: a,
        });
        if empirical && let Some(e) = property_a::empirical_set(prop, &zero)? {
            agree &= e == a;
            results.push(CheckResult {
                kind: "set",
                dims: set.0.clone(),
                method: "empirical",
                holds: e,
            });
        }
    }
    Ok(CheckReport {
        property: prop.as_str(),
        prefixes: serde_json::json!({"from": dims.first, "to": dims.last}),
        first_failure: serde_json::json!({"analytic": first_a, "empirical": first_e}),
        failures,
        agree,
        results,
    })
}

fn write_check_text(r: &CheckReport, out: &mut dyn Write) -> anyhow::Result<()> {
    let name = if r.property == "a" { "A" } else { "A′" };
    let (from, to) = (&r.prefixes["from"], &r.prefixes["to"]);
    writeln!(out, "property {name}, prefixes {from}..{to}:")?;
    match r.failures.first() {
        None => writeln!(out, "  analytic: holds for every prefix")?,
        Some(f) => {
            writeln!(
                out,
                "  analytic: holds for every prefix below {f}; first fails at d = {f}; fails for {} of the prefixes {f}..{to}",
                r.failures.len()
            )?;
            let holds_after: Vec<u32> = (*f..=to.as_u64().unwrap_or(0) as u32)
                .filter(|d| !r.failures.contains(d))
                .collect();
            if !holds_after.is_empty() {
                writeln!(out, "  analytic: holds again at d = {holds_after:?}")?;
            }
        }
    }
    let emp: Vec<&CheckResult> = r
        .results
        .iter()
        .filter(|c| c.kind == "prefix" && c.method == "empirical")
        .collect();
    if let (Some(a), Some(b)) = (emp.first(), emp.last()) {
        let fails: Vec<u32> = emp.iter().filter(|c| !c.holds).map(|c| c.dims[1]).collect();
        writeln!(
            out,
            "  empirical (cube counts) for prefixes {}..{}: fails at {fails:?}",
            a.dims[1], b.dims[1]
        )?;
    }
    for c in r.results.iter().filter(|c| c.kind == "set") {
        let dims: Vec<String> = c.dims.iter().map(u32::to_string).collect();
        writeln!(
            out,
            "  set {{{}}}: {} ({})",
            dims.join(","),
            if c.holds { "holds" } else { "fails" },
            c.method
        )?;
    }
    writeln!(out, "  analytic and empirical agree: {}", r.agree)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(subcommand)]
        cmd: SamplerCommand,
    }

    fn run_args(args: &[&str]) -> String {
        let cli =
            Cli::try_parse_from(std::iter::once("sampler").chain(args.iter().copied())).unwrap();
        let mut out = Vec::new();
        run(&cli.cmd, &mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// The options parse as the issue spells them, and `points` prints the plain sequence.
    #[test]
    fn points_cli() {
        let s = run_args(&[
            "points",
            "--sampler",
            "sobol",
            "--randomize",
            "none",
            "--dims",
            "1..3",
            "--n",
            "4",
            "--csv",
        ]);
        assert_eq!(
            s,
            "index,d1,d2,d3\n0,0,0,0\n1,0.5,0.5,0.5\n2,0.25,0.75,0.75\n3,0.75,0.25,0.25\n"
        );
        let s = run_args(&[
            "points",
            "--sampler",
            "halton",
            "--dims",
            "2",
            "--n",
            "3",
            "--seed",
            "4",
        ]);
        assert_eq!(s.lines().count(), 3);
        assert!(Cli::try_parse_from(["sampler", "points", "--dims", "3..1"]).is_err());
    }

    /// `check` reports which method produced each result; JSON has the documented keys.
    #[test]
    fn check_cli() {
        let s = run_args(&[
            "check",
            "--property",
            "a",
            "--dims",
            "1..30",
            "--set",
            "1,5,9",
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        for k in [
            "property",
            "prefixes",
            "first_failure",
            "failures",
            "agree",
            "results",
        ] {
            assert!(v.get(k).is_some(), "{k}");
        }
        assert_eq!(v["agree"], true);
        assert_eq!(v["first_failure"]["analytic"], serde_json::Value::Null);
        let methods: Vec<&str> = v["results"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["method"].as_str().unwrap())
            .collect();
        assert!(methods.contains(&"analytic") && methods.contains(&"empirical"));
        let t = run_args(&["check", "--property", "a-prime", "--dims", "1..12"]);
        assert!(t.contains("property A′"), "{t}");
    }

    /// `tvalue` and `discrepancy` run and report.
    #[test]
    fn tvalue_and_discrepancy_cli() {
        let s = run_args(&["tvalue", "--dims", "1,2", "--m", "10", "--json"]);
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["t"], 0);
        let s = run_args(&[
            "discrepancy",
            "--sampler",
            "sobol",
            "--n",
            "64",
            "--dims",
            "2",
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["star"]["method"], "exact-critical-grid");
        assert!(v["l2_star"].as_f64().unwrap() < 0.05);
        let s = run_args(&["list"]);
        assert_eq!(s.lines().count(), list().len());
    }
}
