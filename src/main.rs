//! `ptlab` — render Mitsuba 3 scenes with pluggable samplers and schedulers.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use ptlab::film::{Film, exr_io, png_io};
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, RenderProvenance};
use ptlab::sampler::registry::{self, AnySampler, SamplerConfig};
use ptlab::scene::{self, Scene, SceneDesc};
use ptlab::sched::{DynamicRows, Progress, RenderJob, Scheduler};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "ptlab",
    version,
    about = "Research test bed for sampling and scheduling in Monte Carlo path tracing"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a Mitsuba 3 XML scene to an EXR.
    Render(Box<RenderArgs>),
    /// Compare a render against a reference: MSE, relMSE, MAPE, SMAPE, noise-floor-corrected
    /// MSE, z-scores, image-mean differences. `--json` keys: mse, rmse, relmse, mape, smape,
    /// mse_corrected, mean_diff, mean_diff_se, z_frac_gt3, z_frac_gt5, pixels (plus
    /// mean_test, mean_ref, block_frac_gt4, block_z_max).
    Compare(CompareArgs),
    /// Sampler tools: list, points, property A/A′ checks, t-values, discrepancy.
    #[command(subcommand)]
    Sampler(ptlab::sampler::tools::SamplerCommand),
    /// Load a scene and print what it contains.
    Info {
        scene: PathBuf,
        /// Mitsuba-style parameter override `name=value` (repeatable).
        #[arg(short = 'D', value_name = "NAME=VALUE")]
        define: Vec<String>,
    },
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (Mitsuba 3 XML).
    scene: PathBuf,
    /// Output EXR (f32, with provenance in the header).
    #[arg(short, long, default_value = "out.exr")]
    output: PathBuf,
    /// Samples per pixel (default: the scene's `sample_count`).
    #[arg(long)]
    spp: Option<u32>,
    /// Resolution `WxH` (default: the scene's film).
    #[arg(long, value_parser = parse_res)]
    res: Option<(u32, u32)>,
    /// Sampler seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Override the integrator's `max_depth` (−1 = unbounded).
    #[arg(long, allow_hyphen_values = true)]
    max_depth: Option<i32>,
    /// Mitsuba-style parameter override `name=value` (repeatable), as `mitsuba -D`.
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    define: Vec<String>,
    /// Sampler: independent, sobol, burley, stratified, halton (`ptlab sampler list`).
    #[arg(long, default_value = "independent")]
    sampler: String,
    /// Randomisation: sobol none|xor|cp|owen|owen-lk|owen-exact (default owen); halton
    /// none|permute-digits|owen.
    #[arg(long)]
    randomize: Option<String>,
    /// Per-pixel decorrelation of sobol: none|shuffle|zsobol (default shuffle).
    #[arg(long)]
    decorrelation: Option<String>,
    /// Which Sobol dimensions feed the kernel's: identity, offset:K, list:1,5,9 (1-based).
    #[arg(long)]
    dim_map: Option<String>,
    /// Also write an sRGB PNG preview.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Write run statistics (per work unit trace) as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Also write the per-pixel standard error of the mean as an EXR (from per-pixel sums
    /// of squares; exact for the independent sampler, see docs for correlated samplers).
    #[arg(long = "stderr")]
    stderr_out: Option<PathBuf>,
    /// No progress bar and no summary line.
    #[arg(long)]
    quiet: bool,
    /// Scheduler: dynamic-rows; with `--features mpi` also mpi-master-worker and
    /// mpi-static-rows (run under mpirun/mpiexec/srun).
    #[arg(long, default_value = "dynamic-rows")]
    scheduler: String,
    #[command(flatten)]
    mpi: MpiArgs,
}

