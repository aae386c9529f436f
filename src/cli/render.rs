//! `ptlab render`: load, build, render with the chosen sampler and scheduler, write the EXR
//! with provenance.

use super::{aov_pass, parse_defines, parse_res, write_images, write_stats};
use anyhow::{Result, bail};
use ptlab::checkpoint::{Checkpoint, JobIdentity, PassPlan, render_passes};
use ptlab::film::Film;
use ptlab::film::nonfinite::NonfiniteCheck;
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, RenderProvenance};
use ptlab::resources::Usage;
use ptlab::sampler::registry::{self, AnySampler};
use ptlab::scene::{self, Scene, SceneDesc};
use ptlab::sched::AnyScheduler;
use ptlab::sched::{self, Orbit, Progress, RenderJob, SchedulerArgs};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (Mitsuba 3 XML).
    pub scene: PathBuf,
    /// Output EXR (f32, with provenance in the header).
    #[arg(short, long, default_value = "out.exr")]
    pub output: PathBuf,
    /// Samples per pixel (default: the scene's `sample_count`).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Resolution `WxH` (default: the scene's film).
    #[arg(long, value_parser = parse_res)]
    pub res: Option<(u32, u32)>,
    /// Sampler seed (default: the scene sampler's `seed` when `--sampler` is not given,
    /// else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override the integrator's `max_depth` (−1 = unbounded).
    #[arg(long, allow_hyphen_values = true)]
    pub max_depth: Option<i32>,
    /// Mitsuba-style parameter override `name=value` (repeatable), as `mitsuba -D`.
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub define: Vec<String>,
    /// Triangle acceleration structure: wide (ptlab's 8-wide SIMD BVH) or cwbvh (obvhs).
    /// The image may differ between backends only where a ray hits a shared edge.
    #[arg(long, default_value_t = ptlab::accel::Backend::default())]
    pub accel: ptlab::accel::Backend,
    /// Kernel form for the `path` integrator: scalar (one path at a time) or stream (a
    /// batch of paths a bounce at a time, each bounce's rays traced together). The image is
    /// the same bit for bit.
    #[arg(long, default_value_t = ptlab::kernel::KernelMode::default())]
    pub kernel: ptlab::kernel::KernelMode,
    /// With `--kernel stream`: the fewest samples (pixels × samples per pixel) one kernel
    /// call streams; a scheduler's smaller work units run the scalar loop, which has no
    /// per-call set-up. Same image for every value.
    #[arg(long, default_value_t = ptlab::kernel::STREAM_MIN_SAMPLES, value_name = "N")]
    pub stream_min_samples: u64,
    /// Sampler: independent, sobol, burley, stratified, halton, multijitter, orthogonal,
    /// ldsampler (`ptlab sampler list`). Default: the scene's `<sampler>` with its `seed`,
    /// `jitter` and `strength`, as Mitsuba renders it (provenance records which was used).
    #[arg(long)]
    pub sampler: Option<String>,
    /// Randomisation: sobol none|xor|cp|owen|owen-lk|owen-exact (default owen); halton
    /// none|permute-digits|owen.
    #[arg(long)]
    pub randomize: Option<String>,
    /// Per-pixel decorrelation of sobol: none|shuffle|zsobol (default shuffle).
    #[arg(long)]
    pub decorrelation: Option<String>,
    /// Which Sobol dimensions feed the kernel's: identity, offset:K, list:1,5,9 (1-based).
    #[arg(long)]
    pub dim_map: Option<String>,
    /// Also write an sRGB PNG preview.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Write run statistics (per-work-unit trace; format in docs/stats-format.md) as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Also write the per-pixel standard error of the mean as an EXR (from per-pixel sums
    /// of squares; exact for the independent sampler, indicative for QMC samplers).
    #[arg(long = "stderr")]
    pub stderr_out: Option<PathBuf>,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    /// Write the image even when more than 1e-3 of the samples (or any, in an otherwise
    /// black image) had NaN or infinite radiance; they are dropped either way
    /// (`ptlab::film::nonfinite`).
    #[arg(long)]
    pub allow_nonfinite: bool,
    /// Interactive (progressive) mode: `--frames` frames of 1 spp each.
    #[arg(long)]
    pub interactive: bool,
    /// Frames of the interactive mode (default: the spp).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Interactive mode: orbit the camera by this many degrees per frame (restarts
    /// accumulation every frame).
    #[arg(long, allow_hyphen_values = true)]
    pub orbit: Option<f32>,
    /// Checkpoint file written when the render is interrupted (SIGINT/SIGTERM) and by
    /// `--checkpoint-every` [default: <OUTPUT>.ckpt]. Removed once the render completes.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Also write the checkpoint every SECONDS (between sample passes; 0 = after every
    /// pass), so that even `kill -9` loses at most the passes since. mpi-master-worker:
    /// rank 0 saves its completed jobs this often (and when a worker dies).
    #[arg(long, value_name = "SECONDS")]
    pub checkpoint_every: Option<f64>,
    /// Continue the render saved in CHECKPOINT to the target spp; the command must describe
    /// the same job (scene, -D, sampler, seed, resolution, max depth, spp). The image is
    /// bit-identical to an uninterrupted render. Under mpiexec (mpi-master-worker, also
    /// the same --job) only the jobs the checkpoint lacks are rendered.
    #[arg(long, value_name = "CHECKPOINT")]
    pub resume: Option<PathBuf>,
    #[command(flatten)]
    pub sched: SchedulerArgs,
    #[command(flatten)]
    pub mpi: MpiArgs,
}

