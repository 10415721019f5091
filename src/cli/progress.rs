//! Progress shown on stderr for work that can take more than a second or two (garment
//! building, frame loops); drawn only on a terminal, so scripts and tests see none of it.

use indicatif::{ProgressBar, ProgressStyle};
use std::time::Duration;

/// Garments smaller than this build in well under a second: no spinner.
const SPINNER_PARTICLES: usize = 20_000;

/// A spinner with `message` while a garment of `particles` is built (hidden when small).
pub fn spinner(particles: usize, message: &str) -> ProgressBar {
    if particles < SPINNER_PARTICLES {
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
