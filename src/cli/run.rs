//! The built-in run and `trajred run FILE...`: run each scenario, print the table, write
//! the CSVs, `summary.json`, `paths.svg` and (built-in run) `fig1.svg`.

use super::args::{FilesArgs, RunArgs};
use super::{built_ins, fail, read_scenario, usage, write_files, Failure};
use std::path::Path;
use std::time::Instant;
use trajred::report::output;
use trajred::run::{self as episode, Episode, TrialRow};
use trajred::scenario::Scenario;

/// `trajred [STRESS] [--out DIR]`: every built-in scenario.
pub fn built_in(args: &RunArgs) -> Result<(), Failure> {
    let overrides = args.stress.overrides();
    let mut scenarios = built_ins()?;
    for s in &mut scenarios {
        overrides.apply(s).map_err(|e| usage(e.to_string()))?;
    }
    run_and_write(&scenarios, &args.out, true, None)
}

/// `trajred run FILE... [STRESS] [--out DIR]`: scenario files, whose names must differ.
pub fn files(args: &FilesArgs) -> Result<(), Failure> {
    let overrides = args.run.stress.overrides();
    let files = &args.files;
    let mut scenarios = Vec::new();
    for f in files {
        let mut s = read_scenario(f)?;
        overrides
            .apply(&mut s)
            .map_err(|e| usage(format!("{f}: {e}")))?;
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

/// One scenario's run: its trials when more than one ([`episode::run_trials`], the
/// last trial's episode standing for the run), else the single episode.
fn run_one(s: &Scenario, trials: Option<u32>) -> Result<(Episode, Option<Vec<TrialRow>>), Failure> {
    let k = trials.map_or(s.learning.trials, |k| k as usize);
    let failed = |e: episode::EpisodeError| fail(format!("{}: {e}", s.name), 1);
    if k <= 1 {
        return episode::run(s).map(|e| (e, None)).map_err(failed);
    }
    let t = episode::run_trials(s, k, s.learning.gain).map_err(failed)?;
    Ok((t.last, Some(t.rows)))
}

fn run_and_write(
    scenarios: &[Scenario],
    out: &Path,
    built_in: bool,
    trials: Option<u32>,
) -> Result<(), Failure> {
    let mut runs: Vec<(Episode, f64)> = Vec::with_capacity(scenarios.len());
    let mut learned: Vec<Option<Vec<TrialRow>>> = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        let start = Instant::now();
        let (e, rows) = run_one(s, trials)?;
        runs.push((e, start.elapsed().as_secs_f64()));
        learned.push(rows);
    }
    print!("{}", output::table::render(&runs));

    // Render everything first, then write: a failure leaves no partial set of files.
    let mut files: Vec<(String, String)> = Vec::new();
    let mut listed = Vec::new();
    for (e, _) in &runs {
        let csv = format!("{}.csv", e.scenario.name);
        files.push((csv.clone(), output::csv::render(e)));
        files.extend(output::viewer_files(e, &csv));
        listed.push((e, csv));
    }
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
    Ok(())
}
