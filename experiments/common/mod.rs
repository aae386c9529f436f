//! What the convergence-style experiment binaries share: loading a scene at its Mitsuba
//! reference's settings, progressive renders evaluated at every power of two, a resumable
//! append-only CSV, and log-log slope fits with replicate confidence intervals.
//!
//! Included by path (`#[path = "common/mod.rs"] mod common;`) rather than living in the
//! library: it is experiment plumbing (files, CSV layout), not a rendering concept.

#![allow(dead_code)] // each binary uses a different subset

pub mod config;

use anyhow::{Context, Result, bail};
use ptlab::film::Film;
use ptlab::metrics::{Inputs, compare};
use ptlab::plot::{Chart, Series, slope_guide};
use ptlab::sampler::registry::{AnySampler, SamplerConfig};
use ptlab::scene::Scene;
use ptlab::sched::{DynamicRows, RenderJob, Scheduler};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Testing aid: when set to N, a binary stops (exit code [`INTERRUPTED_EXIT`]) after writing
/// N CSV rows in this process — a deterministic stand-in for an interrupted run, so the
/// resume path can be tested without racing a `kill`.
pub const MAX_ROWS_ENV: &str = "PTLAB_EXPERIMENT_MAX_ROWS";
pub const INTERRUPTED_EXIT: i32 = 3;

/// A scene at its reference's resolution and integrator settings, with the reference.
pub struct RefScene {
    pub name: String,
    pub scene: Scene,
    pub width: u32,
    pub height: u32,
    pub reference: Vec<[f32; 3]>,
    pub ref_stderr: Vec<[f32; 3]>,
    /// The reference's provenance JSON, verbatim.
    pub ref_provenance: serde_json::Value,
}

/// Loads `data/scenes/<name>/scene.xml` with the `-D` parameters its reference was made
/// with (`scene_params` in `data/references/<name>.json`: resolution, `max_depth`), so the
/// render and the reference solve the same problem. `downsample` f > 1 renders at
/// resolution/f and box-filters the reference (and its standard error, as the standard
/// error of an f×f mean) to match: the same integrand per output pixel, f² cheaper.
pub fn load_ref_scene(
    root: &Path,
    name: &str,
    downsample: u32,
    accel: ptlab::accel::Backend,
) -> Result<RefScene> {
    let refs = root.join("data/references");
    let json_path = refs.join(format!("{name}.json"));
    let prov: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&json_path)
            .with_context(|| format!("reading {}", json_path.display()))?,
    )
    .with_context(|| format!("parsing {}", json_path.display()))?;
    let mut defines = Vec::new();
    if let Some(p) = prov.get("scene_params").and_then(|p| p.as_object()) {
        for (k, v) in p {
            let v = v
                .as_str()
                .map(str::to_string)
                .unwrap_or_else(|| v.to_string());
            defines.push((k.clone(), v));
        }
    }
    let reference = ptlab::film::exr_io::read_rgb(&refs.join(format!("{name}.exr")))?;
    let ref_se = ptlab::film::exr_io::read_rgb(&refs.join(format!("{name}_stderr.exr")))?;
    let xml = root.join(format!("data/scenes/{name}/scene.xml"));
    let mut desc =
        ptlab::scene::load(&xml, &defines).with_context(|| format!("loading {}", xml.display()))?;
    if (desc.film.width, desc.film.height) != (reference.width, reference.height) {
        bail!(
            "{name}: scene renders {}x{} with {defines:?} but the reference is {}x{}",
            desc.film.width,
            desc.film.height,
            reference.width,
            reference.height
        );
    }
    let f = downsample.max(1);
    if reference.width % f != 0 || reference.height % f != 0 {
        bail!(
            "{name}: downsample {f} does not divide {}x{}",
            reference.width,
            reference.height
        );
    }
    let (w, h) = (reference.width / f, reference.height / f);
    desc.film.width = w;
    desc.film.height = h;
    desc.camera.width = w;
    desc.camera.height = h;
    let (rimg, rse) = if f == 1 {
        (reference.pixels, ref_se.pixels)
    } else {
        box_downsample(&reference.pixels, &ref_se.pixels, reference.width, f)
    };
    Ok(RefScene {
        name: name.to_string(),
        scene: Scene::build_with(desc, accel)?,
        width: w,
        height: h,
        reference: rimg,
        ref_stderr: rse,
        ref_provenance: prov,
    })
}

