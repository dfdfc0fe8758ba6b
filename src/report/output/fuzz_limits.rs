//! The limited fuzz's outputs: `fuzz.csv` (the static fuzz's columns and nine more,
//! one row a scene, deterministic) and the console table
//! ([`crate::report::fuzz::limits`]).
//!
//! The nine columns after the static fuzz's ([`super::fuzz::HEADER`]):
//! `unlimited_peak1_nm`, `unlimited_peak2_nm` (the unlimited plan's peak `|Γᵢ|`, N·m),
//! `torque_limit1_nm`, `torque_limit2_nm` (empty: none), `limit_block` (`torque limit
//! (plan)`, `torque limit (holding)`, `other limit`, `not a limit`, or empty when not
//! blocked), `least_duration_s` (s; empty: none), `saturated_steps` (both links),
//! `plan_peak1_nm`, `plan_peak2_nm` (the plan followed, N·m).

use super::fuzz::{opt, pct, quoted};
use crate::report::fuzz::limits::{LimitBlock, LimitedRun};
use crate::report::fuzz::FuzzSettings;
use crate::report::sweep::SweepOutcome;
use crate::run::Outcome;
use std::fmt::Write;

/// The columns after the static fuzz's.
pub const EXTRA: &str = "unlimited_peak1_nm,unlimited_peak2_nm,torque_limit1_nm,torque_limit2_nm,\
limit_block,least_duration_s,saturated_steps,plan_peak1_nm,plan_peak2_nm";

/// The least clearance a run within its limits should keep, in m (issue 17).
pub const LEAST_CLEARANCE_M: f64 = 1e-3;

/// The text of the limited fuzz's `fuzz.csv`.
pub fn csv(runs: &[LimitedRun]) -> String {
    super::fuzz::csv_with(runs, EXTRA, |r| &r.run, extra_cells)
}

/// A run's cells of the [`EXTRA`] columns.
fn extra_cells(r: &LimitedRun) -> Vec<String> {
    let limit = |l: Option<f64>| l.map_or(String::new(), opt);
    vec![
        opt(r.peaks[0]),
        opt(r.peaks[1]),
        limit(r.limits[0]),
        limit(r.limits[1]),
        r.block.map_or("", |b| b.name()).to_string(),
        r.least_duration.map_or(String::new(), opt),
        if r.run.started() {
            r.saturated_steps.to_string()
        } else {
            String::new()
        },
        opt(r.plan_peaks[0]),
        opt(r.plan_peaks[1]),
    ]
}

/// A line of the table: a name and a figure.
fn line(out: &mut String, name: &str, cell: String) {
    let _ = writeln!(out, "{name:<58} {cell:>16}");
}

/// True when the run ended `outcome`.
fn ended(r: &LimitedRun, outcome: Outcome) -> bool {
    r.run.outcome == SweepOutcome::Run(outcome)
}

/// True when the run was planned within its limits and moved (not blocked).
fn within(r: &LimitedRun) -> bool {
    r.run.started() && r.block.is_none()
}

/// The console table: the outcomes, the blocks by kind (a torque-limit block of the
/// plan with and without a least duration), and for the runs planned within their
/// limits the ones that saturated a motor, touched an obstacle or came within
/// [`LEAST_CLEARANCE_M`]; then the scenes not run.
pub fn table(settings: &FuzzSettings, runs: &[LimitedRun]) -> String {
    let n = runs.iter().filter(|r| r.run.started()).count();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "trajred fuzz --limits --seed {}{}: {} scenes, torque limits at {:.0}–{:.0} % of \
         the unlimited plan's peaks",
        settings.seed,
        if settings.filter { "" } else { " --no-filter" },
        runs.len(),
        100.0 * crate::report::fuzz::limits::FRACTIONS[0],
        100.0 * crate::report::fuzz::limits::FRACTIONS[1],
    );
    let share = |k: usize, of: usize| format!("{k} ({})", pct(k, of));
    let count = |f: &dyn Fn(&LimitedRun) -> bool| runs.iter().filter(|r| f(r)).count();
    line(&mut out, "run", n.to_string());
    for o in [
        Outcome::Reached,
        Outcome::Blocked,
        Outcome::Stopped,
        Outcome::Missed,
        Outcome::Diverged,
    ] {
        line(&mut out, o.name(), share(count(&|r| ended(r, o)), n));
        if o == Outcome::Blocked {
            let plan = |r: &LimitedRun| r.block == Some(LimitBlock::TorquePlan);
            let found = count(&|r| plan(r) && r.least_duration.is_some());
            line(
                &mut out,
                "  torque limit (plan), with least_duration_s",
                found.to_string(),
            );
            let none = count(&|r| plan(r) && r.least_duration.is_none());
            line(
                &mut out,
                "  torque limit (plan), none up to 16 T",
                none.to_string(),
            );
            for (name, b) in [
                (
                    "  torque limit (holding torque at the target)",
                    LimitBlock::TorqueHolding,
                ),
                ("  joint or speed limit", LimitBlock::OtherLimit),
                (
                    "  not a limit (target, via point, route)",
                    LimitBlock::Other,
                ),
            ] {
                line(&mut out, name, count(&|r| r.block == Some(b)).to_string());
            }
        }
    }
    within_lines(&mut out, runs);
    not_run(&mut out, runs);
    out
}

/// The lines on the runs planned within their limits (not blocked).
fn within_lines(out: &mut String, runs: &[LimitedRun]) {
    let moved: Vec<&LimitedRun> = runs.iter().filter(|r| within(r)).collect();
    let k = |f: &dyn Fn(&LimitedRun) -> bool| moved.iter().filter(|r| f(r)).count().to_string();
    line(
        out,
        "planned within the limits (not blocked)",
        moved.len().to_string(),
    );
    line(
        out,
        "  with saturated_steps > 0",
        k(&|r| r.saturated_steps > 0),
    );
    line(out, "  with a contact", k(&|r| r.run.contact_steps > 0));
    line(
        out,
        "  closer than 1 mm",
        k(&|r| r.run.min_clearance < LEAST_CLEARANCE_M),
    );
    let closest = moved
        .iter()
        .filter(|r| r.run.min_clearance.is_finite())
        .min_by(|a, b| a.run.min_clearance.total_cmp(&b.run.min_clearance))
        .map_or("-".into(), |r| {
            format!("{:.3} (#{})", r.run.min_clearance * 1e3, r.run.scene.index)
        });
    line(out, "  closest approach, mm (scene)", closest);
    let ratio = |r: &&LimitedRun| r.least_duration.map(|t| t / r.run.scene.duration);
    let mut ratios: Vec<f64> = runs.iter().filter_map(|r| ratio(&r)).collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios
        .get(ratios.len() / 2)
        .map_or("-".into(), |m| format!("{m:.3}"));
    line(out, "least_duration_s / T, median", median);
}

/// The scenes not run (rejected, failed, panicked), and the first one's reason.
fn not_run(out: &mut String, runs: &[LimitedRun]) {
    let mut rest = runs.iter().filter(|r| !r.run.started());
    let first = rest.next();
    let k = first.map_or(0, |_| 1 + rest.count());
    line(out, "not run (rejected, failed or panicked)", k.to_string());
    if let Some(r) = first {
        let what = format!("{} {}", r.run.outcome.name(), quoted(&r.run.reason));
        line(out, &format!("  first: scene {}", r.run.scene.index), what);
    }
}
