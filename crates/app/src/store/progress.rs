//! Progress bars for long runs (hidden when standard error is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};
use marta_runtime::EpisodeSummary;

/// A bar over a stage's episodes, starting at `done`.
pub fn bar(stage: marta_vocab::Stage, episodes: u32, done: u32) -> ProgressBar {
    let pb = ProgressBar::new(u64::from(episodes));
    let style = ProgressStyle::with_template(
        "stage {prefix} [{bar:30}] {pos}/{len} episodes  {msg}  ETA {eta}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_prefix(stage.to_string());
    pb.set_position(u64::from(done));
    pb
}

/// Advances the bar by one episode and shows its reward and the steps/s so far.
pub fn advance(pb: &ProgressBar, s: &EpisodeSummary, steps_per_second: f64) {
    pb.set_message(format!(
        "reward {:>6.1}  steps {:>3}  {:>5.0} steps/s",
        s.reward, s.steps, steps_per_second
    ));
    pb.inc(1);
}