/// f×f block means of an image and the standard error of those means (independent
/// pixels: √Σσ² / f²).
fn box_downsample(
    img: &[[f32; 3]],
    se: &[[f32; 3]],
    width: u32,
    f: u32,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let height = img.len() as u32 / width;
    let (w, h) = (width / f, height / f);
    let n = (f * f) as f64;
    let mut out = Vec::with_capacity((w * h) as usize);
    let mut out_se = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let (mut s, mut v) = ([0f64; 3], [0f64; 3]);
            for dy in 0..f {
                for dx in 0..f {
                    let i = ((y * f + dy) * width + x * f + dx) as usize;
                    for c in 0..3 {
                        s[c] += img[i][c] as f64;
                        v[c] += (se[i][c] as f64).powi(2);
                    }
                }
            }
            out.push(s.map(|s| (s / n) as f32));
            out_se.push(v.map(|v| (v.sqrt() / n) as f32));
        }
    }
    (out, out_se)
}

/// A figure's file stem for one profile: `<experiment>_<rest>` for the `quick` (CI) and
/// `tiny` (test) profiles, `<experiment>_<profile>_<rest>` for the others, so that a
/// `medium` or `full` run writes its figures beside quick's instead of over them (the
/// report links the figures of the profile it reports).
#[allow(dead_code)]
pub fn figure_stem(experiment: &str, profile: &str, rest: &str) -> String {
    match profile {
        "quick" | "tiny" => format!("{experiment}_{rest}"),
        _ => format!("{experiment}_{profile}_{rest}"),
    }
}

/// A short, seed-free label for a sampler configuration (the CSV's `sampler` key), e.g.
/// `sobol-owen`, `sobol-owen[offset:1111]`, `burley`.
pub fn sampler_label(cfg: &SamplerConfig) -> String {
    let mut s = cfg.name.clone();
    if let Some(r) = &cfg.randomize {
        s.push('-');
        s.push_str(r);
    } else if cfg.name == "sobol" {
        s.push_str("-owen");
    }
    if let Some(d) = &cfg.decorrelation {
        s.push_str(&format!("-{d}"));
    }
    if let Some(m) = &cfg.dim_map {
        s.push_str(&format!("[{m}]"));
    }
    s
}

/// The powers of two `1, 2, 4, …, max_spp`.
pub fn spp_levels(max_spp: u32) -> Result<Vec<u32>> {
    if max_spp == 0 || !max_spp.is_power_of_two() {
        bail!("max_spp must be a power of two, got {max_spp}");
    }
    Ok((0..=max_spp.trailing_zeros()).map(|k| 1 << k).collect())
}

/// One evaluated prefix of a progressive render.
#[derive(Clone, Debug)]
pub struct Point {
    pub spp: u32,
    pub mse: f64,
    pub relmse: f64,
    pub mse_corrected: f64,
    /// Render time of samples `0..spp`, cumulative (metric evaluation excluded).
    pub wall_s: f64,
}

