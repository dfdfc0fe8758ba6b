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
    if args.moving
        && (args.trials.is_some() || args.model_error.is_some() || args.q_noise.is_some())
    {
        // The moving scenes run once, with their own model and sensors: refuse rather
        // than ignore the learning flags.
        return Err(usage(
            "--moving runs each scene once: --trials, --model-error and --q-noise are for \
             static scenes",
        ));
    }
    if args.limits
        && (args.trials.is_some() || args.model_error.is_some() || args.q_noise.is_some())
    {
        return Err(usage(
            "--limits runs each scene once: --trials, --model-error and --q-noise are for \
             unlimited scenes",
        ));
    }
    if let Some(links) = args.links {
        return chain(args, &settings, usize::from(links));
    }
    if let Some(i) = args.show {
        let (name, scene) = if args.moving {
            ("fuzz-moving", fuzz::moving::scene(settings.seed, i))
        } else if args.limits {
            ("fuzz-limits", fuzz::limits::scene(settings.seed, i).scene)
        } else {
            ("fuzz", fuzz::scene(settings.seed, i))
        };
        super::running(Some(&format!("{name}-{}-{i}", settings.seed)));
        print!("{}", scene.text);
        return Ok(());
    }
    check_out(&args.out)?;
    if args.moving {
        return moving(args, &settings);
    }
    if args.limits {
        return limited(args, &settings);
    }
    let (bar, counts) = progress(settings.count);
    let progress = |r: &fuzz::FuzzRun| counts(r);
    let start = Instant::now();
    let runs =
        fuzz::run_with_threads(&settings, args.threads, &progress).map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    write_files(&args.out, &[("fuzz.csv", output::fuzz::csv(&runs))])?;
    print!("{}", output::fuzz::table(&settings, &runs));
    let trials: Vec<&[trajred::run::TrialRow]> = runs.iter().map(|r| r.trials.as_slice()).collect();
    print!("{}", output::trials::campaign_table(&trials));
    finish(args, &settings, start, &runs)
}

/// `trajred fuzz --moving`: the moving scenes, their `fuzz.csv` and table by class.
fn moving(args: &FuzzArgs, settings: &fuzz::FuzzSettings) -> Result<(), Failure> {
    let (bar, counts) = progress(settings.count);
    let progress = |r: &fuzz::moving::MovingRun| counts(&r.run);
    let start = Instant::now();
    let runs = fuzz::moving::run_with_threads(settings, args.threads, &progress)
        .map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    let csv = output::fuzz_moving::csv(&runs);
    write_files(&args.out, &[("fuzz.csv", csv)])?;
    print!("{}", output::fuzz_moving::table(settings, &runs));
    let runs: Vec<fuzz::FuzzRun> = runs.into_iter().map(|r| r.run).collect();
    finish(args, settings, start, &runs)
}

/// `trajred fuzz --limits`: the limited scenes, their `fuzz.csv` and table.
fn limited(args: &FuzzArgs, settings: &fuzz::FuzzSettings) -> Result<(), Failure> {
    let (bar, counts) = progress(settings.count);
    let progress = |r: &fuzz::limits::LimitedRun| counts(&r.run);
    let start = Instant::now();
    let runs = fuzz::limits::run_with_threads(settings, args.threads, &progress)
        .map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    let csv = output::fuzz_limits::csv(&runs);
    write_files(&args.out, &[("fuzz.csv", csv)])?;
    print!("{}", output::fuzz_limits::table(settings, &runs));
    let runs: Vec<fuzz::FuzzRun> = runs.into_iter().map(|r| r.run).collect();
    finish(args, settings, start, &runs)
}

/// `trajred fuzz --links N`: the n-link scenes (or `--show I`'s file), their
/// `fuzz.csv` and table.
fn chain(args: &FuzzArgs, settings: &fuzz::FuzzSettings, links: usize) -> Result<(), Failure> {
    let seed = settings.seed;
    if args.moving {
        return chain_moving(args, settings, links);
    }
    if let Some(i) = args.show {
        super::running(Some(&format!("fuzz-links{links}-{seed}-{i}")));
        let text = if args.limits {
            fuzz::chain_limits::scene(links, seed, i).scene.text
        } else {
            fuzz::chain::scene(links, seed, i).text
        };
        print!("{text}");
        return Ok(());
    }
    check_out(&args.out)?;
    if args.limits {
        return chain_limited(args, settings, links);
    }
    let (bar, counts) = progress(settings.count);
    let progress = |r: &fuzz::chain::ChainFuzzRun| counts(&r.run);
    let start = Instant::now();
    let runs =
        fuzz::chain::run_with_threads((links, seed, settings.count), args.threads, &progress)
            .map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    write_files(&args.out, &[("fuzz.csv", output::fuzz_chain::csv(&runs))])?;
    print!("{}", output::fuzz_chain::table((links, seed), &runs));
    let runs: Vec<fuzz::FuzzRun> = runs.into_iter().map(|r| r.run).collect();
    finish(args, settings, start, &runs)
}

