//! Command-line parsing and dispatch (the contract in `spec/cli.md`).

mod bake;
mod bench;
#[cfg(feature = "viewer")]
mod compare;
mod drape;
mod inspect;
mod mannequin;
mod output;
mod perf;
mod progress;
mod scene_args;
mod stress;

use clap::{Parser, Subcommand};
pub use scene_args::SceneArgs;

/// Interactive virtual try-on with image-space continuous cloth–body collision.
#[derive(Debug, Parser)]
#[command(name = "tryon", version, about, long_about = None, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The viewer's options work without `view` too: `tryon --avatar A --garment G`.
    #[command(flatten)]
    view: ViewArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Open the interactive viewer (the default without a subcommand).
    View(ViewArgs),
    /// Drape a garment on an avatar headlessly and report timings and accuracy.
    Drape(drape::DrapeArgs),
    /// Bake the four body maps (front/back depth and normal) to PNG files.
    Bake(bake::BakeArgs),
    /// Facts about an avatar mesh or a sewing pattern, as JSON.
    Inspect(inspect::InspectArgs),
    /// Generate the parametric default mannequin from measurements.
    MakeMannequin(mannequin::MannequinArgs),
    /// Run time against error: continuous vs discrete vs the exact reference.
    Bench(bench::BenchArgs),
    /// Throughput of the hot paths against their straightforward versions, in one run.
    Perf(perf::PerfArgs),
    /// The numerical stability suite.
    Stress(stress::StressArgs),
    /// Discrete vs continuous collision side by side: PNG, close-up and JSON.
    #[cfg(feature = "viewer")]
    Compare(compare::CompareArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    if !matches!(cli.command, None | Some(Command::View(_))) {
        quiet_wayland_probe();
    }
    match cli.command {
        None => view(cli.view),
        Some(Command::View(a)) => view(a),
        Some(Command::Drape(a)) => drape::run(a),
        Some(Command::Bake(a)) => bake::run(a),
        Some(Command::Inspect(a)) => inspect::run(a),
        Some(Command::MakeMannequin(a)) => mannequin::run(a),
        Some(Command::Stress(a)) => stress::run(a),
        Some(Command::Perf(a)) => perf::run(a),
        #[cfg(feature = "viewer")]
        Some(Command::Compare(a)) => compare::run(a),
        Some(Command::Bench(a)) => bench::run(a),
    }
}

/// Headless commands never need a Wayland compositor, but the GPU adapter probe (wgpu's EGL
/// backend, through libwayland-client) prints "XDG_RUNTIME_DIR is invalid or not set" on
/// every run where that variable is unset, successful or not. With `WAYLAND_DISPLAY` an
/// absolute path libwayland tries only that socket, and a missing one fails silently. Called
/// before any thread starts.
fn quiet_wayland_probe() {
    let runtime_dir_ok =
        std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_absolute());
    if !runtime_dir_ok
        && std::env::var_os("WAYLAND_DISPLAY").is_none()
        && std::env::var_os("WAYLAND_SOCKET").is_none()
    {
        std::env::set_var("WAYLAND_DISPLAY", "/nonexistent/tryon-headless-no-wayland");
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

/// Options of `tryon view` (also accepted without the subcommand).
#[derive(Debug, Default, clap::Args)]
struct ViewArgs {
    /// Avatar to open (.glb, .gltf, .obj); default: the last one used, else the bundled mannequin.
    #[arg(long)]
    avatar: Option<std::path::PathBuf>,
    /// Garment: pattern .json or sheet[:N]; default: the last one used, else the bundled t-shirt.
    #[arg(long)]
    garment: Option<String>,
}

#[cfg(feature = "viewer")]
fn view(a: ViewArgs) -> anyhow::Result<()> {
    let garment = match a.garment {
        Some(g) => Some(g.parse().map_err(|e: String| anyhow::anyhow!(e))?),
        None => None,
    };
    tryon::app::run(tryon::app::AppOptions {
        avatar: a.avatar,
        garment,
        ..Default::default()
    })
}

#[cfg(not(feature = "viewer"))]
fn view(_: ViewArgs) -> anyhow::Result<()> {
    anyhow::bail!("this build has no viewer (built without the `viewer` feature); use the headless commands, e.g. `tryon drape --help`")
}