/// Renders samples `[2^k, 2^(k+1))` into one film and evaluates after each power of two.
/// The kernel adds every pixel's samples in index order, so the film after `n` samples is
/// bit-identical to a fresh `n`-spp render: one progressive render gives every prefix.
/// `emit` is called after each level (it writes and flushes the CSV row).
pub fn progressive(
    rs: &RefScene,
    sampler: &AnySampler,
    levels: &[u32],
    threads: usize,
    mut emit: impl FnMut(&Point) -> Result<()>,
) -> Result<()> {
    let mut film = Film::new(rs.width, rs.height);
    let sched = DynamicRows::default();
    let mut done = 0u32;
    let mut wall = 0.0;
    for &spp in levels {
        let t = Instant::now();
        sched.render(
            &RenderJob::new(&rs.scene, sampler, done..spp, threads),
            &mut film,
        )?;
        wall += t.elapsed().as_secs_f64();
        done = spp;
        let test = film.to_rgb();
        let c = compare(&Inputs {
            width: rs.width,
            height: rs.height,
            test: &test,
            reference: &rs.reference,
            test_stderr: None,
            ref_stderr: Some(&rs.ref_stderr),
        })?;
        emit(&Point {
            spp,
            mse: c.mse,
            relmse: c.relmse,
            mse_corrected: c.mse_corrected,
            wall_s: wall,
        })?;
    }
    Ok(())
}

/// Cuts a last line left without its newline by a process killed mid-write (each row is
/// one `write` of a whole line, so only the row in flight can be torn): that row is redone.
fn drop_torn_line(path: &Path) -> Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(());
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|f| f.set_len(keep as u64))
        .with_context(|| format!("truncating the torn last line of {}", path.display()))?;
    eprintln!(
        "{}: dropped a torn last line ({} bytes), to be redone",
        path.display(),
        bytes.len() - keep
    );
    Ok(())
}

/// An append-only CSV that resumes: rows are keyed by a *combo* (the leading key columns,
/// e.g. scene, sampler, seed) and a combo is complete when it has `per_combo` rows.
pub struct ResumableCsv {
    pub path: PathBuf,
    pub header: Vec<String>,
    key_cols: usize,
    /// Complete combos found on start.
    pub complete: BTreeSet<Vec<String>>,
    writer: Option<std::io::BufWriter<std::fs::File>>,
    written: u64,
    max_rows: Option<u64>,
}

impl ResumableCsv {
    /// Opens `path`: reads existing rows, keeps complete combos, and — if any combo is
    /// partial — rewrites the file without its rows (atomically, before anything is
    /// appended), so the combo is redone from scratch. A file with another header is an
    /// error rather than silently mixed.
    pub fn open(path: &Path, header: &[&str], key_cols: usize, per_combo: usize) -> Result<Self> {
        Self::open_with(path, header, key_cols, &|_| per_combo)
    }