/// Options of the MPI schedulers (`--scheduler mpi-master-worker|mpi-static-rows`, build
/// with `--features mpi`).
#[derive(clap::Args, Clone, Debug)]
pub struct MpiArgs {
    /// MPI job shape: `rows:N`, `tile:WxH` or `guided[:MIN]` (ptlab's tail-aware list:
    /// one-row jobs, then partial rows shrinking to MIN pixels, default threads × task px, as
    /// OpenMP's schedule(guided)) (default: `rows:1` for `cyclesphi`, CyclesPhi's one-row
    /// jobs; `rows:4` for the other protocols).
    #[arg(long)]
    pub job: Option<String>,
    /// Master–worker protocol: `cyclesphi` (CyclesPhi's continuous Gatherv/Scatterv loop on
    /// a communication thread beside the renderer), `blocking-rounds` (rounds that wait for
    /// every job; formerly `rounds`) or `async` (request/reply).
    #[arg(long, default_value = "cyclesphi")]
    pub protocol: String,
    /// async: every worker holds one job in reserve.
    #[arg(long)]
    pub prefetch: bool,
    /// mpi-master-worker: pixels per rayon task inside a rank's job (default 1 for
    /// `cyclesphi`, CyclesPhi's `schedule(dynamic, 1)`; 16 for the other protocols). The
    /// image is the same for every value; `--job guided`'s default MIN is threads × N.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub task_px: Option<u32>,
    /// The master (rank 0) renders jobs too.
    #[arg(long)]
    pub master_renders: bool,
    /// Interactive MPI frames are gathered as f32, f16 or u8 (8-bit sRGB display pixels).
    #[arg(long, default_value = "f32")]
    pub frame_format: String,
    /// mpi-static-rows: which rows each rank renders — `interleaved` (row y on rank
    /// y mod ranks, CyclesPhi's "one row to one node") or `contiguous` (one band per rank).
    #[arg(long, default_value = "interleaved")]
    pub rows: String,
}

impl RenderArgs {
    /// Refuses a film dominated by non-finite samples unless `--allow-nonfinite`
    /// ([`NonfiniteCheck`]); called before any output is written.
    pub fn check_nonfinite(&self, film: &Film) -> Result<()> {
        if !self.allow_nonfinite {
            NonfiniteCheck::of(film).check()?;
        }
        Ok(())
    }