/// Options of the MPI schedulers.
#[derive(clap::Args, Clone, Debug)]
struct MpiArgs {
    /// MPI job shape: `rows:N` or `tile:WxH`.
    #[arg(long, default_value = "rows:4")]
    job: String,
    /// Master–worker protocol: `rounds` (CyclesPhi: Gatherv/Scatterv rounds) or `async`.
    #[arg(long, default_value = "rounds")]
    protocol: String,
    /// async: every worker holds one job in reserve.
    #[arg(long)]
    prefetch: bool,
    /// The master (rank 0) renders jobs too.
    #[arg(long)]
    master_renders: bool,
    /// Interactive mode: render this many 1-spp frames (mpi-static-rows).
    #[arg(long)]
    frames: Option<u32>,
    /// Interactive frame format gathered each frame: f32, f16 or u8 (8-bit sRGB).
    #[arg(long, default_value = "f32")]
    frame_format: String,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// Test image (EXR).
    test: PathBuf,
    /// Reference image (EXR).
    reference: PathBuf,
    /// Per-pixel standard error of the reference (EXR).
    #[arg(long)]
    ref_stderr: Option<PathBuf>,
    /// Per-pixel standard error of the test image (EXR, e.g. from `render --stderr`).
    #[arg(long)]
    test_stderr: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// Write a false-colour error image (PNG): z-scores when standard errors are given,
    /// relative error otherwise; blue = test darker, red = brighter.
    #[arg(long)]
    error_image: Option<PathBuf>,
}

fn compare(a: CompareArgs) -> Result<()> {
    let test = exr_io::read_rgb(&a.test)?;
    let reference = exr_io::read_rgb(&a.reference)?;
    let same = |img: &exr_io::RgbImage, p: &Path| -> Result<()> {
        if (img.width, img.height) != (test.width, test.height) {
            bail!(
                "{}: {}x{} does not match the test image {} ({}x{})",
                p.display(),
                img.width,
                img.height,
                a.test.display(),
                test.width,
                test.height
            );
        }
        Ok(())
    };
    same(&reference, &a.reference)?;
    let load_se = |p: &Option<PathBuf>| -> Result<Option<exr_io::RgbImage>> {
        p.as_ref()
            .map(|p| {
                let img = exr_io::read_rgb(p)?;
                same(&img, p)?;
                Ok(img)
            })
            .transpose()
    };
    let ref_se = load_se(&a.ref_stderr)?;
    let test_se = load_se(&a.test_stderr)?;
    let inputs = ptlab::metrics::Inputs {
        width: test.width,
        height: test.height,
        test: &test.pixels,
        reference: &reference.pixels,
        test_stderr: test_se.as_ref().map(|i| i.pixels.as_slice()),
        ref_stderr: ref_se.as_ref().map(|i| i.pixels.as_slice()),
    };
    let c = ptlab::metrics::compare(&inputs)?;
    if let Some(p) = &a.error_image {
        png_io::write_rgb8(
            p,
            test.width,
            test.height,
            &ptlab::metrics::error_image(&inputs),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        println!("pixels          {}", c.pixels);
        println!("mse             {:.6e}", c.mse);
        println!("rmse            {:.6e}", c.rmse);
        println!("relmse          {:.6e}", c.relmse);
        println!("mape            {:.6e}", c.mape);
        println!("smape           {:.6e}", c.smape);
        println!("mse_corrected   {:.6e}", c.mse_corrected);
        for (ch, name) in ["R", "G", "B"].iter().enumerate() {
            println!(
                "mean {name}          test {:.6} ref {:.6} diff {:+.3e} ± {:.3e} ({:+.2} %)",
                c.mean_test[ch],
                c.mean_ref[ch],
                c.mean_diff[ch],
                c.mean_diff_se[ch],
                100.0 * c.mean_diff[ch] / c.mean_ref[ch].abs().max(1e-12)
            );
        }
        if a.ref_stderr.is_some() || a.test_stderr.is_some() {
            println!("|z| > 3         {:.4} %", 100.0 * c.z_frac_gt3);
            println!("|z| > 5         {:.4} %", 100.0 * c.z_frac_gt5);
            println!(
                "8x8 blocks > 4σ {:.4} % (max |z| {:.2})",
                100.0 * c.block_frac_gt4,
                c.block_z_max
            );
        }
    }
    Ok(())
}

fn parse_res(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got `{s}`"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in `{s}`"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in `{s}`"))?;
    if w == 0 || h == 0 || w > 65536 || h > 65536 {
        return Err(format!(
            "resolution `{s}` out of range (1..=65536 per axis)"
        ));
    }
    Ok((w, h))
}

fn parse_defines(defs: &[String]) -> Result<Vec<(String, String)>> {
    defs.iter()
        .map(|d| {
            d.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.to_string()))
                .with_context(|| format!("-D expects NAME=VALUE, got `{d}`"))
        })
        .collect()
}

fn load_scene(path: &Path, defines: &[(String, String)]) -> Result<SceneDesc> {
    Ok(scene::load(path, defines)?)
}

struct Bar(Option<indicatif::ProgressBar>);

