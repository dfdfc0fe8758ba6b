//! What the commands measure and write: benchmarks, the dynamics report, sweeps,
//! random scenes (`trajred fuzz`), the output writers, and runs isolated from panics.

pub mod bench;
pub mod compare;
pub mod dynamics;
pub mod fuzz;
pub mod output;
pub mod panics;
pub mod stats;
pub mod sweep;

pub use bench::{planner_for, BenchError, BenchSettings, REFERENCE_EFFORT};
pub use compare::{CompareRun, CompareSettings, Mode, ModeSummary};

/// A progress bar over `len` runs in the style of `trajred sweep` and `trajred fuzz`
/// (bar, count, a message, elapsed and remaining time), drawn on standard error.
pub fn progress_bar(len: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:32} {pos}/{len} runs  {msg}  [{elapsed_precise}, {eta} left]",
    ) {
        bar.set_style(style);
    }
    bar
}
