//! Selecting a scheduler by name: the CLI arguments (`SchedulerArgs`, flattened into
//! `ptlab render` by `#[command(flatten)]`), [`build`] and [`AnyScheduler`].
//!
//! Parameters are optional on the command line so that one that does not apply to the
//! chosen scheduler (say `--chunk` with `tile-stack`) is an error rather than silently
//! ignored; each scheduler's defaults are listed in [`SCHEDULER_HELP`].
//!
//! Wiring into a CLI takes a few lines:
//!
//! ```no_run
//! # use ptlab::sched::{RenderJob, Scheduler, SchedulerArgs, Orbit, build, render_interactive};
//! #[derive(clap::Parser)]
//! struct Render {
//!     #[command(flatten)]
//!     sched: SchedulerArgs,
//!     #[arg(long)]
//!     interactive: bool,
//!     #[arg(long, default_value_t = 16)]
//!     frames: u32,
//!     #[arg(long)]
//!     orbit: Option<f32>,
//! }
//! # fn f(args: Render, scene: &ptlab::scene::Scene, sampler: &ptlab::sampler::Independent,
//! #      progress: &dyn ptlab::sched::Progress) -> ptlab::Result<()> {
//! let sched = build(&args.sched)?;
//! let job = RenderJob { progress, ..RenderJob::new(scene, sampler, 0..16, 2) };
//! let mut film = ptlab::film::Film::new(scene.camera().width, scene.camera().height);
//! if args.interactive {
//!     let orbit = args.orbit.map(Orbit::per_frame);
//!     let stats = render_interactive(&sched, &job, &mut film, args.frames, orbit)?;
//!     stats.write_json("stats.json".as_ref())?;
//! } else {
//!     let stats = sched.render(&job, &mut film)?;
//!     stats.write_json("stats.json".as_ref())?;
//! }
//! # Ok(()) }
//! ```

use super::{
    Assign, BalancedRows, DynamicPixels, DynamicRows, RenderJob, RunStats, Scheduler, StaticRows,
    StaticTiles, TileOrder, TileSize, TileStack, WorkStealing,
};
use crate::film::Film;
use crate::sampler::Sampler;
use serde::Serialize;

