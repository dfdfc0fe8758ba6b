//! `trajred compare`: a ball crossing the path, over crossing speeds and times, in four
//! modes (five with `--replan`) ([`trajred::report::compare`]); prints the table and writes `compare.csv`.

use super::args::CompareArgs;
use super::{check_out, fail, write_files, Failure};
use trajred::report::output;
use trajred::report::{compare, CompareSettings, Mode};

/// Runs the comparison; exit status 1 when any run touched the ball.
pub fn run(args: &CompareArgs) -> Result<(), Failure> {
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
