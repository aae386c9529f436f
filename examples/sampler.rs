//! `ptlab sampler …` without the main binary: the same subcommands, for use before (and
//! beside) the CLI wiring, e.g.
//! `cargo run --release --example sampler -- check --property a --dims 1..1200`.

use clap::Parser;
use ptlab::sampler::tools::{SamplerCommand, run};

#[derive(Parser)]
#[command(name = "sampler", about = "ptlab's point-set tools")]
struct Cli {
    #[command(subcommand)]
    cmd: SamplerCommand,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    run(&cli.cmd, &mut out)
}