    /// [`ResumableCsv::open`] where a combo's row count depends on its key.
    pub fn open_with(
        path: &Path,
        header: &[&str],
        key_cols: usize,
        per_combo: &dyn Fn(&[String]) -> usize,
    ) -> Result<Self> {
        let header: Vec<String> = header.iter().map(|s| s.to_string()).collect();
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut complete = BTreeSet::new();
        if path.exists() {
            drop_torn_line(path)?;
        }
        // A file cut back to nothing (killed while writing its header) starts afresh.
        if path.exists() && std::fs::metadata(path)?.len() > 0 {
            let mut rdr = csv::Reader::from_path(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let found: Vec<String> = rdr.headers()?.iter().map(str::to_string).collect();
            if found != header {
                bail!(
                    "{}: existing header {found:?} differs from {header:?}; move the file away to start afresh",
                    path.display()
                );
            }
            let mut rows: Vec<csv::StringRecord> = Vec::new();
            for r in rdr.records() {
                rows.push(r.with_context(|| format!("reading {}", path.display()))?);
            }
            let mut counts: BTreeMap<Vec<String>, usize> = BTreeMap::new();
            for r in &rows {
                *counts.entry(key_of(r, key_cols)).or_default() += 1;
            }
            complete = counts
                .iter()
                .filter(|&(k, &n)| n == per_combo(k))
                .map(|(k, _)| k.clone())
                .collect();
            if counts.len() != complete.len() {
                let keep: Vec<&csv::StringRecord> = rows
                    .iter()
                    .filter(|r| complete.contains(&key_of(r, key_cols)))
                    .collect();
                ptlab::film::write_atomic(path, |tmp| {
                    let mut w = csv::Writer::from_path(tmp)
                        .map_err(|e| ptlab::Error::Invalid(format!("{}: {e}", tmp.display())))?;
                    let err = |e: csv::Error| ptlab::Error::Invalid(format!("{e}"));
                    w.write_record(&header).map_err(err)?;
                    for r in &keep {
                        w.write_record(*r).map_err(err)?;
                    }
                    w.flush().map_err(|e| ptlab::Error::io(tmp, e))
                })?;
                eprintln!(
                    "{}: dropped {} rows of {} partial combos, to be redone",
                    path.display(),
                    rows.len() - keep.len(),
                    counts.len() - complete.len()
                );
            }
        }
        let max_rows = match std::env::var(MAX_ROWS_ENV) {
            Ok(v) => Some(
                v.parse()
                    .with_context(|| format!("{MAX_ROWS_ENV}={v}: not a number"))?,
            ),
            Err(_) => None,
        };
        Ok(ResumableCsv {
            path: path.to_path_buf(),
            header,
            key_cols,
            complete,
            writer: None,
            written: 0,
            max_rows,
        })
    }

    pub fn is_complete(&self, key: &[String]) -> bool {
        self.complete.contains(key)
    }

    /// Appends one row and flushes it, so an interruption loses at most the row in flight.
    pub fn append(&mut self, row: &[String]) -> Result<()> {
        if self.writer.is_none() {
            let new = !self.path.exists() || std::fs::metadata(&self.path)?.len() == 0;
            let f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&self.path)
                .with_context(|| format!("opening {}", self.path.display()))?;
            let mut w = std::io::BufWriter::new(f);
            if new {
                writeln!(w, "{}", csv_line(&self.header))?;
            }
            self.writer = Some(w);
        }
        let w = self.writer.as_mut().expect("opened above");
        writeln!(w, "{}", csv_line(row))?;
        w.flush()?;
        self.written += 1;
        if self.max_rows.is_some_and(|m| self.written >= m) {
            eprintln!(
                "{MAX_ROWS_ENV} reached after {} rows: stopping",
                self.written
            );
            std::process::exit(INTERRUPTED_EXIT);
        }
        Ok(())
    }

    /// All rows of the file (complete combos from earlier runs and this one's).
    pub fn read_all(&self) -> Result<Vec<BTreeMap<String, String>>> {
        read_rows(&self.path)
    }
}

fn key_of(r: &csv::StringRecord, n: usize) -> Vec<String> {
    r.iter().take(n).map(str::to_string).collect()
}

/// One CSV line with the csv crate's quoting.
fn csv_line(fields: &[String]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(fields).expect("writing to memory");
    let mut s = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8 fields");
    s.pop(); // the terminator; writeln! adds it back
    s
}

/// Rows of a CSV as column → value maps.
pub fn read_rows(path: &Path) -> Result<Vec<BTreeMap<String, String>>> {
    let mut rdr =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let h: Vec<String> = rdr.headers()?.iter().map(str::to_string).collect();
    let mut out = Vec::new();
    for r in rdr.records() {
        let r = r?;
        out.push(
            h.iter()
                .cloned()
                .zip(r.iter().map(str::to_string))
                .collect(),
        );
    }
    Ok(out)
}

/// Writes a whole CSV atomically (derived tables such as slopes, recomputed every run).
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    ptlab::film::write_atomic(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)
            .map_err(|e| ptlab::Error::Invalid(format!("{}: {e}", tmp.display())))?;
        let err = |e: csv::Error| ptlab::Error::Invalid(format!("{e}"));
        w.write_record(header).map_err(err)?;
        for r in rows {
            w.write_record(r).map_err(err)?;
        }
        w.flush().map_err(|e| ptlab::Error::io(tmp, e))
    })?;
    Ok(())
}

