//! `trajred run FILE...` for arms of 3 to 6 links: each file read as a
//! [`ChainRun`], run by [`trajred::run::run_chain`], its table printed and its CSV, its
//! time series (`NAME_series.svg`), viewer page (`NAME.html`), `summary.json` and `paths.svg` (every link drawn)
//! written. The files of one command are all n-link or all two-link.
//! What the n-link pipeline does not do yet is refused (exit status 2, one line).

use super::args::FilesArgs;
use super::{check_out, fail, read_text, usage, write_files, Failure};
use std::time::Instant;
use trajred::report::output::chain as out;
use trajred::run::{run_chain, ChainEpisode, Outcome};
use trajred::scenario::{ChainRun, ChainScenario, NEEDS_TWO_LINKS};

/// Whether the scenario file `f` (text `text`) has an arm of more than two links (a
/// file whose arm cannot be read is left to the two-link reader's error).
pub fn is_chain(f: &str, text: &str) -> bool {
    ChainScenario::from_toml(f, text).is_ok_and(|a| a.chain.n() > 2)
}

/// `trajred run FILE...` when some file has more than two links.
pub fn files(args: &FilesArgs) -> Result<(), Failure> {
    check_out(&args.run.out)?;
    refuse_flags(args)?;
    let mut runs = Vec::with_capacity(args.files.len());
    for f in &args.files {
        let text = read_text(f)?;
        if !is_chain(f, &text) {
            return Err(usage(format!(
                "{f}: a two-link file cannot run with n-link files; run them in a command of \
                 their own"
            )));
        }
        let mut s = ChainRun::from_toml(f, &text).map_err(|e| fail(e, 2))?;
        apply_flags(&mut s, args);
        if runs
            .iter()
            .any(|(o, _): &(ChainRun, String)| o.arm.name == s.arm.name)
        {
            return Err(Failure(
                format!(
                    "{f}: name: \"{}\" is used by an earlier file; names must differ (they name \
                     the output files)",
                    s.arm.name
                ),
                2,
            ));
        }
        runs.push((s, f.clone()));
    }
    let mut done: Vec<(ChainEpisode, f64)> = Vec::with_capacity(runs.len());
    for (s, _) in &runs {
        super::running(Some(&s.arm.name));
        let start = Instant::now();
        let e = run_chain(s).map_err(|e| fail(format!("{}: {e}", s.arm.name), 1))?;
        done.push((e, start.elapsed().as_secs_f64()));
    }
    super::running(None);
    print!("{}", out::table(&done));
    let files = output_files(&done);
    write_files(&args.run.out, &files)?;
    println!("wrote {} files to {}", files.len(), args.run.out.display());
    let broke: Vec<&str> = done
        .iter()
        .filter(|(e, _)| e.outcome == Outcome::Diverged)
        .map(|(e, _)| e.scenario.arm.name.as_str())
        .collect();
    for name in &broke {
        eprintln!("trajred: {name}: its state broke down (diverged)");
    }
    let touched = done.iter().filter(|(e, _)| e.contact_steps > 0).count();
    for (e, _) in done.iter().filter(|(e, _)| e.contact_steps > 0) {
        eprintln!(
            "trajred: {}: touched an obstacle: {} contact step(s), smallest clearance {:.1} mm",
            e.scenario.arm.name,
            e.contact_steps,
            e.min_clearance * 1e3
        );
    }
    super::touched_or_failed(touched, broke.len())
}

/// The flags an n-link run takes, applied to `s`: `--mass-scale`, `--inertia-scale`,
/// `--no-filter` and `--stretch`.
fn apply_flags(s: &mut ChainRun, args: &FilesArgs) {
    s.stretch |= args.stretch;
    let stress = &args.run.stress;
    s.mass_scale = stress.mass_scale.unwrap_or(s.mass_scale);
    s.inertia_scale = stress.inertia_scale.unwrap_or(s.inertia_scale);
    if stress.no_filter {
        s.controller.safety.enabled = false;
    }
}

/// Refuses the flags an n-link run does not take yet (only `--mass-scale`,
/// `--inertia-scale`, `--no-filter`, `--stretch` and `--out` act).
fn refuse_flags(args: &FilesArgs) -> Result<(), Failure> {
    let s = &args.run.stress;
    let given = [
        ("--trials", args.trials.is_some()),
        ("--paper", s.paper),
        ("--q-noise", s.q_noise.is_some()),
        ("--qd-noise", s.qd_noise.is_some()),
        ("--torque-noise", s.torque_noise.is_some()),
        ("--hold", s.hold.is_some()),
    ];
    if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
        return Err(usage(format!(
            "{flag}: runs of arms with more than two links {NEEDS_TWO_LINKS}"
        )));
    }
    for (flag, x) in [
        ("--mass-scale", s.mass_scale),
        ("--inertia-scale", s.inertia_scale),
    ] {
        if x.is_some_and(|x| !(x.is_finite() && x > 0.0)) {
            return Err(usage(format!("{flag}: must be > 0")));
        }
    }
    Ok(())
}

/// The files of the n-link runs `done`: per run its CSV, `NAME_series.svg` and
/// `NAME.html`, then `summary.json` and `paths.svg`.
fn output_files(done: &[(ChainEpisode, f64)]) -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = Vec::new();
    let mut listed = Vec::new();
    for (e, _) in done {
        let csv = format!("{}.csv", e.scenario.arm.name);
        files.push((csv.clone(), out::csv(e)));
        files.push((
            format!("{}_series.svg", e.scenario.arm.name),
            trajred::report::output::series::chain_figure(e),
        ));
        files.push((
            format!("{}.html", e.scenario.arm.name),
            trajred::report::output::chain_view::chain_page(e, &csv),
        ));
        listed.push((e, csv));
    }
    files.push(("summary.json".into(), out::summary(&listed)));
    let episodes: Vec<&ChainEpisode> = done.iter().map(|(e, _)| e).collect();
    files.push((
        "paths.svg".into(),
        trajred::report::output::svg::chain_figure(&episodes, None),
    ));
    files
}
