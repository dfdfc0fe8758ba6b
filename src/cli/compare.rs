//! `trajred compare`: a ball crossing the path, over crossing speeds and times, in four
//! modes (five with `--replan`) ([`trajred::report::compare`]); prints the table and writes `compare.csv`.
//! With `--redundancy`: seeded n-link scenes with balls across an intermediate joint's
//! path, in three modes ([`trajred::report::compare::redundancy`]), the same outputs.

use super::args::CompareArgs;
use super::{check_out, fail, write_files, Failure};
use std::time::Instant;
use trajred::report::compare::redundancy::{self, RedundancyMode};
use trajred::report::fuzz::FuzzSettings;
use trajred::report::output;
use trajred::report::sweep::SweepOutcome;
use trajred::report::{compare, CompareSettings, Mode};

/// Runs the comparison; exit status 1 when any run touched the ball.
pub fn run(args: &CompareArgs) -> Result<(), Failure> {
    if args.redundancy {
        return redundancy(args);
    }
    check_out(&args.out)?;
    let mut settings = CompareSettings::default();
    if args.quick {
        settings.speeds = vec![0.1, 0.4, 1.0];
        settings.times = vec![0.3];
    }
    let (scenarios, skipped) = compare::scenarios(&settings);
    let modes: &[Mode] = match args.replan {
        true => &Mode::WITH_REPLAN,
        false => &Mode::ALL,
    };
    let bar = trajred::report::progress_bar((scenarios.len() * modes.len()) as u64);
    let mut runs = Vec::new();
    for (v, t, s) in &scenarios {
        for &mode in modes {
            let r = compare::run_one(*v, *t, s, mode)
                .ok_or_else(|| fail(format!("{}: the run could not be set up", s.name), 1))?;
            runs.push(r);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let summaries: Vec<_> = modes
        .iter()
        .map(|m| compare::summarise(&runs, *m))
        .collect();
    print!("{}", output::compare::table(&summaries));
    println!(
        "{} placements ({} speeds x {} crossing times), {skipped} skipped (ball on the start arm)",
        scenarios.len(),
        settings.speeds.len(),
        settings.times.len()
    );
    write_files(&args.out, &[("compare.csv", output::compare::csv(&runs))])?;
    if summaries.iter().any(|s| s.contacts > 0) {
        return Err(fail("a run touched the ball", 1));
    }
    Ok(())
}

/// `trajred compare --redundancy`: the scenes (or `--show I`'s file), `compare.csv` and
/// the table; exit status 70 when a run panicked, 1 when a (T) or (B) run touched a
/// ball or any run diverged or failed (a (K) run's contact is a measured outcome).
fn redundancy(args: &CompareArgs) -> Result<(), Failure> {
    let links = args.links.map_or(3, usize::from);
    let scenes = FuzzSettings {
        count: args.count.unwrap_or(redundancy::DEFAULT_COUNT),
        seed: args.seed.unwrap_or(0),
        ..FuzzSettings::default()
    };
    scenes
        .check()
        .map_err(|e| super::usage(super::flag_message(&e)))?;
    let (seed, count) = (scenes.seed, scenes.count);
    if let Some(i) = args.show {
        super::running(Some(&format!("redundancy-links{links}-{seed}-{i}")));
        print!("{}", redundancy::scene(links, seed, i).text);
        return Ok(());
    }
    check_out(&args.out)?;
    let bar = trajred::report::progress_bar(count as u64);
    let start = Instant::now();
    let runs = redundancy::run_with_threads((links, seed, count), args.threads, &|_| bar.inc(1))
        .map_err(|e| fail(e, 1))?;
    bar.finish_and_clear();
    let summaries: Vec<_> = RedundancyMode::ALL
        .iter()
        .map(|m| redundancy::summarise(&runs, *m))
        .collect();
    print!("{}", output::compare_redundancy::table(&summaries));
    let balls: usize = runs
        .iter()
        .step_by(RedundancyMode::ALL.len())
        .map(|r| r.balls)
        .sum();
    println!(
        "{count} scenes of {links} links (seed {seed}), {balls} balls; {:.1} s wall; wrote compare.csv to {}",
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    write_files(
        &args.out,
        &[("compare.csv", output::compare_redundancy::csv(&runs))],
    )?;
    redundancy_status(&runs)
}

/// The exit status of `compare --redundancy` (see [`redundancy`]).
fn redundancy_status(runs: &[redundancy::RedundancyRun]) -> Result<(), Failure> {
    if let Some(r) = runs.iter().find(|r| r.outcome == SweepOutcome::Panicked) {
        let message = format!("{} (scene {}, mode {})", r.reason, r.scene, r.mode.word());
        return Err(Failure(message, super::INTERNAL_ERROR));
    }
    let touched = runs
        .iter()
        .filter(|r| r.mode.contact_fails() && r.contact_steps > 0)
        .count();
    let failed = runs
        .iter()
        .filter(|r| {
            matches!(
                r.outcome,
                SweepOutcome::Failed | SweepOutcome::Run(trajred::run::Outcome::Diverged)
            )
        })
        .count();
    super::touched_or_failed(touched, failed)
}
