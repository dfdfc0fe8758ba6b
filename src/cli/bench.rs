//! `trajred bench`: flags onto [`BenchSettings`], the table (or JSON) on standard
//! output, progress on standard error.

use super::args::BenchArgs;
use super::{fail, usage, Failure};
use trajred::report::output;
use trajred::report::{bench, BenchSettings};

/// Runs the benchmark and prints its report.
pub fn run(args: &BenchArgs) -> Result<(), Failure> {
    let mut settings = BenchSettings::default();
    if let Some(sizes) = &args.sizes {
        settings.sizes = sizes.0.clone();
    }
    if let Some(m) = args.dense_budget_mib {
        settings.dense_budget = m.saturating_mul(1 << 20);
    }
    settings
        .validate()
        .map_err(|e| usage(format!("bench: {e}")))?;
    let report = bench::run(&settings, &mut |line| eprintln!("trajred bench: {line}"))
        .map_err(|e| fail(e, 1))?;
    if args.json {
        print!("{}", output::bench::json(&report));
    } else {
        print!("{}", output::bench::table(&report));
    }
    Ok(())
}