    /// Applies `--res` and `--max-depth` to a loaded scene.
    pub fn apply_overrides(&self, desc: &mut SceneDesc) {
        desc.apply_render_overrides(self.res, self.max_depth);
    }

    pub fn threads(&self) -> usize {
        self.threads.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
    }

    /// Builds the sampler the arguments name, or without `--sampler` the scene's own
    /// (`scene_sampler`: its `<sampler type>` and parameters; `--seed`, when given, still
    /// replaces the scene's seed).
    pub fn build_sampler(
        &self,
        scene_sampler: (&str, &ptlab::scene::SceneSamplerParams),
        spp: u32,
        width: u32,
        height: u32,
    ) -> Result<AnySampler> {
        let (name, params) = scene_sampler;
        let dim_map = self
            .dim_map
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(|e| anyhow::anyhow!("--dim-map: {e}"))?;
        let cfg = self
            .render_sampler(name, params, dim_map)
            .config(spp, [width, height]);
        Ok(registry::build(&cfg)?)
    }

    /// The library's sampler choice for these flags ([`registry::RenderSampler`]).
    fn render_sampler<'a>(
        &'a self,
        scene_sampler: &'a str,
        scene_params: &'a ptlab::scene::SceneSamplerParams,
        dim_map: Option<ptlab::sampler::sobol::DimensionMap>,
    ) -> registry::RenderSampler<'a> {
        registry::RenderSampler {
            sampler: self.sampler.as_deref(),
            seed: self.seed,
            scene_sampler,
            scene_params,
            randomize: self.randomize.as_deref(),
            decorrelation: self.decorrelation.as_deref(),
            dim_map,
        }
    }

    /// The sampler seed: `--seed`, else the scene sampler's `seed` when the scene's sampler
    /// is used, else 0.
    pub fn effective_seed(&self, scene_params: &ptlab::scene::SceneSamplerParams) -> u64 {
        self.render_sampler("", scene_params, None).seed()
    }

    /// Provenance common to every render path (scheduler, wall time, hashes filled later).
    pub fn provenance(
        &self,
        scene: &Scene,
        scene_hash: String,
        spp: u32,
        sampler: &AnySampler,
        seed: u64,
    ) -> RenderProvenance {
        RenderProvenance {
            scene: self.scene.display().to_string(),
            scene_hash,
            spp,
            spp_completed: spp,
            sampler: if self.sampler.is_none() {
                format!("{} (the scene's <sampler>)", sampler.describe())
            } else {
                sampler.describe()
            },
            seed,
            threads: self.threads(),
            ranks: 1,
            width: scene.camera().width,
            height: scene.camera().height,
            max_depth: scene.integrator().max_depth,
            git_commit: GIT_COMMIT.into(),
            crate_version: CRATE_VERSION.into(),
            accel: scene.accel().describe(),
            kernel: scene.kernel_mode().name().into(),
            ..Default::default()
        }
    }
}

struct Bar(Option<indicatif::ProgressBar>);

impl Progress for Bar {
    fn advance(&self, samples: u64) {
        if let Some(b) = &self.0 {
            b.inc(samples);
        }
    }
}

impl Bar {
    fn new(show: bool, total: u64) -> Bar {
        Bar(show.then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {percent:>3}% {elapsed_precise} ETA {eta_precise}",
                )
                .expect("valid template"),
            );
            b
        }))
    }
    fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

