//! The files and table of `trajred compare --redundancy`
//! ([`crate::report::compare::redundancy`]): the summary per mode as a Markdown table,
//! and `compare.csv`, one row per run (scene and mode order, deterministic on any
//! `--threads`): `scene`, `links`, `balls` (counts), `mode` (`trajectory`, `kinematic`,
//! `both`), `outcome`, `plan` (`least-norm`, `planned`, `none found`; empty when not
//! run), `plan_evaluations` (count), then one column per measured quantity
//! ([`crate::report::compare::redundancy::METRICS`]: `contact_steps`, `min_clearance_m`
//! recomputed from the run's joint angles, `effort_nm2s`, `command_effort_m2ps3`) and
//! `reason` (why a run could not run; empty otherwise).

use super::csv_text;
use crate::report::compare::redundancy::{RedundancyRun, RedundancySummary, METRICS};
use std::fmt::Write;

/// The table of the summaries, in Markdown.
pub fn table(summaries: &[RedundancySummary]) -> String {
    let mut t = String::from("| mode | runs | reached | blocked | missed | diverged | planned |");
    let mut rule = String::from("|---|---|---|---|---|---|---|");
    for m in METRICS {
        let _ = write!(t, " {} |", m.header);
        rule.push_str("---|");
    }
    let _ = writeln!(t, "\n{rule}");
    for s in summaries {
        let _ = write!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} |",
            s.mode.name(),
            s.runs,
            s.reached,
            s.blocked,
            s.missed,
            s.diverged,
            s.planned
        );
        for (m, v) in METRICS.iter().zip(&s.cells) {
            let _ = write!(t, " {:.*} |", m.decimals, v * m.scale);
        }
        t.push('\n');
    }
    t
}

/// The per-run CSV (module doc).
pub fn csv(runs: &[RedundancyRun]) -> String {
    csv_text(&mut ::csv::WriterBuilder::new(), |w| {
        let mut header = vec![
            "scene",
            "links",
            "balls",
            "mode",
            "outcome",
            "plan",
            "plan_evaluations",
        ];
        header.extend(METRICS.iter().map(|m| m.column));
        header.push("reason");
        w.write_record(&header)?;
        for r in runs {
            let mut cells = vec![
                r.scene.to_string(),
                r.links.to_string(),
                r.balls.to_string(),
                r.mode.word().to_string(),
                r.outcome.name().to_string(),
                r.plan.map_or("", |p| p.name()).to_string(),
                r.plan_evaluations.to_string(),
            ];
            cells.extend(r.values.iter().map(|v| v.to_string()));
            cells.push(r.reason.clone());
            w.write_record(&cells)?;
        }
        Ok(())
    })
}