/// Writes JSON atomically.
pub fn write_json(path: &Path, v: &serde_json::Value) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    ptlab::film::write_atomic(path, |tmp| {
        std::fs::write(tmp, serde_json::to_string_pretty(v).expect("json"))
            .map_err(|e| ptlab::Error::io(tmp, e))
    })?;
    Ok(())
}

/// Writes a text file atomically (temporary sibling, then rename).
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    ptlab::film::write_atomic(path, |tmp| {
        std::fs::write(tmp, text).map_err(|e| ptlab::Error::io(tmp, e))
    })?;
    Ok(())
}

/// Least-squares slope of `log y` on `log x` (both natural logs; the slope is base-free).
/// `None` with fewer than two points or a non-positive value.
pub fn loglog_slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 2 || pts.iter().any(|&(x, y)| x <= 0.0 || y.is_nan() || y <= 0.0) {
        return None;
    }
    let n = pts.len() as f64;
    let lx: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
    let ly: Vec<f64> = pts.iter().map(|p| p.1.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Two-sided 95 % Student-t quantile `t_{0.975, df}` (table to df = 30, then normal).
pub fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        d if d <= 30 => T[d - 1],
        _ => 1.960,
    }
}

/// Mean and 95 % confidence half-width `t·sd/√R` of replicate values.
pub fn mean_ci(v: &[f64]) -> (f64, f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN, f64::NAN);
    }
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    (mean, sd, t975(n - 1) * sd / (n as f64).sqrt())
}

/// Formats a float for CSV (`NaN` as empty, so spreadsheets and pandas read it as missing).
pub fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        String::new()
    }
}

/// Finds the repository root (the directory holding `data/references`), from the current
/// directory upwards, so the binaries run from anywhere inside the checkout.
pub fn repo_root() -> Result<PathBuf> {
    let mut d = std::env::current_dir()?;
    loop {
        if d.join("data/references").is_dir() && d.join("Cargo.toml").is_file() {
            return Ok(d);
        }
        if !d.pop() {
            bail!("not inside the ptlab checkout (no data/references above the current directory)");
        }
    }
}

/// Min, median and max of finite values (NaN for none): how the peers and rays
/// experiments summarise their alternating runs.
pub fn min_med_max(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (v[0], med, v[n - 1])
}

/// The command line every experiment binary takes: which config, which of its profiles,
/// and where results and figures go. One definition so the binaries cannot drift apart
/// (`scripts/experiments` drives them all with the same three flags).
#[derive(clap::Parser, Debug, Clone)]
pub struct ExperimentArgs {
    /// TOML config with one table per profile [default: experiments/configs/<experiment>.toml].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Profile (table) of the config to run.
    #[arg(long, default_value = "quick")]
    pub profile: String,
    /// Output root: results go to `<out>/results/<experiment>/`, figures to `<out>/figures/`.
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// Triangle acceleration backend the experiment renders with (`rays` measures its
    /// profile's `backends` instead).
    #[arg(long, default_value_t = ptlab::accel::Backend::default())]
    pub accel: ptlab::accel::Backend,
    /// The experiment's name as in its config and results folder (`property_a`).
    #[arg(skip)]
    pub experiment: String,
}

impl ExperimentArgs {
    /// Parses the process arguments for binary `bin` (`property-a`) of experiment
    /// `experiment` (`property_a`), exiting with clap's message on bad arguments.
    pub fn parse_for(bin: &'static str, experiment: &str, about: &'static str) -> ExperimentArgs {
        use clap::{CommandFactory, FromArgMatches};
        let matches = ExperimentArgs::command()
            .name(bin)
            .about(about)
            .get_matches();
        let mut args = ExperimentArgs::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
        args.experiment = experiment.to_string();
        args
    }

    /// These arguments (flattened into a binary's own `Args`) for experiment `experiment`.
    pub fn for_experiment(mut self, experiment: &str) -> ExperimentArgs {
        self.experiment = experiment.to_string();
        self
    }

    /// `--config`, or the experiment's own config.
    pub fn config_path(&self) -> PathBuf {
        self.config.clone().unwrap_or_else(|| {
            PathBuf::from(format!("experiments/configs/{}.toml", self.experiment))
        })
    }