pub fn render(args: RenderArgs) -> Result<()> {
    if (args.interactive || args.sched.scheduler == "mpi-static-rows")
        && (args.checkpoint.is_some() || args.checkpoint_every.is_some() || args.resume.is_some())
    {
        bail!(
            "--checkpoint, --checkpoint-every and --resume apply to offline renders (a \
             shared-memory scheduler or mpi-master-worker; not --interactive, not \
             mpi-static-rows)"
        );
    }
    if args
        .checkpoint_every
        .is_some_and(|s| !(s >= 0.0 && s.is_finite()))
    {
        bail!("--checkpoint-every must be a finite number of seconds ≥ 0");
    }
    // Every output is probed before the scene is even loaded: a typo in a folder name
    // must not cost a render.
    for out in [
        Some(&args.output),
        args.stderr_out.as_ref(),
        args.png.as_ref(),
    ]
    .into_iter()
    .chain([args.stats.as_ref(), args.checkpoint.as_ref()])
    .flatten()
    {
        ptlab::film::check_writable(out)?;
    }
    if args.sched.scheduler.starts_with("mpi-") {
        #[cfg(feature = "mpi")]
        return super::mpi_render::mpi_render(args);
        #[cfg(not(feature = "mpi"))]
        bail!(
            "scheduler `{}` needs MPI: build with `cargo build --release --features mpi` (scripts/setup-mpi installs MPI)",
            args.sched.scheduler
        );
    }
    let scheduler = sched::build(&args.sched)?;
    let defines = parse_defines(&args.define)?;
    let t_load = Instant::now();
    let mut desc = scene::load(&args.scene, &defines)?;
    for w in &desc.warnings {
        eprintln!("warning: {w}");
    }
    let load_s = t_load.elapsed().as_secs_f64();
    args.apply_overrides(&mut desc);
    ptlab::film::check_memory(desc.film.width, desc.film.height)?;
    let spp = args.spp.unwrap_or(desc.spp);
    if spp == 0 {
        bail!("--spp must be at least 1");
    }
    let frames = args.frames.unwrap_or(spp);
    if args.interactive && frames == 0 {
        bail!("--frames must be at least 1");
    }
    if !args.interactive && (args.frames.is_some() || args.orbit.is_some()) {
        bail!("--frames and --orbit need --interactive");
    }
    let threads = args.threads();
    let (width, height) = (desc.film.width, desc.film.height);
    let scene_hash = format!("{:016x}", desc.content_hash);
    let tris = desc.triangle_count();
    let scene_sampler = (desc.sampler.clone(), desc.sampler_params.clone());
    let mut scene = Scene::build_with(desc, args.accel)?;
    scene.set_kernel_mode(args.kernel);
    scene.set_stream_min_samples(args.stream_min_samples);
    let total_spp = if args.interactive { frames } else { spp };
    let sampler = args.build_sampler(
        (&scene_sampler.0, &scene_sampler.1),
        total_spp,
        width,
        height,
    )?;
    ptlab::kernel::validate_job(&scene, &sampler, total_spp)?;

    let bar = Bar::new(
        !args.quiet && std::io::stderr().is_terminal(),
        width as u64 * height as u64 * total_spp as u64,
    );
    let mut film = Film::new(width, height);
    let seed = args.effective_seed(&scene_sampler.1);
    let mut prov = args.provenance(&scene, scene_hash, total_spp, &sampler, seed);
    let t = Instant::now();
    let summary;
    if args.interactive {
        let job = RenderJob {
            progress: &bar,
            ..RenderJob::new(&scene, &sampler, 0..spp, threads)
        };
        let stats = sched::render_interactive(
            &scheduler,
            &job,
            &mut film,
            frames,
            args.orbit.map(Orbit::per_frame),
        )?;
        bar.finish();
        prov.wall_s = t.elapsed().as_secs_f64();
        prov.scheduler = format!("{} (interactive, {frames} frames)", stats.scheduler);
        prov.spp = stats.final_spp;
        prov.spp_completed = stats.final_spp;
        prov.nonfinite = stats.kernel.nonfinite;
        prov.film_hash = format!("{:016x}", film.hash());
        args.check_nonfinite(&film)?;
        if let Some(p) = &args.stats {
            write_stats(p, &stats, &prov)?;
        }
        summary = format!(
            "{frames} frames, latency p50 {:.2} ms p95 {:.2} ms max {:.2} ms, {:.3} M samples/s",
            stats.latency_p50_ns as f64 * 1e-6,
            stats.latency_p95_ns as f64 * 1e-6,
            stats.latency_max_ns as f64 * 1e-6,
            stats.kernel.samples as f64 / prov.wall_s / 1e6
        );
    } else {
        return render_offline(
            args, &scheduler, &scene, &sampler, film, prov, &bar, tris, load_s,
        );
    }
    let aov = aov_pass(&scene, &sampler, prov.spp_completed, threads)?;
    write_images(
        &args.output,
        args.stderr_out.as_deref(),
        args.png.as_deref(),
        &film,
        &prov,
        aov.as_ref(),
    )?;
    if !args.quiet {
        eprintln!(
            "{}: {width}x{height}, {tris} triangles, {} threads, {}, load {load_s:.2} s, BVH {:.2} s, render {:.2} s, {summary}, {} non-finite samples dropped",
            args.output.display(),
            threads,
            prov.scheduler,
            scene.bvh_build_time().as_secs_f64(),
            prov.wall_s,
            prov.nonfinite
        );
    }
    Ok(())
}

