//! Command-line parsing and dispatch (the contract in `spec/cli.md`).

mod bake;
mod drape;
mod scene_args;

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
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => anyhow::bail!("the viewer is not built yet: use `tryon drape --help`"),
        Some(Command::Drape(a)) => drape::run(a),
        Some(Command::Bake(a)) => bake::run(a),
    }
}