    /// The selected profile of the config (see [`load_profile`]).
    pub fn load_profile<P: serde::de::DeserializeOwned>(&self, root: &Path) -> Result<P> {
        load_profile(root, &self.config_path(), &self.profile)
    }

    /// `<out>/results/<experiment>`.
    pub fn results_dir(&self) -> PathBuf {
        self.out.join("results").join(&self.experiment)
    }
}

/// Profile `name` of the TOML config `config` (relative to `root` unless absolute; one table
/// per profile), with an error naming the profiles the file has when `name` is not one.
pub fn load_profile<P: serde::de::DeserializeOwned>(
    root: &Path,
    config: &Path,
    name: &str,
) -> Result<P> {
    let path = if config.is_absolute() {
        config.to_path_buf()
    } else {
        root.join(config)
    };
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut profiles: BTreeMap<String, P> =
        config::parse_profiles(&text).with_context(|| format!("parsing {}", path.display()))?;
    match profiles.remove(name) {
        Some(p) => Ok(p),
        None => bail!(
            "{} has no profile `{}` (has: {})",
            path.display(),
            name,
            profiles.keys().cloned().collect::<Vec<_>>().join(", ")
        ),
    }
}

pub const SLOPE_HEADER: [&str; 10] = [
    "scene",
    "sampler",
    "seed",
    "replicates",
    "slope",
    "slope_sd",
    "slope_ci95",
    "slope_corrected",
    "mse_at_max_spp",
    "mse_ratio_vs_baseline",
];

type Curves = BTreeMap<(String, String), BTreeMap<u64, Vec<(f64, f64, f64, f64)>>>;

/// (scene, sampler) → seed → [(spp, mse, mse_corrected, wall_s)] sorted by spp.
fn curves(rows: &[BTreeMap<String, String>]) -> Result<Curves> {
    let mut out: Curves = BTreeMap::new();
    for r in rows {
        let num = |k: &str| -> Result<f64> {
            let v = &r[k];
            if v.is_empty() {
                return Ok(f64::NAN);
            }
            v.parse().with_context(|| format!("column {k}: `{v}`"))
        };
        out.entry((r["scene"].clone(), r["sampler"].clone()))
            .or_default()
            .entry(r["seed"].parse()?)
            .or_default()
            .push((
                num("spp")?,
                num("mse")?,
                num("mse_corrected")?,
                num("wall_s")?,
            ));
    }
    for seeds in out.values_mut() {
        for v in seeds.values_mut() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }
    Ok(out)
}

