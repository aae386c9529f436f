//! `sched-bench`: every scheduler on one scene at 1 and 2 (or `--threads`) threads,
//! measuring wall time, load imbalance, scheduling overhead and throughput, written as
//! CSV (one row per scheduler × threads × repeat) with provenance columns. Each run's
//! image hash is recorded and must agree across all runs — the determinism contract is
//! checked on the benchmark's own scene too.
//!
//! ```text
//! cargo run --release --bin sched-bench -- --scene data/scenes/large-mesh/scene.xml \
//!     --spp 4 --threads 1,2 --out reports/results/sched-bench/large-mesh.csv
//! cargo run --release --bin sched-bench -- --builtin box --res 128x128
//! ```

#[path = "../tests/common/sched_scenes.rs"]
mod sched_scenes;

use anyhow::{Context, Result, bail};
use clap::Parser;
use ptlab::film::Film;
use ptlab::provenance::{CRATE_VERSION, GIT_COMMIT, Machine};
use ptlab::sampler::registry::SamplerConfig;
use ptlab::scene::{Scene, SceneDesc};
use ptlab::sched::{AnyScheduler, RenderJob, Scheduler, SchedulerArgs, build};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "sched-bench",
    about = "Wall time, imbalance and overhead of every scheduler"
)]
struct Args {
    /// Mitsuba XML scene (loaded with `ptlab::scene::load`).
    #[arg(long, conflicts_with = "builtin")]
    scene: Option<PathBuf>,
    /// A programmatic scene instead: `box` (Cornell-like) or `spheres` (sky, varying cost).
    #[arg(long, default_value = "box")]
    builtin: String,
    /// Override the resolution, WxH.
    #[arg(long)]
    res: Option<String>,
    #[arg(long, default_value_t = 4)]
    spp: u32,
    /// Thread counts, comma separated.
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    threads: Vec<usize>,
    /// Timed repeats per configuration (after one untimed warm-up render per scene).
    #[arg(long, default_value_t = 1)]
    repeats: u32,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sampler (any name of `ptlab::sampler::registry`, at its defaults).
    #[arg(long, default_value = "independent")]
    sampler: String,
    /// CSV output.
    #[arg(long, default_value = "reports/results/sched-bench/sched-bench.csv")]
    out: PathBuf,
    /// Also write every run's full per-unit statistics JSON into this directory.
    #[arg(long)]
    stats_dir: Option<PathBuf>,
}

/// The configurations compared: every scheduler at its defaults plus the unit sizes the
/// CyclesPhi comparison turns on.
fn configurations() -> Result<Vec<AnyScheduler>> {
    let mut v = Vec::new();
    let mut add = |name: &str, f: &dyn Fn(&mut SchedulerArgs)| -> Result<()> {
        let mut a = SchedulerArgs::named(name);
        f(&mut a);
        v.push(build(&a)?);
        Ok(())
    };
    add("static-tiles", &|a| {
        a.assign = Some(ptlab::sched::Assign::Block)
    })?;
    add("static-tiles", &|a| {
        a.assign = Some(ptlab::sched::Assign::Cyclic)
    })?;
    add("static-rows", &|_| {})?;
    add("dynamic-rows", &|a| a.chunk = Some(1))?;
    add("dynamic-rows", &|a| a.chunk = Some(16))?;
    add("dynamic-pixels", &|a| a.chunk = Some(1))?;
    add("dynamic-pixels", &|a| a.chunk = Some(256))?;
    for order in [
        ptlab::sched::TileOrder::Scanline,
        ptlab::sched::TileOrder::Spiral,
        ptlab::sched::TileOrder::Hilbert,
    ] {
        add("tile-stack", &|a| a.order = Some(order))?;
    }
    add("tile-stack", &|a| {
        a.tile = Some(ptlab::sched::TileSize { w: 128, h: 128 })
    })?;
    add("work-stealing", &|_| {})?;
    add("balanced-rows", &|_| {})?;
    Ok(v)
}