impl Progress for Bar {
    fn advance(&self, samples: u64) {
        if let Some(b) = &self.0 {
            b.inc(samples);
        }
    }
}

fn render(args: RenderArgs) -> Result<()> {
    if args.scheduler.starts_with("mpi-") {
        #[cfg(feature = "mpi")]
        return mpi_render(args);
        #[cfg(not(feature = "mpi"))]
        bail!(
            "scheduler `{}` needs MPI: build with `cargo build --release --features mpi` (scripts/setup-mpi installs MPI)",
            args.scheduler
        );
    }
    if args.scheduler != "dynamic-rows" {
        bail!("unknown scheduler `{}`", args.scheduler);
    }
    let defines = parse_defines(&args.define)?;
    let t_load = Instant::now();
    let mut desc = load_scene(&args.scene, &defines)?;
    let load_s = t_load.elapsed().as_secs_f64();
    apply_overrides(&mut desc, &args);
    let spp = args.spp.unwrap_or(desc.spp);
    if spp == 0 {
        bail!("--spp must be at least 1");
    }
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let (width, height) = (desc.film.width, desc.film.height);
    let scene_hash = format!("{:016x}", desc.content_hash);
    let tris = desc.triangle_count();
    let scene = Scene::build(desc)?;
    let sampler = build_sampler(&args, spp, width, height)?;
    ptlab::kernel::validate_job(&scene, &sampler, spp)?;

    let show_bar = !args.quiet && std::io::stderr().is_terminal();
    let bar = Bar(show_bar.then(|| {
        let b = indicatif::ProgressBar::new(width as u64 * height as u64 * spp as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {percent:>3}% {elapsed_precise} ETA {eta_precise}",
            )
            .expect("valid template"),
        );
        b
    }));
    let sched = DynamicRows::default();
    let mut film = Film::new(width, height);
    let job = RenderJob {
        scene: &scene,
        sampler: &sampler,
        samples: 0..spp,
        threads,
        progress: &bar,
        camera: None,
        pool: None,
    };
    let t = Instant::now();
    let stats = sched.render(&job, &mut film)?;
    let wall = t.elapsed().as_secs_f64();
    if let Some(b) = &bar.0 {
        b.finish_and_clear();
    }

    let prov = RenderProvenance {
        scene: args.scene.display().to_string(),
        scene_hash,
        spp,
        sampler: sampler.describe(),
        scheduler: sched.name(),
        seed: args.seed,
        threads,
        ranks: 1,
        width,
        height,
        max_depth: scene.integrator().max_depth,
        wall_s: wall,
        git_commit: GIT_COMMIT.into(),
        crate_version: CRATE_VERSION.into(),
        nonfinite: stats.kernel.nonfinite,
        film_hash: format!("{:016x}", film.hash()),
    };
    write_images(&args, &film, &prov)?;
    if let Some(p) = &args.stats {
        write_json(p, &serde_json::json!({ "provenance": prov, "run": stats }))?;
    }
    if !args.quiet {
        let samples = stats.kernel.samples as f64;
        eprintln!(
            "{}: {}x{} {} spp, {} triangles, load {:.2} s, BVH {:.2} s, render {:.2} s, {:.3} M samples/s, {:.2} M rays/s{}",
            args.output.display(),
            width,
            height,
            spp,
            tris,
            load_s,
            scene.bvh_build_time().as_secs_f64(),
            wall,
            samples / wall / 1e6,
            stats.kernel.total_rays() as f64 / wall / 1e6,
            if stats.kernel.nonfinite > 0 {
                format!(", {} non-finite samples dropped", stats.kernel.nonfinite)
            } else {
                String::new()
            }
        );
    }
    Ok(())
}

/// Applies `--res` and `--max-depth` to a loaded scene.
fn apply_overrides(desc: &mut SceneDesc, args: &RenderArgs) {
    if let Some((w, h)) = args.res {
        desc.film.width = w;
        desc.film.height = h;
        desc.camera.width = w;
        desc.camera.height = h;
    }
    if let Some(d) = args.max_depth {
        desc.integrator.max_depth = d;
    }
}

