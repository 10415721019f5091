//! Progress shown on stderr for work that can take more than a second or two (garment
//! building, frame loops); drawn only on a terminal, so scripts and tests see none of it.

use indicatif::{ProgressBar, ProgressStyle};
use std::time::Duration;

/// Garments smaller than this build in under a second (the 14,116-particle t-shirt: 0.6 s for
/// `tryon inspect` in a dev build on the shared 2-core machine): no spinner.
const SPINNER_PARTICLES: usize = 20_000;

/// Maps smaller than this (pixels a side) bake in under a second (CPU baker, default
/// mannequin, dev build: 1024: 0.16 s, 2048: 0.87 s): no spinner.
const SPINNER_MAP_SIZE: u32 = 2048;

/// A spinner while a garment of `particles` is built (none when it is small).
pub fn garment_spinner(particles: usize) -> ProgressBar {
    spinner(
        particles >= SPINNER_PARTICLES,
        &format!("building the garment (about {particles} particles)"),
    )
}

/// A spinner while the body maps of `map_size` pixels a side bake (none when small).
pub fn bake_spinner(map_size: u32) -> ProgressBar {
    spinner(
        map_size >= SPINNER_MAP_SIZE,
        &format!("baking the {map_size}x{map_size} body maps"),
    )
}

/// A spinner with `message` for work of unknown length; hidden unless `show`.
pub fn spinner(show: bool, message: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner().with_message(message.to_string());
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// A bar over `frames` simulated frames, labelled `what`.
pub fn frames(frames: u32, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(frames as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames, {elapsed} (ETA {eta})")
    {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}