fn scene_desc(args: &Args) -> Result<(String, SceneDesc)> {
    let mut desc = match &args.scene {
        Some(p) => (
            p.display().to_string(),
            ptlab::scene::load(p, &[]).with_context(|| format!("loading {}", p.display()))?,
        ),
        None => {
            let d = match args.builtin.as_str() {
                "box" => sched_scenes::box_scene(128, 128),
                "spheres" => sched_scenes::spheres_scene(128, 128),
                other => bail!("unknown builtin scene `{other}` (box, spheres)"),
            };
            (format!("builtin:{}", args.builtin), d)
        }
    };
    if let Some(r) = &args.res {
        let (w, h) = r
            .split_once('x')
            .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
            .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0)
            .with_context(|| format!("--res `{r}`: expected WxH"))?;
        desc.1.film.width = w;
        desc.1.film.height = h;
        desc.1.camera.width = w;
        desc.1.camera.height = h;
    }
    Ok(desc)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (scene_name, desc) = scene_desc(&args)?;
    let scene_hash = format!("{:016x}", desc.content_hash);
    let (w, h) = (desc.film.width, desc.film.height);
    let scene = Scene::build(desc)?;
    let sampler = ptlab::sampler::registry::build(&SamplerConfig {
        seed: args.seed,
        spp: args.spp as u64,
        resolution: None,
        ..SamplerConfig::named(&args.sampler)
    })?;
    let sampler_desc = sampler.describe();
    let machine = Machine::detect();
    let configs = configurations()?;

    // Warm-up: page in the scene and the code once, untimed.
    let mut film = Film::new(w, h);
    configs[0].render(&RenderJob::new(&scene, &sampler, 0..1, 1), &mut film)?;

    if let Some(parent) = args.out.parent() {
        std::fs::create_dir_all(parent).map_err(|e| ptlab::Error::io(parent, e))?;
    }
    if let Some(d) = &args.stats_dir {
        std::fs::create_dir_all(d).map_err(|e| ptlab::Error::io(d, e))?;
    }
    let mut rows: Vec<Vec<String>> = Vec::new();
    let mut image_hash: Option<u64> = None;
    let mut best: std::collections::BTreeMap<usize, f64> = Default::default();
    let mut results = Vec::new();
    for &threads in &args.threads {
        for sched in &configs {
            for rep in 0..args.repeats {
                let mut film = Film::new(w, h);
                let job = RenderJob::new(&scene, &sampler, 0..args.spp, threads);
                let stats = sched.render(&job, &mut film)?;
                let hash = film.hash();
                match image_hash {
                    None => image_hash = Some(hash),
                    Some(h0) if h0 != hash => bail!(
                        "determinism violated: {} at {threads} threads gave image {hash:016x}, \
                         earlier runs {h0:016x}",
                        sched.name()
                    ),
                    _ => {}
                }
                let m = stats.summary();
                let wall = stats.wall_seconds();
                let b = best.entry(threads).or_insert(f64::INFINITY);
                *b = b.min(wall);
                eprintln!(
                    "{:<44} {threads}t  wall {:>8.3} s  imbalance {:.3}  overhead {:>5.1} %  {:.3} M samples/s",
                    sched.name(),
                    wall,
                    m.imbalance,
                    100.0 * m.overhead_fraction,
                    m.samples_per_s * 1e-6
                );
                if let Some(d) = &args.stats_dir {
                    let file = format!(
                        "{}-{threads}t-{rep}.json",
                        sched.name().replace(['(', ')', ',', '='], "_")
                    );
                    stats.write_json(&d.join(file))?;
                }
                results.push((sched.name(), threads, rep, wall, m, hash));
            }
        }
    }
    for (name, threads, rep, wall, m, hash) in results {
        rows.push(vec![
            scene_name.clone(),
            scene_hash.clone(),
            format!("{w}x{h}"),
            args.spp.to_string(),
            sampler_desc.clone(),
            name,
            threads.to_string(),
            rep.to_string(),
            format!("{wall:.6}"),
            format!("{:.4}", wall / best[&threads]),
            format!("{:.4}", m.imbalance),
            format!("{:.6}", m.overhead_ns as f64 * 1e-9),
            format!("{:.4}", m.overhead_fraction),
            format!("{:.6}", m.pilot_ns as f64 * 1e-9),
            m.units.to_string(),
            format!("{:.0}", m.samples_per_s),
            format!("{:.0}", m.rays_per_s),
            format!("{hash:016x}"),
            GIT_COMMIT.to_string(),
            CRATE_VERSION.to_string(),
            machine.cpu_model.clone(),
            machine.cores.to_string(),
        ]);
    }
    let header = [
        "scene",
        "scene_hash",
        "resolution",
        "spp",
        "sampler",
        "scheduler",
        "threads",
        "repeat",
        "wall_s",
        "wall_rel_best",
        "imbalance",
        "overhead_s",
        "overhead_fraction",
        "pilot_s",
        "units",
        "samples_per_s",
        "rays_per_s",
        "image_hash",
        "git_commit",
        "crate_version",
        "cpu",
        "cores",
    ];
    ptlab::film::write_atomic(&args.out, |tmp| {
        let mut wtr = csv::Writer::from_path(tmp)
            .map_err(|e| ptlab::Error::Invalid(format!("{}: {e}", tmp.display())))?;
        let csv_err = |e: csv::Error| ptlab::Error::Invalid(format!("{}: {e}", tmp.display()));
        wtr.write_record(header).map_err(csv_err)?;
        for r in &rows {
            wtr.write_record(r).map_err(csv_err)?;
        }
        wtr.flush().map_err(|e| ptlab::Error::io(tmp, e))
    })?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