/// Writes the EXR (+ optional stderr EXR and PNG) of a finished film.
fn write_images(args: &RenderArgs, film: &Film, prov: &RenderProvenance) -> Result<()> {
    let attrs = prov.attributes();
    let rgb = film.to_rgb();
    exr_io::write_rgb(&args.output, film.width, film.height, &rgb, &attrs)?;
    if let Some(p) = &args.stderr_out {
        exr_io::write_rgb(p, film.width, film.height, &film.to_stderr_rgb(), &attrs)?;
    }
    if let Some(p) = &args.png {
        png_io::write_preview(p, film.width, film.height, &rgb, 1.0)?;
    }
    Ok(())
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let json = serde_json::to_vec_pretty(value)?;
    ptlab::film::write_atomic(path, |tmp| {
        std::fs::write(tmp, &json).map_err(|e| ptlab::Error::io(path, e))
    })?;
    Ok(())
}

/// `--scheduler mpi-*`: rank 0 loads and broadcasts the scene, all ranks render, rank 0
/// writes the outputs. Any failure ends every rank with a message naming the rank.
#[cfg(feature = "mpi")]
fn mpi_render(args: RenderArgs) -> Result<()> {
    use ptlab::sched::mpi::{self as pmpi, Mpi, master_worker, static_rows};
    let mpi = Mpi::init()?;
    let defines = parse_defines(&args.define)?;
    let (desc, bcast) = pmpi::broadcast::scene(&mpi, || {
        let mut d = scene::load(&args.scene, &defines)?;
        apply_overrides(&mut d, &args);
        Ok(d)
    });
    let desc = match desc {
        Ok(d) => d,
        Err(msg) => {
            if mpi.rank == 0 {
                eprintln!("error: {msg}");
            }
            std::process::exit(1);
        }
    };
    let spp = args.spp.unwrap_or(desc.spp).max(1);
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let scene_hash = format!("{:016x}", desc.content_hash);
    let scene = Scene::build(desc).unwrap_or_else(|e| mpi.fail(&e.to_string()));
    let sampler = build_sampler(&args, spp, scene.camera().width, scene.camera().height)
        .unwrap_or_else(|e| mpi.fail(&format!("{e:#}")));
    let t = Instant::now();
    let mut prov = RenderProvenance {
        scene: args.scene.display().to_string(),
        scene_hash,
        spp,
        sampler: sampler.describe(),
        scheduler: String::new(),
        seed: args.seed,
        threads,
        ranks: mpi.size as usize,
        width: scene.camera().width,
        height: scene.camera().height,
        max_depth: scene.integrator().max_depth,
        git_commit: GIT_COMMIT.into(),
        crate_version: CRATE_VERSION.into(),
        ..Default::default()
    };
    let fail = |e: anyhow::Error| -> ! { mpi.fail(&format!("{e:#}")) };
    match args.scheduler.as_str() {
        "mpi-master-worker" => {
            let opts = master_worker::Options {
                shape: args
                    .mpi
                    .job
                    .parse()
                    .map_err(anyhow::Error::msg)
                    .unwrap_or_else(|e| fail(e)),
                protocol: args
                    .mpi
                    .protocol
                    .parse()
                    .map_err(anyhow::Error::msg)
                    .unwrap_or_else(|e| fail(e)),
                master_renders: args.mpi.master_renders,
                prefetch: args.mpi.prefetch,
                threads,
            };
            ptlab::kernel::validate_job(&scene, &sampler, spp).unwrap_or_else(|e| fail(e.into()));
            let out = master_worker::render(&mpi, &scene, &sampler, 0..spp, &opts)
                .unwrap_or_else(|e| fail(e.into()));
            if let Some(out) = out {
                prov.scheduler = format!(
                    "mpi-master-worker(job={}, protocol={:?}, prefetch={}, master_renders={})",
                    opts.shape, opts.protocol, opts.prefetch, opts.master_renders
                );
                prov.wall_s = t.elapsed().as_secs_f64();
                prov.nonfinite = out.kernel.nonfinite;
                prov.film_hash = format!("{:016x}", out.film.hash());
                write_images(&args, &out.film, &prov).unwrap_or_else(|e| fail(e));
                if let Some(p) = &args.stats {
                    let v = serde_json::json!({
                        "provenance": prov,
                        "broadcast": bcast,
                        "run": {"scheduler": prov.scheduler, "ranks": mpi.size, "threads": threads,
                                "wall_ns": out.wall_ns, "kernel": out.kernel, "units": out.units},
                        "ranks": out.comm,
                    });
                    write_json(p, &v).unwrap_or_else(|e| fail(e));
                }
                if !args.quiet {
                    eprintln!(
                        "{}: {} ranks x {} threads, {} spp, scene broadcast {} bytes in {:.3} s, render {:.2} s, {:.3} M samples/s",
                        args.output.display(),
                        mpi.size,
                        threads,
                        spp,
                        bcast.bytes,
                        bcast.seconds,
                        prov.wall_s,
                        out.kernel.samples as f64 / prov.wall_s / 1e6
                    );
                }
            }
        }
        "mpi-static-rows" => {
            let frames = args.mpi.frames.unwrap_or(spp);
            let format = args
                .mpi
                .frame_format
                .parse()
                .map_err(anyhow::Error::msg)
                .unwrap_or_else(|e| fail(e));
            ptlab::kernel::validate_job(&scene, &sampler, frames)
                .unwrap_or_else(|e| fail(e.into()));
            let out = static_rows::render(&mpi, &scene, &sampler, frames, format, threads)
                .unwrap_or_else(|e| fail(e.into()));
            if let Some(out) = out {
                prov.scheduler = format!("mpi-static-rows(frames={frames}, format={format:?})");
                prov.spp = frames;
                prov.wall_s = t.elapsed().as_secs_f64();
                prov.nonfinite = out.kernel.nonfinite;
                prov.film_hash = format!("{:016x}", out.film.hash());
                write_images(&args, &out.film, &prov).unwrap_or_else(|e| fail(e));
                let mut lat = out.frame_seconds.clone();
                lat.sort_by(f64::total_cmp);
                let pct = |q: f64| lat[((lat.len() - 1) as f64 * q).round() as usize];
                if let Some(p) = &args.stats {
                    let v = serde_json::json!({
                        "provenance": prov,
                        "broadcast": bcast,
                        "interactive": out,
                        "latency": {"p50": pct(0.5), "p95": pct(0.95), "max": pct(1.0)},
                    });
                    write_json(p, &v).unwrap_or_else(|e| fail(e));
                }
                if !args.quiet {
                    eprintln!(
                        "{}: {} ranks x {} threads, {} frames, latency p50 {:.2} ms p95 {:.2} ms max {:.2} ms, {} bytes/frame ({:?})",
                        args.output.display(),
                        mpi.size,
                        threads,
                        frames,
                        pct(0.5) * 1e3,
                        pct(0.95) * 1e3,
                        pct(1.0) * 1e3,
                        out.bytes_per_frame,
                        format
                    );
                }
            }
        }
        other => mpi.fail(&format!(
            "unknown MPI scheduler `{other}` (available: mpi-master-worker, mpi-static-rows)"
        )),
    }
    Ok(())
}