/// `--scheduler` help: every scheduler with its parameters and defaults.
pub const SCHEDULER_HELP: &str = "\
Work distribution policy (the image is bit-identical under every one).

  static-tiles    tiles assigned to threads up front, no balancing
                  [--tile WxH (32x32)] [--assign block|cyclic (block)]
  static-rows     one contiguous band of rows per thread (CyclesPhi's static split)
  dynamic-rows    rows handed out in chunks, OpenMP schedule(dynamic, N) on rayon
                  [--chunk N rows (1)]
  dynamic-pixels  pixels handed out in chunks, CyclesPhi's per-pixel OpenMP loop
                  [--chunk N pixels, 1..256 (1)]
  tile-stack      std threads popping tiles from one shared stack (Cycles' pthreads)
                  [--tile WxH (32x32)] [--order scanline|spiral|hilbert (hilbert)]
  work-stealing   rayon::join over a recursive split of the image
                  [--min-split N pixels per leaf side (16)]
  balanced-rows   pilot pass times every row, then equal-cost bands, one per thread
                  [--pilot-spp N (1)]";

/// Scheduler selection on the command line.
#[derive(clap::Args, Clone, Debug, Default, Serialize)]
pub struct SchedulerArgs {
    /// Work distribution policy: static-tiles, static-rows, dynamic-rows, dynamic-pixels,
    /// tile-stack, work-stealing, balanced-rows.
    #[arg(long, default_value = "dynamic-rows", long_help = SCHEDULER_HELP)]
    pub scheduler: String,
    /// Rows (dynamic-rows, default 1) or pixels (dynamic-pixels, 1..256, default 1) per task.
    #[arg(long, value_name = "N")]
    pub chunk: Option<u32>,
    /// static-tiles: tiles dealt in contiguous blocks or round-robin [default: block].
    #[arg(long, value_enum)]
    pub assign: Option<Assign>,
    /// static-tiles, tile-stack: tile size in pixels, WxH or N [default: 32x32].
    #[arg(long, value_name = "WxH")]
    pub tile: Option<TileSize>,
    /// tile-stack: order tiles are popped in [default: hilbert].
    #[arg(long, value_enum)]
    pub order: Option<TileOrder>,
    /// balanced-rows: samples per pixel of the timing pilot [default: 1].
    #[arg(long, value_name = "N")]
    pub pilot_spp: Option<u32>,
    /// work-stealing: stop splitting at N×N pixels [default: 16].
    #[arg(long, value_name = "N")]
    pub min_split: Option<u32>,
}

impl SchedulerArgs {
    /// Arguments selecting `name` with every parameter at its default.
    pub fn named(name: &str) -> Self {
        SchedulerArgs {
            scheduler: name.into(),
            ..Default::default()
        }
    }

    /// The arguments a `ptlab render` command line spells after `--scheduler`, as one
    /// string (`"tile-stack --tile 16 --order spiral"`), parsed by these same clap
    /// definitions (the Python module's `scheduler=` argument).
    pub fn from_spec(spec: &str) -> crate::Result<Self> {
        use clap::Parser;
        #[derive(Parser)]
        #[command(name = "scheduler", no_binary_name = true)]
        struct P {
            #[command(flatten)]
            s: SchedulerArgs,
        }
        let mut words = spec.split_whitespace();
        let name = words
            .next()
            .ok_or_else(|| crate::Error::Invalid("empty scheduler".into()))?;
        let argv = ["--scheduler", name].into_iter().chain(words);
        P::try_parse_from(argv)
            .map(|p| p.s)
            .map_err(|e| crate::Error::Invalid(format!("scheduler `{spec}`: {}", e.render())))
    }
}

/// Every scheduler, by name, with a one-line description.
pub fn list() -> Vec<(&'static str, &'static str)> {
    vec![
        (
            "static-tiles",
            "tiles assigned to threads up front (block or cyclic), no balancing",
        ),
        (
            "static-rows",
            "one contiguous band of rows per thread (CyclesPhi's static split)",
        ),
        (
            "dynamic-rows",
            "rows handed out in chunks: OpenMP schedule(dynamic, N) on rayon",
        ),
        (
            "dynamic-pixels",
            "pixels handed out in chunks of 1..256: CyclesPhi's OpenMP pixel loop",
        ),
        (
            "tile-stack",
            "std threads popping tiles from one shared stack: Cycles' pthread design",
        ),
        (
            "work-stealing",
            "rayon::join over a recursive split of the image (Blumofe & Leiserson)",
        ),
        (
            "balanced-rows",
            "pilot-timed rows cut into equal-cost bands (CLIENT_MPI_LOAD_BALANCING_LINES)",
        ),
    ]
}

/// Any of the schedulers, chosen at run time.
#[derive(Clone, Copy, Debug)]
pub enum AnyScheduler {
    StaticTiles(StaticTiles),
    StaticRows(StaticRows),
    DynamicRows(DynamicRows),
    DynamicPixels(DynamicPixels),
    TileStack(TileStack),
    WorkStealing(WorkStealing),
    BalancedRows(BalancedRows),
}

impl Scheduler for AnyScheduler {
    fn name(&self) -> String {
        match self {
            AnyScheduler::StaticTiles(s) => s.name(),
            AnyScheduler::StaticRows(s) => s.name(),
            AnyScheduler::DynamicRows(s) => s.name(),
            AnyScheduler::DynamicPixels(s) => s.name(),
            AnyScheduler::TileStack(s) => s.name(),
            AnyScheduler::WorkStealing(s) => s.name(),
            AnyScheduler::BalancedRows(s) => s.name(),
        }
    }

    fn render<S: Sampler + ?Sized>(
        &self,
        job: &RenderJob<'_, S>,
        film: &mut Film,
    ) -> crate::Result<RunStats> {
        match self {
            AnyScheduler::StaticTiles(s) => s.render(job, film),
            AnyScheduler::StaticRows(s) => s.render(job, film),
            AnyScheduler::DynamicRows(s) => s.render(job, film),
            AnyScheduler::DynamicPixels(s) => s.render(job, film),
            AnyScheduler::TileStack(s) => s.render(job, film),
            AnyScheduler::WorkStealing(s) => s.render(job, film),
            AnyScheduler::BalancedRows(s) => s.render(job, film),
        }
    }
}

impl AnyScheduler {
    /// Whether the scheduler runs on a rayon pool (so a reused [`RenderJob::pool`] helps).
    pub fn uses_rayon(&self) -> bool {
        matches!(
            self,
            AnyScheduler::DynamicRows(_)
                | AnyScheduler::DynamicPixels(_)
                | AnyScheduler::WorkStealing(_)
        )
    }
}

/// Builds the scheduler `args` select, or a clear error naming the bad name or parameter.
pub fn build(args: &SchedulerArgs) -> crate::Result<AnyScheduler> {
    let name = args.scheduler.trim();
    let given: [(&str, bool); 6] = [
        ("--chunk", args.chunk.is_some()),
        ("--assign", args.assign.is_some()),
        ("--tile", args.tile.is_some()),
        ("--order", args.order.is_some()),
        ("--pilot-spp", args.pilot_spp.is_some()),
        ("--min-split", args.min_split.is_some()),
    ];
    let takes: &[&str] = match name {
        "static-tiles" => &["--tile", "--assign"],
        "static-rows" => &[],
        "dynamic-rows" | "dynamic-pixels" => &["--chunk"],
        "tile-stack" => &["--tile", "--order"],
        "work-stealing" => &["--min-split"],
        "balanced-rows" => &["--pilot-spp"],
        other if other.starts_with("mpi-") => {
            return Err(crate::Error::Invalid(format!(
                "`{other}` is an MPI scheduler: it runs through `sched::mpi` (feature `mpi`), \
                 not `sched::build`"
            )));
        }
        other => {
            let names: Vec<&str> = list().iter().map(|(n, _)| *n).collect();
            return Err(crate::Error::Invalid(format!(
                "unknown scheduler `{other}`; known: {}",
                names.join(", ")
            )));
        }
    };
    if let Some((flag, _)) = given.iter().find(|(f, g)| *g && !takes.contains(f)) {
        return Err(crate::Error::Invalid(format!(
            "{flag} does not apply to scheduler `{name}`{}",
            if takes.is_empty() {
                " (it takes no parameters)".to_string()
            } else {
                format!(" (it takes {})", takes.join(", "))
            }
        )));
    }
    let positive = |flag: &str, v: Option<u32>, default: u32| -> crate::Result<u32> {
        match v {
            Some(0) => Err(crate::Error::Invalid(format!(
                "{flag} must be at least 1 for scheduler `{name}`"
            ))),
            Some(v) => Ok(v),
            None => Ok(default),
        }
    };
    Ok(match name {
        "static-tiles" => AnyScheduler::StaticTiles(StaticTiles {
            tile: args.tile.unwrap_or_default(),
            assign: args.assign.unwrap_or_default(),
        }),
        "static-rows" => AnyScheduler::StaticRows(StaticRows),
        "dynamic-rows" => AnyScheduler::DynamicRows(DynamicRows {
            chunk: positive("--chunk", args.chunk, 1)?,
        }),
        "dynamic-pixels" => {
            AnyScheduler::DynamicPixels(DynamicPixels::new(args.chunk.unwrap_or(1))?)
        }
        "tile-stack" => AnyScheduler::TileStack(TileStack {
            tile: args.tile.unwrap_or_default(),
            order: args.order.unwrap_or_default(),
        }),
        "work-stealing" => AnyScheduler::WorkStealing(WorkStealing {
            min_split: positive("--min-split", args.min_split, 16)?,
        }),
        "balanced-rows" => AnyScheduler::BalancedRows(BalancedRows {
            pilot_spp: positive("--pilot-spp", args.pilot_spp, 1)?,
        }),
        _ => unreachable!("names were checked above"),
    })
}

/// Builds the scheduler `args` select and renders `job` into `film` with it.
pub fn run_render<S: Sampler + ?Sized>(
    args: &SchedulerArgs,
    job: &RenderJob<'_, S>,
    film: &mut Film,
) -> crate::Result<RunStats> {
    build(args)?.render(job, film)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        sched: SchedulerArgs,
    }

    fn parse(args: &[&str]) -> SchedulerArgs {
        Cli::try_parse_from(std::iter::once("ptlab").chain(args.iter().copied()))
            .unwrap()
            .sched
    }

    /// A one-string spec (the Python module's `scheduler=`) means what the same words mean
    /// on the `ptlab render` command line; bad specs are `Invalid` naming the spec.
    #[test]
    fn spec_strings_parse_as_the_command_line() {
        let words = ["tile-stack", "--tile", "16", "--order", "spiral"];
        let from_cli = parse(&[
            "--scheduler",
            words[0],
            words[1],
            words[2],
            words[3],
            words[4],
        ]);
        let from_spec = SchedulerArgs::from_spec(&words.join(" ")).unwrap();
        assert_eq!(
            serde_json::to_value(&from_spec).unwrap(),
            serde_json::to_value(&from_cli).unwrap()
        );
        assert_eq!(
            SchedulerArgs::from_spec("  dynamic-rows ")
                .unwrap()
                .scheduler,
            "dynamic-rows"
        );
        for bad in [
            "",
            "dynamic-rows --tiles 4",
            "static-tiles --assign sideways",
        ] {
            match SchedulerArgs::from_spec(bad) {
                Err(crate::Error::Invalid(m)) => assert!(m.contains("scheduler"), "{m}"),
                other => panic!("{bad:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn every_listed_scheduler_builds_and_is_in_the_help() {
        for (name, _) in list() {
            let s = build(&SchedulerArgs::named(name)).unwrap();
            assert!(s.name().starts_with(name), "{} vs {name}", s.name());
            assert!(SCHEDULER_HELP.contains(name), "{name} missing from --help");
        }
        assert!(matches!(
            build(&parse(&[])).unwrap(),
            AnyScheduler::DynamicRows(DynamicRows { chunk: 1 })
        ));
    }

    #[test]
    fn cli_parameters_reach_the_scheduler() {
        let s = build(&parse(&[
            "--scheduler",
            "tile-stack",
            "--tile",
            "16x8",
            "--order",
            "spiral",
        ]))
        .unwrap();
        assert_eq!(s.name(), "tile-stack(tile=16x8,order=spiral)");
        let s = build(&parse(&[
            "--scheduler",
            "static-tiles",
            "--assign",
            "cyclic",
        ]))
        .unwrap();
        assert_eq!(s.name(), "static-tiles(tile=32x32,assign=cyclic)");
        let s = build(&parse(&["--scheduler", "dynamic-pixels", "--chunk", "64"])).unwrap();
        assert_eq!(s.name(), "dynamic-pixels(chunk=64)");
        let s = build(&parse(&[
            "--scheduler",
            "balanced-rows",
            "--pilot-spp",
            "2",
        ]))
        .unwrap();
        assert_eq!(s.name(), "balanced-rows(pilot-spp=2)");
        let s = build(&parse(&[
            "--scheduler",
            "work-stealing",
            "--min-split",
            "8",
        ]))
        .unwrap();
        assert_eq!(s.name(), "work-stealing(min-split=8)");
    }

    #[test]
    fn bad_names_and_parameters_are_clear_errors() {
        let e = build(&SchedulerArgs::named("dynamic-row"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown scheduler `dynamic-row`") && e.contains("tile-stack"),
            "{e}"
        );
        let e = build(&SchedulerArgs::named("mpi-static-rows"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("sched::mpi"), "{e}");
        let e = build(&parse(&["--scheduler", "tile-stack", "--chunk", "4"]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--chunk does not apply") && e.contains("--tile"),
            "{e}"
        );
        let e = build(&parse(&["--scheduler", "dynamic-pixels", "--chunk", "512"]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1…256"), "{e}");
        assert!(build(&parse(&["--scheduler", "dynamic-rows", "--chunk", "0"])).is_err());
        assert!(
            build(&parse(&[
                "--scheduler",
                "balanced-rows",
                "--pilot-spp",
                "0"
            ]))
            .is_err()
        );
        assert!(Cli::try_parse_from(["ptlab", "--tile", "3y4"]).is_err());
        assert!(Cli::try_parse_from(["ptlab", "--order", "zigzag"]).is_err());
    }
}