/// Which signal stopped the render (0 = none) and the two stop flags of the job.
struct StopSignals {
    /// Set by the first signal: the pass in flight completes, no further pass starts.
    finish: Arc<AtomicBool>,
    /// Set by the second: the pass in flight is abandoned (and discarded).
    cancel: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

impl StopSignals {
    /// SIGINT and SIGTERM escalate, as Blender's and most renderers' Ctrl-C does: the
    /// first finishes the samples in flight (a pass lasts about a second) and stops, the
    /// second abandons the pass in flight (its samples are discarded so the film stays
    /// exact), the third exits at once with 128 + the signal, writing nothing. A thread
    /// counts the signals (signal_hook's iterator), so no code runs in the handler itself.
    fn install() -> Result<StopSignals> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = StopSignals {
            finish: Arc::new(AtomicBool::new(false)),
            cancel: Arc::new(AtomicBool::new(false)),
            signal: Arc::new(AtomicUsize::new(0)),
        };
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
        let (finish, cancel, signal) = (
            stop.finish.clone(),
            stop.cancel.clone(),
            stop.signal.clone(),
        );
        std::thread::Builder::new()
            .name("ptlab-signals".into())
            .spawn(move || {
                for (n, sig) in signals.forever().enumerate() {
                    signal.store(sig as usize, Ordering::SeqCst);
                    match n {
                        0 => finish.store(true, Ordering::SeqCst),
                        1 => cancel.store(true, Ordering::SeqCst),
                        _ => std::process::exit(128 + sig),
                    }
                }
            })?;
        Ok(stop)
    }

    fn name(&self) -> &'static str {
        match self.signal.load(Ordering::Relaxed) as i32 {
            signal_hook::consts::SIGINT => "SIGINT",
            signal_hook::consts::SIGTERM => "SIGTERM",
            _ => "a signal",
        }
    }
}

/// `<output>.ckpt`.
pub fn default_checkpoint(output: &Path) -> PathBuf {
    let mut s = output.as_os_str().to_owned();
    s.push(".ckpt");
    PathBuf::from(s)
}