/// Per-replicate slopes, then the replicate mean ± t·sd/√R; MSE at the largest spp
/// (replicate mean) and its ratio to the `baseline` sampler's on the same scene.
pub fn fit_slopes(
    rows: &[BTreeMap<String, String>],
    fit_min_spp: u32,
    max_spp: u32,
    baseline: &str,
) -> Result<Vec<Vec<String>>> {
    let c = curves(rows)?;
    let min = fit_min_spp as f64;
    let max = max_spp as f64;
    let mse_at_max = |seeds: &BTreeMap<u64, Vec<(f64, f64, f64, f64)>>| -> f64 {
        let v: Vec<f64> = seeds
            .values()
            .filter_map(|pts| pts.iter().find(|q| q.0 == max).map(|q| q.1))
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let mut out = Vec::new();
    for ((scene, sampler), seeds) in &c {
        let indep = c
            .get(&(scene.clone(), baseline.to_string()))
            .map(mse_at_max);
        let mut slopes = Vec::new();
        let mut slopes_c = Vec::new();
        for (seed, pts) in seeds {
            let fit: Vec<(f64, f64)> = pts
                .iter()
                .filter(|q| q.0 >= min)
                .map(|q| (q.0, q.1))
                .collect();
            let fit_c: Vec<(f64, f64)> = pts
                .iter()
                .filter(|q| q.0 >= min)
                .map(|q| (q.0, q.2))
                .collect();
            let s = loglog_slope(&fit).unwrap_or(f64::NAN);
            let sc = loglog_slope(&fit_c).unwrap_or(f64::NAN);
            slopes.push(s);
            slopes_c.push(sc);
            let at_max = pts.iter().find(|q| q.0 == max).map_or(f64::NAN, |q| q.1);
            out.push(vec![
                scene.clone(),
                sampler.clone(),
                seed.to_string(),
                "1".into(),
                fmt(s),
                String::new(),
                String::new(),
                fmt(sc),
                fmt(at_max),
                String::new(),
            ]);
        }
        let (m, sd, ci) = mean_ci(&slopes);
        let finite_c: Vec<f64> = slopes_c.iter().copied().filter(|x| x.is_finite()).collect();
        let (mc, _, _) = if finite_c.len() == slopes_c.len() {
            mean_ci(&finite_c)
        } else {
            (f64::NAN, f64::NAN, f64::NAN) // some corrected MSE ≤ 0: below the noise floor
        };
        let mm = mse_at_max(seeds);
        out.push(vec![
            scene.clone(),
            sampler.clone(),
            "mean".into(),
            seeds.len().to_string(),
            fmt(m),
            fmt(sd),
            fmt(ci),
            fmt(mc),
            fmt(mm),
            indep.map_or(String::new(), |i| fmt(mm / i)),
        ]);
    }
    Ok(out)
}

/// What [`plot_scene`] needs to know about the run.
pub struct PlotSpec<'a> {
    pub replicates: u32,
    pub threads: usize,
    pub fit_min_spp: u32,
    pub max_spp: u32,
    /// The sampler the slope guides are anchored on.
    pub baseline: &'a str,
}

/// MSE vs spp (log-log, with slope guides −1, −1.5, −2) → `<stem>.{svg,png}` and MSE vs
/// seconds (the equal-time comparison) → `<stem>_time.{svg,png}` for one scene; each
/// curve is the replicate mean of MSE (and of the cumulative render time) at each spp.
pub fn plot_scene(
    stem: &Path,
    scene: &str,
    rows: &[BTreeMap<String, String>],
    p: &PlotSpec,
) -> Result<()> {
    let c = curves(rows)?;
    let mut spp_chart = Chart::new(
        &format!(
            "{scene}: MSE vs samples per pixel (mean of {} seeds)",
            p.replicates
        ),
        "samples per pixel",
        "MSE",
    )
    .log_log();
    let mut time_chart = Chart::new(
        &format!("{scene}: MSE vs render time ({} threads)", p.threads),
        "render seconds (cumulative)",
        "MSE",
    )
    .log_log();
    let mut anchor: Option<(f64, f64)> = None;
    for ((s, sampler), seeds) in &c {
        if s != scene {
            continue;
        }
        let mut by_spp: BTreeMap<u64, (f64, f64, usize)> = BTreeMap::new();
        for pts in seeds.values() {
            for q in pts {
                let e = by_spp.entry(q.0 as u64).or_default();
                e.0 += q.1;
                e.1 += q.3;
                e.2 += 1;
            }
        }
        let mean: Vec<(f64, f64, f64)> = by_spp
            .iter()
            .map(|(&spp, &(m, t, n))| (spp as f64, m / n as f64, t / n as f64))
            .collect();
        if anchor.is_none() || sampler == p.baseline {
            anchor = mean
                .iter()
                .find(|q| q.0 >= p.fit_min_spp as f64)
                .map(|q| (q.0, q.1));
        }
        spp_chart.series.push(Series::new(
            sampler,
            mean.iter().map(|q| (q.0, q.1)).collect(),
        ));
        time_chart.series.push(Series::new(
            sampler,
            mean.iter().map(|q| (q.2, q.1)).collect(),
        ));
    }
    let Some(a) = anchor else {
        bail!("no rows for scene {scene}");
    };
    for slope in [-1.0, -1.5, -2.0] {
        spp_chart
            .series
            .push(slope_guide(slope, a, p.max_spp as f64));
    }
    spp_chart.write(stem)?;
    let mut time_stem = stem.as_os_str().to_owned();
    time_stem.push("_time");
    time_chart.write(Path::new(&time_stem))?;
    Ok(())
}

