//! The `tryon` binary: the viewer by default, and the headless subcommands of `spec/cli.md`.

fn main() {
    eprintln!("tryon: the command line is being assembled");
}