/// The offline render: sample passes ([`ptlab::checkpoint`]) so that SIGINT/SIGTERM stop
/// at a pass boundary with an exact, resumable film; periodic and on-interrupt
/// checkpoints; `--resume`.
#[allow(clippy::too_many_arguments)]
fn render_offline(
    args: RenderArgs,
    scheduler: &AnyScheduler,
    scene: &Scene,
    sampler: &AnySampler,
    mut film: Film,
    mut prov: RenderProvenance,
    bar: &Bar,
    tris: usize,
    load_s: f64,
) -> Result<()> {
    let spp = prov.spp;
    let (width, height) = (film.width, film.height);
    let threads = args.threads();
    let identity = JobIdentity {
        scene_hash: prov.scene_hash.clone(),
        defines: args.define.clone(),
        sampler: prov.sampler.clone(),
        seed: prov.seed,
        width,
        height,
        max_depth: prov.max_depth,
        spp,
        crate_version: CRATE_VERSION.into(),
    };
    let ckpt_path = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| default_checkpoint(&args.output));
    let mut start = 0;
    if let Some(r) = &args.resume {
        let ck = Checkpoint::read(r)?;
        ck.check_identity(&identity, r)?;
        start = ck.spp_completed;
        film = ck.film;
        if !args.quiet {
            eprintln!("resuming {} at {start} of {spp} spp", r.display());
        }
    }
    if let Some(b) = &bar.0 {
        b.set_position(width as u64 * height as u64 * start as u64);
    }
    let stop = StopSignals::install()?;
    let job = RenderJob {
        progress: bar,
        cancel: Some(&stop.cancel),
        finish: Some(&stop.finish),
        ..RenderJob::new(scene, sampler, start..spp, threads)
    };
    // Passes of about a second bound the work an interrupt discards; a shorter
    // checkpoint period asks for shorter passes so that it can be kept.
    let pass_secs = match args.checkpoint_every {
        Some(e) if e > 0.0 => e.min(1.0),
        _ => 1.0,
    };
    let mut plan = PassPlan::new(pass_secs);
    let mut last_ckpt = Instant::now();
    let mut wrote_ckpt = false;
    let usage0 = Usage::now();
    let t = Instant::now();
    let report = render_passes(scheduler, &job, &mut film, &mut plan, |film, done| {
        if let Some(every) = args.checkpoint_every
            && done < spp
            && last_ckpt.elapsed().as_secs_f64() >= every
        {
            Checkpoint::write_parts(&ckpt_path, &identity, done, film)?;
            last_ckpt = Instant::now();
            wrote_ckpt = true;
        }
        Ok(())
    })?;
    bar.finish();
    prov.wall_s = t.elapsed().as_secs_f64();
    let usage1 = Usage::now();
    let res = ResourceReport::new(tris, load_s, scene, prov.wall_s, usage0, usage1);
    prov.scheduler = report.stats.as_ref().map_or_else(
        || sched::Scheduler::name(scheduler),
        |s| s.scheduler.clone(),
    );
    prov.spp_completed = report.spp_completed;
    prov.nonfinite = film.dropped();
    prov.film_hash = format!("{:016x}", film.hash());
    args.check_nonfinite(&film)?;
    if let (Some(p), Some(stats)) = (&args.stats, &report.stats) {
        let s = stats.summary();
        write_stats(
            p,
            serde_json::json!({"format": "ptlab-run-stats/1", "summary": s, "run": stats, "resources": res}),
            &prov,
        )?;
    }
    let aov = aov_pass(scene, sampler, prov.spp_completed, threads)?;
    write_images(
        &args.output,
        args.stderr_out.as_deref(),
        args.png.as_deref(),
        &film,
        &prov,
        aov.as_ref(),
    )?;
    if report.cancelled {
        Checkpoint::write_parts(&ckpt_path, &identity, report.spp_completed, &film)?;
        let sig = stop.signal.load(Ordering::Relaxed) as i32;
        eprintln!(
            "interrupted by {}: wrote {} with {} of {spp} spp completed ({}) and \
             checkpoint {}; continue with the same command plus `--resume {}`",
            stop.name(),
            args.output.display(),
            report.spp_completed,
            if report.discarded_pass {
                "the pass in flight was discarded"
            } else {
                "the pass in flight was finished"
            },
            ckpt_path.display(),
            ckpt_path.display()
        );
        std::process::exit(if sig > 0 { 128 + sig } else { 130 });
    }
    // The job is complete: a checkpoint of it (written by this run, or the one resumed
    // from at the same path) is stale and could only mislead.
    if wrote_ckpt || args.resume.as_deref() == Some(ckpt_path.as_path()) {
        std::fs::remove_file(&ckpt_path).map_err(|e| {
            anyhow::anyhow!("{}: cannot remove the checkpoint: {e}", ckpt_path.display())
        })?;
    }
    if !args.quiet {
        let (rate, rays, imb) = report.stats.as_ref().map_or((0.0, 0.0, 1.0), |s| {
            (
                s.kernel.samples as f64 / prov.wall_s / 1e6,
                s.kernel.total_rays() as f64 / prov.wall_s / 1e6,
                s.imbalance(),
            )
        });
        eprintln!(
            "{}: {width}x{height}, {tris} triangles, {threads} threads, {}, {}, render {:.2} s (CPU {:.2} s), {spp} spp{} in {} passes, {rate:.3} M samples/s, {rays:.2} M rays/s, imbalance {imb:.3}, {} non-finite samples dropped",
            args.output.display(),
            prov.scheduler,
            res.scale_summary(),
            prov.wall_s,
            res.render_cpu_s,
            if start > 0 {
                format!(" (resumed at {start})")
            } else {
                String::new()
            },
            report.passes,
            prov.nonfinite
        );
    }
    Ok(())
}

