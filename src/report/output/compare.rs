//! The files and table of `trajred compare` ([`crate::report::compare`]): the summary
//! per mode as a Markdown table, and `compare.csv`, one row per run (speed in m/s,
//! crossing time in s, mode, outcome, contact steps, smallest clearance in m, the
//! filter's share of samples and energy and the executed effort in m²/s³).

use super::csv_text;
use crate::report::compare::{CompareRun, ModeSummary};

/// The table of the summaries, in Markdown.
pub fn table(summaries: &[ModeSummary]) -> String {
    let mut t = String::from(
        "| mode | runs | contacts | reached | stopped | missed | min clearance mm | filter share % | ∫\\|ν−ν_cmd\\|² dt m²/s³ | effort m²/s³ | step median µs | step p99 µs |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for s in summaries {
        t.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.4} | {:.4} | {:.1} | {:.1} |\n",
            s.mode.name(),
            s.runs,
            s.contacts,
            s.reached,
            s.stopped,
            s.missed,
            s.min_clearance * 1e3,
            s.filter_share * 100.0,
            s.filter_energy,
            s.effort,
            s.step_median * 1e6,
            s.step_p99 * 1e6,
        ));
    }
    t
}

/// The per-run CSV: `speed_mps,crossing_s,mode,outcome,contact_steps,min_clearance_m,
/// filter_share,filter_energy_m2ps3,effort_m2ps3`.
pub fn csv(runs: &[CompareRun]) -> String {
    csv_text(&mut ::csv::WriterBuilder::new(), |w| {
        w.write_record([
            "speed_mps",
            "crossing_s",
            "mode",
            "outcome",
            "contact_steps",
            "min_clearance_m",
            "filter_share",
            "filter_energy_m2ps3",
            "effort_m2ps3",
        ])?;
        for r in runs {
            w.write_record([
                r.speed.to_string(),
                r.time.to_string(),
                r.mode.name().to_string(),
                r.outcome.name().to_string(),
                r.contact_steps.to_string(),
                r.min_clearance.to_string(),
                r.filter_share.to_string(),
                r.filter_energy.to_string(),
                r.effort.to_string(),
            ])?;
        }
        Ok(())
    })
}
