//! The `tryon` binary: the viewer by default, and the headless subcommands (see `tryon --help` and the README).

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tryon: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
