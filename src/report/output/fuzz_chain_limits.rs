//! The outputs of `trajred fuzz --links N --limits`
//! ([`crate::report::fuzz::chain_limits`]): `fuzz.csv` (the n-link fuzz's columns and
//! six more, one row a scene, deterministic) and the console table.
//!
//! The six columns after the n-link fuzz's ([`super::fuzz_chain::EXTRA`]):
//! `limit_block` (`torque limit (plan)`, `torque limit (holding)`, `other limit`, empty
//! when not blocked by a limit), `least_duration_s`, `stretched_to_s`,
//! `saturated_steps` (all links), and per joint, `;`-separated, `torque_limits_nm`
//! (empty: none) and `plan_peaks_nm` (the plan run or blocked, N·m).

use super::csv_text;
use super::fuzz::{opt, pct, row};
use super::fuzz_chain::{EXTRA, LEAST_CLEARANCE_M};
use crate::report::fuzz::chain_limits::ChainLimitedRun;
use crate::report::fuzz::limits::LimitBlock;
use crate::report::sweep::SweepOutcome;
use crate::run::Outcome;
use ::csv::{QuoteStyle, WriterBuilder};
use std::fmt::Write;

/// The columns after the n-link fuzz's.
pub const LIMITS_EXTRA: &str =
    "limit_block,least_duration_s,stretched_to_s,saturated_steps,torque_limits_nm,plan_peaks_nm";

/// `;`-joined figures, empty cells for `None`.
fn joined(xs: impl Iterator<Item = Option<f64>>) -> String {
    xs.map(|x| x.map_or(String::new(), opt))
        .collect::<Vec<_>>()
        .join(";")
}

/// The text of `fuzz --links N --limits`'s `fuzz.csv`.
pub fn csv(runs: &[ChainLimitedRun]) -> String {
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        let header = format!("{},{EXTRA},{LIMITS_EXTRA}", super::fuzz::HEADER);
        w.write_record(header.split(','))?;
        for r in runs {
            let c = &r.run;
            let mut cells: Vec<String> = row(&c.run).into_iter().collect();
            cells.extend([
                c.links.to_string(),
                c.joint_task.to_string(),
                c.plan.map_or("", |p| p.name()).to_string(),
                c.plan_evaluations.to_string(),
                opt(c.min_singular_value),
                r.block.map_or("", |b| b.name()).to_string(),
                r.least_duration.map_or(String::new(), opt),
                r.stretched_to.map_or(String::new(), opt),
                r.saturated_steps.to_string(),
                joined(r.limits.iter().copied()),
                joined(r.plan_peaks.iter().map(|p| Some(*p))),
            ]);
            w.write_record(cells)?;
        }
        Ok(())
    })
}

/// The console table of `fuzz --links links --limits --seed seed`: the outcomes of the
/// started runs, the limit blocks and their least durations, and what the runs within
/// the limits kept (no saturated sample, no contact, ≥ 1 mm).
pub fn table((links, seed, stretch): (usize, u64, bool), runs: &[ChainLimitedRun]) -> String {
    let started: Vec<&ChainLimitedRun> = runs.iter().filter(|r| r.run.run.started()).collect();
    let n = started.len();
    let mut out = String::new();
    let flag = if stretch { " --stretch" } else { "" };
    let _ = writeln!(
        out,
        "trajred fuzz --links {links} --limits{flag} --seed {seed}: {} scenes, {} limited",
        runs.len(),
        runs.iter()
            .filter(|r| r.limits.iter().any(Option::is_some))
            .count()
    );
    let share = |k: usize| format!("{k} ({})", pct(k, n));
    let count = |f: &dyn Fn(&ChainLimitedRun) -> bool| started.iter().filter(|r| f(r)).count();
    let line = |out: &mut String, name: &str, cell: String| {
        let _ = writeln!(out, "{name:<52} {cell:>18}");
    };
    line(&mut out, "run", n.to_string());
    let is = |r: &ChainLimitedRun, o: Outcome| r.run.run.outcome == SweepOutcome::Run(o);
    line(
        &mut out,
        "reached",
        share(count(&|r| is(r, Outcome::Reached))),
    );
    for b in [
        LimitBlock::TorquePlan,
        LimitBlock::TorqueHolding,
        LimitBlock::OtherLimit,
    ] {
        let k = count(&|r| r.block == Some(b));
        line(&mut out, &format!("blocked: {}", b.name()), share(k));
    }
    let least = count(&|r| r.block == Some(LimitBlock::TorquePlan) && r.least_duration.is_some());
    line(&mut out, "  with a least duration", least.to_string());
    let route = count(&|r| is(r, Outcome::Blocked) && r.block.is_none());
    line(
        &mut out,
        "blocked: no route found within budget",
        share(route),
    );
    line(
        &mut out,
        "stretched",
        count(&|r| r.stretched_to.is_some()).to_string(),
    );
    for o in [Outcome::Stopped, Outcome::Missed, Outcome::Diverged] {
        line(&mut out, o.name(), share(count(&|r| is(r, o))));
    }
    let within = |r: &ChainLimitedRun| !is(r, Outcome::Blocked);
    let saturated = count(&|r| within(r) && r.saturated_steps > 0);
    line(
        &mut out,
        "not blocked, with a saturated sample",
        saturated.to_string(),
    );
    let touched = count(&|r| r.run.run.contact_steps > 0);
    line(&mut out, "with a contact", touched.to_string());
    let close = count(&|r| within(r) && r.run.run.min_clearance < LEAST_CLEARANCE_M);
    line(
        &mut out,
        "not blocked, closer than 1 mm (from the CSV's q)",
        close.to_string(),
    );
    let not_run = runs.len() - n;
    line(
        &mut out,
        "not run (rejected, failed or panicked)",
        not_run.to_string(),
    );
    out
}