/// Refuses to resume into results made with a different profile configuration: rows of
/// two configurations under one file name would be silently mixed.
pub fn guard_profile<T: serde::Serialize>(json_path: &Path, profile: &T) -> Result<()> {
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

/// `mpiexec`'s note for an experiment's provenance: `run with MPIEXEC (VERSION)` when it
/// answers `--version`, otherwise why the MPI part is skipped (it starts with `skipped`).
pub fn mpi_note(mpiexec: &str) -> String {
    match std::process::Command::new(mpiexec)
        .arg("--version")
        .output()
    {
        Ok(o) if o.status.success() => format!(
            "run with {mpiexec} ({})",
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .find(|l| l.contains("Version"))
                .unwrap_or("")
                .trim()
        ),
        _ => format!("skipped: `{mpiexec}` not found (scripts/setup-mpi installs it)"),
    }
}

/// One MPI render: `launcher` (an `mpiexec`, or `scripts/netns-cluster run --`) starting
/// `ranks` ranks of `ptlab render SCENE ARGS… --quiet --stats STATS -o OUT`, with `ptlab`
/// beside the running experiment binary. Fails with the command and its stderr when the
/// job fails; returns the parsed `--stats` file and the job's stderr (netns-cluster's byte
/// counters are there).
pub fn mpi_render(
    mut launcher: std::process::Command,
    ranks: u32,
    scene: &Path,
    args: &[String],
    stats: &Path,
    out: &Path,
) -> Result<(serde_json::Value, String)> {
    let ptlab = std::env::current_exe()?.with_file_name("ptlab");
    let c = launcher
        .arg("-n")
        .arg(ranks.to_string())
        .arg(&ptlab)
        .arg("render")
        .arg(scene)
        .args(args)
        .args(["--quiet", "--stats"])
        .arg(stats)
        .arg("-o")
        .arg(out);
    let o = c
        .output()
        .with_context(|| format!("launching {:?}", c.get_program()))?;
    if !o.status.success() {
        bail!(
            "{:?} failed ({}): {}",
            c,
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let v = serde_json::from_str(
        &std::fs::read_to_string(stats).with_context(|| format!("reading {}", stats.display()))?,
    )
    .with_context(|| format!("parsing {}", stats.display()))?;
    Ok((v, String::from_utf8_lossy(&o.stderr).into_owned()))
}

/// The 1-, 5- and 15-minute load averages (`/proc/loadavg`), recorded with timing
/// results because other processes on a shared machine depress measured efficiency.
pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// A scheduler from its `ptlab render` arguments (`dynamic-rows --chunk 4`), parsed and
/// checked by the CLI's own `SchedulerArgs`, so configs say exactly what the CLI says.
pub fn parse_scheduler(spec: &str) -> Result<ptlab::sched::AnyScheduler> {
    use clap::Parser;
    #[derive(Parser)]
    struct P {
        #[command(flatten)]
        s: ptlab::sched::SchedulerArgs,
    }
    let mut words = spec.split_whitespace();
    let name = words
        .next()
        .context("empty scheduler entry in the config")?;
    let argv: Vec<&str> = ["scheduler", "--scheduler", name]
        .into_iter()
        .chain(words)
        .collect();
    let p = P::try_parse_from(&argv).map_err(|e| anyhow::anyhow!("scheduler `{spec}`: {e}"))?;
    Ok(ptlab::sched::build(&p.s)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_power_law() {
        let pts: Vec<(f64, f64)> = [4.0, 8.0, 16.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(-1.5)))
            .collect();
        assert!((loglog_slope(&pts).unwrap() + 1.5).abs() < 1e-12);
    }
}