/// Load, build and memory cost of a render, absolute and per million triangles (issue #9:
/// "scale with the work"), written to the summary line and `--stats` (`resources`).
#[derive(serde::Serialize)]
struct ResourceReport {
    triangles: usize,
    load_s: f64,
    bvh_s: f64,
    /// Acceleration backend (`Accel::describe`) and the heap bytes its structure holds.
    accel: String,
    accel_bytes: usize,
    /// Kernel form (`scalar` / `stream`).
    kernel: String,
    /// Peak resident set of the whole process (scene, BVH, film), bytes.
    peak_rss_bytes: u64,
    render_wall_s: f64,
    /// CPU seconds (all threads) spent in the render call: the denominator of the peer
    /// harness's samples per CPU-second.
    render_cpu_s: f64,
    load_s_per_mtri: f64,
    bvh_s_per_mtri: f64,
    peak_rss_mib_per_mtri: f64,
}

impl ResourceReport {
    fn new(
        tris: usize,
        load_s: f64,
        scene: &Scene,
        render_wall_s: f64,
        before: Usage,
        after: Usage,
    ) -> Self {
        let mtri = tris as f64 / 1e6;
        let per = |v: f64| if tris > 0 { v / mtri } else { f64::NAN };
        let bvh_s = scene.bvh_build_time().as_secs_f64();
        let peak = after.peak_rss_bytes;
        ResourceReport {
            triangles: tris,
            load_s,
            bvh_s,
            accel: scene.accel().describe(),
            accel_bytes: scene.accel().memory_bytes(),
            kernel: scene.kernel_mode().name().into(),
            peak_rss_bytes: peak,
            render_wall_s,
            render_cpu_s: after.cpu_s - before.cpu_s,
            load_s_per_mtri: per(load_s),
            bvh_s_per_mtri: per(bvh_s),
            peak_rss_mib_per_mtri: per(peak as f64 / (1u64 << 20) as f64),
        }
    }

    /// `load … s, BVH … s, peak RSS … MiB`, with per-million-triangle figures for meshes of
    /// at least 10 k triangles (below that the fixed costs dominate and the ratio misleads).
    fn scale_summary(&self) -> String {
        let rss = self.peak_rss_bytes as f64 / (1u64 << 20) as f64;
        let mut s = format!(
            "load {:.2} s, BVH {:.2} s ({}, {:.0} MiB), peak RSS {rss:.0} MiB",
            self.load_s,
            self.bvh_s,
            self.accel,
            self.accel_bytes as f64 / (1u64 << 20) as f64
        );
        if self.triangles >= 10_000 {
            s += &format!(
                " (per M triangles: load {:.2} s, BVH {:.2} s, {:.0} MiB)",
                self.load_s_per_mtri, self.bvh_s_per_mtri, self.peak_rss_mib_per_mtri
            );
        }
        s
    }
}
