//! `trajred sweep`: a closed-loop run per obstacle placement, with a progress bar; writes
//! `sweep.csv`, `sweep_timing.csv` and `sweep.svg`, and prints the counts per radius
//! (with `--trials`, a table per trial after them); or with `--gains` the base scenario
//! learning across trials at each gain (`gains.csv`).

use super::args::SweepArgs;
use super::{check_out, fail, flag_message, read_scenario, usage, write_files, Failure};
use std::time::Instant;
use trajred::report::output;
use trajred::report::sweep::{self as sweeping, gains, Counts, SweepRun, SweepSettings};
use trajred::run::TrialRow;
use trajred::scenario::Scenario;

/// Runs the sweep; exit status 1 when any run touched an obstacle or failed.
pub fn run(args: &SweepArgs) -> Result<(), Failure> {
    let (settings, overrides) = args.settings();
    settings.check().map_err(|e| usage(flag_message(&e)))?;
    check_out(&args.out)?;
    let scenario = match &args.scenario {
        Some(f) => read_scenario(f)?,
        None => Scenario::built_in("free")
            .ok_or_else(|| fail("the built-in scenario `free` is missing", 1))?
            .map_err(|e| fail(e, 1))?,
    };
    let base =
        sweeping::base(&scenario, &settings, &overrides).map_err(|e| usage(flag_message(&e)))?;
    if let Some(gains) = &args.gains {
        return gain_sweep(&base, &gains.0, settings.learning.trials, args);
    }

    let start = Instant::now();
    // A panic in any placement names the swept scenario.
    super::running(Some(&format!("{}, a placement of the sweep", base.name)));
    let runs = run_with_progress(&base, &settings, args.threads)?;
    super::running(None);
    let wall = start.elapsed().as_secs_f64();
    let all = Counts::of(&runs);

    let title = format!(
        "Sweep of `{}`, {}: {} placements, judged {} s after T",
        base.name,
        overrides.describe(),
        runs.len(),
        settings.hold
    );
    let files = [
        ("sweep.csv", output::sweep::csv(&runs)),
        ("sweep_timing.csv", output::sweep::timing(&runs)),
        (
            "sweep.svg",
            output::sweep::svg(&base, &settings, &runs, &title),
        ),
    ];
    write_files(&args.out, &files)?;
    for (k, r) in settings.radii.iter().enumerate() {
        let c = Counts::of(runs.iter().filter(|x| x.placement.radius_index == k));
        println!("radius {:>5.1} mm: {:>5} runs: {c}", r * 1e3, c.done);
    }
    println!(
        "all:              {:>5} runs: {all}; {:.1} s wall",
        all.done, wall
    );
    let trials: Vec<&[TrialRow]> = runs.iter().map(|r| r.trials.as_slice()).collect();
    print!("{}", output::trials::campaign_table(&trials));
    println!("wrote {} files to {}", files.len(), args.out.display());
    super::touched_or_failed(all.touched, all.failed)
}

/// `trajred sweep --gains B,...`: the base scenario learning across `trials` trials
/// (default [`gains::DEFAULT_TRIALS`]) at each gain; writes `gains.csv`, prints the
/// table; exit status 1 when any trial touched an obstacle.
fn gain_sweep(
    base: &Scenario,
    gains: &[f64],
    trials: Option<usize>,
    args: &SweepArgs,
) -> Result<(), Failure> {
    let trials = trials.unwrap_or(gains::DEFAULT_TRIALS);
    gains::check(gains, trials).map_err(|e| usage(flag_message(&e)))?;
    super::running(Some(&base.name));
    let map = in_pool(args.threads, || gains::run(base, gains, trials))?
        .map_err(|e| fail(format!("{}: {e}", base.name), 1))?;
    super::running(None);
    let files = [("gains.csv", output::trials::gains_csv(&map))];
    write_files(&args.out, &files)?;
    print!("{}", output::trials::gains_table(&map));
    println!("wrote gains.csv to {}", args.out.display());
    let touched = map
        .runs
        .iter()
        .filter(|g| g.rows.iter().any(|r| r.contact_steps > 0))
        .count();
    super::touched_or_failed(touched, 0)
}

/// `f` on a pool of `threads` workers (rayon's default without).
fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T, Failure> {
    match threads {
        None => Ok(f()),
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Failure(format!("cannot start {n} threads: {e}"), 1))?
            .install(f)),
    }
}

/// The runs of the sweep on `threads` workers (rayon's default without), with a
/// progress bar on standard error.
fn run_with_progress(
    base: &Scenario,
    settings: &SweepSettings,
    threads: Option<usize>,
) -> Result<Vec<SweepRun>, Failure> {
    let bar = trajred::report::progress_bar(settings.len() as u64);
    let counts = std::sync::Mutex::new(Counts::default());
    let progress = |r: &SweepRun| {
        // The position moves with the counts, under one lock: the bar never shows counts
        // of runs it has not yet counted.
        if let Ok(mut c) = counts.lock() {
            c.add(r);
            bar.set_position(c.done as u64);
            bar.set_message(format!(
                "reached {}  blocked {}  stopped {}  missed {}  rejected {}  touched {}",
                c.reached, c.blocked, c.stopped, c.missed, c.rejected, c.touched
            ));
        }
    };
    let runs = in_pool(threads, || sweeping::run(base, settings, &progress))?;
    bar.finish_and_clear();
    Ok(runs)
}