/// Builds the sampler the render arguments name.
fn build_sampler(args: &RenderArgs, spp: u32, width: u32, height: u32) -> Result<AnySampler> {
    let cfg = SamplerConfig {
        name: args.sampler.clone(),
        randomize: args.randomize.clone(),
        decorrelation: args.decorrelation.clone(),
        dim_map: args
            .dim_map
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(|e| anyhow::anyhow!("--dim-map: {e}"))?,
        seed: args.seed,
        spp: spp as u64,
        // Only ZSobol's global index depends on the film size.
        resolution: (args.decorrelation.as_deref() == Some("zsobol")).then_some([width, height]),
        ..SamplerConfig::default()
    };
    Ok(registry::build(&cfg)?)
}

fn info(scene: &Path, define: &[String]) -> Result<()> {
    let defines = parse_defines(define)?;
    let desc = load_scene(scene, &defines)?;
    println!("scene        {}", scene.display());
    println!("content hash {:016x}", desc.content_hash);
    println!(
        "film         {}x{} {:?}",
        desc.film.width, desc.film.height, desc.film.filter
    );
    println!("spp          {} ({})", desc.spp, desc.sampler);
    println!(
        "integrator   path max_depth={} rr_depth={} hide_emitters={}",
        desc.integrator.max_depth, desc.integrator.rr_depth, desc.integrator.hide_emitters
    );
    println!(
        "meshes       {} ({} triangles)",
        desc.meshes.len(),
        desc.triangle_count()
    );
    println!("spheres      {}", desc.spheres.len());
    println!("bsdfs        {}", desc.bsdfs.len());
    println!("emitters     {}", desc.emitters.len());
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Render(a) => render(*a),
        Command::Compare(a) => compare(a),
        Command::Sampler(c) => ptlab::sampler::tools::run(&c, &mut std::io::stdout().lock()),
        Command::Info { scene, define } => info(&scene, &define),
    };
    if let Err(e) = r {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
