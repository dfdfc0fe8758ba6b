//! `trajred fuzz`: random well-formed scenes ([`trajred::report::fuzz`]), in parallel
//! with a progress bar; writes `fuzz.csv` and prints the table of outcomes, or prints
//! one scene's file with `--show I`.

use super::args::FuzzArgs;
use super::{check_out, fail, usage, write_files, Failure};
use std::time::Instant;
use trajred::report::fuzz;
use trajred::report::output;
use trajred::report::sweep::{Counts, SweepOutcome};

/// Runs the fuzz; exit status 70 when any scene panicked (each is caught and listed),
/// else 1 when any run touched an obstacle or failed.
pub fn run(args: &FuzzArgs) -> Result<(), Failure> {
    let settings = args.settings();
    settings
        .check()
        .map_err(|e| usage(super::flag_message(&e)))?;
    if let Some(i) = args.show {
        super::running(Some(&format!("fuzz-{}-{i}", settings.seed)));
        print!("{}", fuzz::scene(settings.seed, i).text);
        return Ok(());
    }
    check_out(&args.out)?;
    let bar = trajred::report::progress_bar(settings.count as u64);
    let counts = std::sync::Mutex::new(Counts::default());
    let progress = |r: &fuzz::FuzzRun| {
        // The position moves with the counts, under one lock: it was incremented after
        // the lock was released, so the message counted runs the position did not yet.
        if let Ok(mut c) = counts.lock() {
            c.count(r.outcome, r.contact_steps, r.filter_interventions);
            bar.set_position(c.done as u64);
            bar.set_message(c.to_string());
        }
    };
    let start = Instant::now();
    let runs =
        fuzz::run_with_threads(&settings, args.threads, &progress).map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    write_files(&args.out, &[("fuzz.csv", output::fuzz::csv(&runs))])?;
    print!("{}", output::fuzz::table(&settings, &runs));
    let all = fuzz::counts(&runs);
    let slowest = runs.iter().max_by(|a, b| a.wall.total_cmp(&b.wall));
    println!(
        "{:.1} s wall; slowest run {}; wrote fuzz.csv to {}",
        start.elapsed().as_secs_f64(),
        slowest.map_or("-".to_string(), |r| format!(
            "{:.2} s wall (scene {})",
            r.wall, r.scene.index
        )),
        args.out.display()
    );
    if let Some(first) = runs.iter().find(|r| r.outcome == SweepOutcome::Panicked) {
        return Err(Failure(
            format!(
                "{} (scenario fuzz-{}-{}; {} of {} scenes panicked, listed above and in fuzz.csv)",
                first.reason, settings.seed, first.scene.index, all.panicked, all.done
            ),
            super::INTERNAL_ERROR,
        ));
    }
    super::touched_or_failed(all.touched, all.failed)
}
