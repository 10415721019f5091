//! Command-line parsing and dispatch (the contract in `spec/cli.md`).

mod bake;
mod drape;
mod inspect;
mod mannequin;
mod scene_args;
mod stress;

use clap::{Parser, Subcommand};
pub use scene_args::SceneArgs;

/// Interactive virtual try-on with image-space continuous cloth–body collision.
#[derive(Debug, Parser)]
#[command(name = "tryon", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Drape a garment on an avatar headlessly and report timings and accuracy.
    Drape(drape::DrapeArgs),
    /// Bake the four body maps (front/back depth and normal) to PNG files.
    Bake(bake::BakeArgs),
    /// Facts about an avatar mesh or a sewing pattern, as JSON.
    Inspect(inspect::InspectArgs),
    /// Generate the parametric default mannequin from measurements.
    MakeMannequin(mannequin::MannequinArgs),
    /// The numerical stability suite.
    Stress(stress::StressArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => anyhow::bail!("the viewer is not built yet: use `tryon drape --help`"),
        Some(Command::Drape(a)) => drape::run(a),
        Some(Command::Bake(a)) => bake::run(a),
        Some(Command::Inspect(a)) => inspect::run(a),
        Some(Command::MakeMannequin(a)) => mannequin::run(a),
        Some(Command::Stress(a)) => stress::run(a),
    }
}

/// Writes `text` and a newline to stdout; a closed pipe (`| head`) ends quietly, not in a panic.
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}
