//! `ptlab` — render Mitsuba 3 scenes with pluggable samplers and schedulers.

mod cli;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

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
    Render(Box<cli::render::RenderArgs>),
    /// Compare a render against a reference: MSE, relMSE, MAPE, SMAPE, noise-floor-corrected
    /// MSE, z-scores, image-mean differences. `--json` keys: mse, rmse, relmse, mape, smape,
    /// mse_corrected, mean_diff, mean_diff_se, z_frac_gt3, z_frac_gt5, pixels (plus
    /// mean_test, mean_ref, block_frac_gt4, block_z_max).
    Compare(cli::compare::CompareArgs),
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

fn main() {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Render(a) => cli::render::render(*a),
        Command::Compare(a) => cli::compare::compare(a),
        Command::Sampler(c) => ptlab::sampler::tools::run(&c, &mut std::io::stdout().lock()),
        Command::Info { scene, define } => cli::info::info(&scene, &define),
    };
    if let Err(e) = r {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