/// `trajred fuzz --links N --moving`: the n-link scenes among moving balls (or
/// `--show I`'s file), their `fuzz.csv` and table.
fn chain_moving(
    args: &FuzzArgs,
    settings: &fuzz::FuzzSettings,
    links: usize,
) -> Result<(), Failure> {
    let seed = settings.seed;
    if let Some(i) = args.show {
        super::running(Some(&format!("fuzz-links{links}-moving-{seed}-{i}")));
        print!("{}", fuzz::chain_moving::scene(links, seed, i).text);
        return Ok(());
    }
    check_out(&args.out)?;
    let (bar, counts) = progress(settings.count);
    let progress = |r: &fuzz::chain_moving::ChainMovingRun| counts(&r.chain.run);
    let start = Instant::now();
    let runs = fuzz::chain_moving::run_with_threads(
        (links, seed, settings.count),
        args.threads,
        &progress,
    )
    .map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    let csv = output::fuzz_chain_moving::csv(&runs);
    write_files(&args.out, &[("fuzz.csv", csv)])?;
    print!("{}", output::fuzz_chain_moving::table((links, seed), &runs));
    let runs: Vec<fuzz::FuzzRun> = runs.into_iter().map(|r| r.chain.run).collect();
    finish(args, settings, start, &runs)
}

/// `trajred fuzz --links N --limits [--stretch]`: the limited n-link scenes, their
/// `fuzz.csv` and table.
fn chain_limited(
    args: &FuzzArgs,
    settings: &fuzz::FuzzSettings,
    links: usize,
) -> Result<(), Failure> {
    let (seed, stretch) = (settings.seed, args.stretch);
    let (bar, counts) = progress(settings.count);
    let progress = |r: &fuzz::chain_limits::ChainLimitedRun| counts(&r.run.run);
    let start = Instant::now();
    let runs = fuzz::chain_limits::run_with_threads(
        (links, seed, settings.count),
        (args.threads, stretch),
        &progress,
    )
    .map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    let csv = output::fuzz_chain_limits::csv(&runs);
    write_files(&args.out, &[("fuzz.csv", csv)])?;
    print!(
        "{}",
        output::fuzz_chain_limits::table((links, seed, stretch), &runs)
    );
    let runs: Vec<fuzz::FuzzRun> = runs.into_iter().map(|r| r.run.run).collect();
    finish(args, settings, start, &runs)
}

/// The progress bar over `count` scenes and what counts a scene on it.
fn progress(count: usize) -> (indicatif::ProgressBar, impl Fn(&fuzz::FuzzRun) + Sync) {
    let bar = trajred::report::progress_bar(count as u64);
    let counts = std::sync::Mutex::new(Counts::default());
    let shown = bar.clone();
    let count = move |r: &fuzz::FuzzRun| {
        // The position moves with the counts, under one lock: it was incremented after
        // the lock was released, so the message counted runs the position did not yet.
        if let Ok(mut c) = counts.lock() {
            c.count(r.outcome, r.contact_steps, r.filter_interventions);
            shown.set_position(c.done as u64);
            shown.set_message(c.to_string());
        }
    };
    (bar, count)
}

/// The wall-time line, then the exit status: 70 when any scene panicked, 1 when any
/// touched an obstacle, diverged or failed.
fn finish(
    args: &FuzzArgs,
    settings: &fuzz::FuzzSettings,
    start: Instant,
    runs: &[fuzz::FuzzRun],
) -> Result<(), Failure> {
    let all = fuzz::counts(runs);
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
                "{} (scenario fuzz{}-{}-{}; {} of {} scenes panicked, listed above and in fuzz.csv)",
                first.reason,
                match (args.moving, args.limits, args.links) {
                    (true, _, Some(n)) => format!("-links{n}-moving"),
                    (true, ..) => "-moving".to_string(),
                    (_, true, _) => "-limits".to_string(),
                    (.., Some(n)) => format!("-links{n}"),
                    _ => String::new(),
                },
                settings.seed, first.scene.index, all.panicked, all.done
            ),
            super::INTERNAL_ERROR,
        ));
    }
    super::touched_or_failed(all.touched, all.failed)
}
