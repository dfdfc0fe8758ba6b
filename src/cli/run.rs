//! The built-in run and `trajred run FILE...`: run each scenario, print the table, write
//! the CSVs, `summary.json`, `paths.svg` and (built-in run) `fig1.svg`. A run that
//! touched an obstacle ends with exit status 1 after the files are written.

use super::args::{FilesArgs, RunArgs};
use super::{built_ins, check_out, fail, read_scenario, usage, write_files, Failure};
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;
use trajred::report::output;
use trajred::run::{self as episode, Episode, TrialRow, TrialSettings};
use trajred::scenario::Scenario;

/// `trajred [STRESS] [--out DIR]`: every built-in scenario.
pub fn built_in(args: &RunArgs) -> Result<(), Failure> {
    check_out(&args.out)?;
    let overrides = args.stress.overrides();
    let mut scenarios = built_ins()?;
    for s in &mut scenarios {
        overrides
            .apply(s)
            .map_err(|e| usage(super::flag_message(&e)))?;
    }
    run_and_write(&scenarios, &args.out, true, None)
}

/// `trajred run FILE... [STRESS] [--out DIR]`: scenario files, whose names must differ.
pub fn files(args: &FilesArgs) -> Result<(), Failure> {
    if args
        .files
        .iter()
        .any(|f| super::read_text(f).is_ok_and(|text| super::chain_run::is_chain(f, &text)))
    {
        return super::chain_run::files(args);
    }
    check_out(&args.run.out)?;
    let overrides = args.run.stress.overrides();
    let files = &args.files;
    let mut scenarios = Vec::new();
    for f in files {
        let mut s = read_scenario(f)?;
        s.stretch |= args.stretch;
        overrides
            .apply(&mut s)
            .map_err(|e| usage(format!("{f}: {}", super::flag_message(&e))))?;
        scenarios.push(s);
    }
    for (i, s) in scenarios.iter().enumerate() {
        if scenarios[..i].iter().any(|o| o.name == s.name) {
            return Err(Failure(
                format!(
                    "{}: name: \"{}\" is used by an earlier file; names must differ (they name the output files)",
                    files[i], s.name
                ),
                2,
            ));
        }
    }
    run_and_write(&scenarios, &args.run.out, false, args.trials)
}

/// One scenario's run, with `--trials` over its `[learning] trials`
/// ([`TrialSettings::run`]).
fn run_one(s: &Scenario, trials: Option<u32>) -> Result<(Episode, Option<Vec<TrialRow>>), Failure> {
    let learning = TrialSettings {
        trials: trials.map(|k| k as usize),
        gain: None,
    };
    learning
        .run(s)
        .map_err(|e| fail(format!("{}: {e}", s.name), 1))
}

fn run_and_write(
    scenarios: &[Scenario],
    out: &Path,
    built_in: bool,
    trials: Option<u32>,
) -> Result<(), Failure> {
    let mut runs: Vec<(Episode, f64)> = Vec::with_capacity(scenarios.len());
    let bar = progress(scenarios.len());
    let mut learned: Vec<Option<Vec<TrialRow>>> = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        super::running(Some(&s.name));
        bar.set_message(s.name.clone());
        let start = Instant::now();
        let (e, rows) = run_one(s, trials)?;
        runs.push((e, start.elapsed().as_secs_f64()));
        bar.inc(1);
        learned.push(rows);
    }
    super::running(None);
    bar.finish_and_clear();
    print!("{}", output::table::render(&runs));

    // Render everything first, then write: a failure leaves no partial set of files.
    let mut files: Vec<(String, String)> = Vec::new();
    let mut listed = Vec::new();
    for ((e, _), rows) in runs.iter().zip(&learned) {
        super::running(Some(&e.scenario.name));
        let csv = format!("{}.csv", e.scenario.name);
        files.push((csv.clone(), output::csv::render(e)));
        files.extend(output::viewer_files_with_trials(e, &csv, rows.as_deref()));
        listed.push((e, csv));
    }
    super::running(None);
    for (e, rows) in runs.iter().map(|(e, _)| e).zip(&learned) {
        if let Some(rows) = rows.as_ref().filter(|r| r.len() > 1) {
            let name = &e.scenario.name;
            files.push((format!("{name}_trials.csv"), output::trials::csv(rows)));
            files.push((
                format!("{name}_trials.svg"),
                output::trials::figure(name, rows),
            ));
        }
    }
    let trial_rows: Vec<Option<&[TrialRow]>> = learned.iter().map(|r| r.as_deref()).collect();
    let summary = output::json::summary_with_trials(&listed, &trial_rows);
    files.push(("summary.json".into(), summary));
    let episodes: Vec<&Episode> = runs.iter().map(|(e, _)| e).collect();
    files.push(("paths.svg".into(), output::svg::figure(&episodes, None)));
    if built_in {
        let fig1: Vec<&Episode> = episodes
            .iter()
            .copied()
            .filter(|e| e.scenario.name.starts_with("fig1"))
            .collect();
        files.push((
            "fig1.svg".into(),
            output::svg::figure(&fig1, Some("Fig. 1: end-effector paths around a 5 cm ball")),
        ));
    }
    write_files(out, &files)?;
    println!("wrote {} files to {}", files.len(), out.display());
    touched(&episodes)
}

/// A bar over the scenarios on standard error, ticking while a run lasts, when standard
/// error is a terminal; hidden otherwise (logs and pipes stay clean).
fn progress(len: usize) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = trajred::report::progress_bar(len as u64);
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// Exit status 1 when a run touched an obstacle or its state broke down, with one line
/// on standard error per such scenario: its name, contact steps and smallest clearance,
/// or that its state broke down (`diverged`).
fn touched(episodes: &[&Episode]) -> Result<(), Failure> {
    let mut count = 0;
    for e in episodes.iter().filter(|e| e.contact_steps > 0) {
        count += 1;
        eprintln!(
            "trajred: {}: touched an obstacle: {} contact step(s), smallest clearance {:.1} mm",
            e.scenario.name,
            e.contact_steps,
            e.min_clearance * 1e3
        );
    }
    let mut broke = 0;
    for e in episodes
        .iter()
        .filter(|e| e.outcome == episode::Outcome::Diverged)
    {
        broke += 1;
        eprintln!(
            "trajred: {}: its state broke down (diverged)",
            e.scenario.name
        );
    }
    super::touched_or_failed(count, broke)
}
