//! The n-link fuzz's outputs ([`crate::report::fuzz::chain`]): `fuzz.csv` (the static
//! fuzz's columns and five more, one row a scene, deterministic) and the console table.
//!
//! The five columns after the static fuzz's ([`super::fuzz::HEADER`], where
//! `min_clearance_m` is the least whole-arm clearance recomputed from the run's CSV
//! `q1..qn`, `via` is always `no`, `target_clearance_m` is the clearance of the
//! obstacle-free least-norm plan's predicted last pose, and `min_abs_sin_q2` is
//! empty): `links` (count), `joint_task`, `plan` (`least-norm`, `planned`, `none
//! found`), `plan_evaluations` (count), `min_singular_value_m` (smallest singular value
//! of `J` over the run, m).

use super::csv_text;
use super::fuzz::{opt, pct, quoted, row};
use crate::report::fuzz::chain::ChainFuzzRun;
use crate::report::sweep::SweepOutcome;
use crate::run::{ChainPlanKind, Outcome};
use ::csv::{QuoteStyle, WriterBuilder};
use std::fmt::Write;

/// The columns after the static fuzz's.
pub const EXTRA: &str = "links,joint_task,plan,plan_evaluations,min_singular_value_m";

/// The least clearance a run should keep, in m (issue 19).
pub const LEAST_CLEARANCE_M: f64 = 1e-3;

/// The text of the n-link fuzz's `fuzz.csv`.
pub fn csv(runs: &[ChainFuzzRun]) -> String {
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        let header = format!("{},{EXTRA}", super::fuzz::HEADER);
        w.write_record(header.split(','))?;
        for r in runs {
            w.write_record(cells(r))?;
        }
        Ok(())
    })
}

/// The cells of a run's row: the static fuzz's, then [`EXTRA`]'s.
pub fn cells(r: &ChainFuzzRun) -> Vec<String> {
    let mut cells: Vec<String> = row(&r.run).into_iter().collect();
    cells.extend([
        r.links.to_string(),
        r.joint_task.to_string(),
        r.plan.map_or("", |p| p.name()).to_string(),
        r.plan_evaluations.to_string(),
        opt(r.min_singular_value),
    ]);
    cells
}

/// A line of the table: a name and a figure.
pub(super) fn line(out: &mut String, name: &str, cell: String) {
    let _ = writeln!(out, "{name:<52} {cell:>18}");
}

/// The console table of `fuzz --links links --seed seed`: the outcomes of the started
/// runs, the plans followed, the contacts and the least clearance (recomputed from the
/// CSV's joint angles), then the scenes not run.
pub fn table((links, seed): (usize, u64), runs: &[ChainFuzzRun]) -> String {
    let started: Vec<&ChainFuzzRun> = runs.iter().filter(|r| r.run.started()).collect();
    let n = started.len();
    let mut out = String::new();
    let balls = runs.iter().map(|r| r.run.scene.shapes.len()).sum::<usize>();
    let _ = writeln!(
        out,
        "trajred fuzz --links {links} --seed {seed}: {} scenes, {balls} balls",
        runs.len()
    );
    let share = |k: usize| format!("{k} ({})", pct(k, n));
    let count = |f: &dyn Fn(&ChainFuzzRun) -> bool| started.iter().filter(|r| f(r)).count();
    line(&mut out, "run", n.to_string());
    for o in [
        Outcome::Reached,
        Outcome::Blocked,
        Outcome::Stopped,
        Outcome::Missed,
        Outcome::Diverged,
    ] {
        let k = count(&|r| r.run.outcome == SweepOutcome::Run(o));
        let name = match o {
            Outcome::Blocked => "blocked (no route found within budget)",
            o => o.name(),
        };
        line(&mut out, name, share(k));
    }
    for p in [ChainPlanKind::LeastNorm, ChainPlanKind::Planned] {
        let k = count(&|r| r.plan == Some(p));
        line(&mut out, &format!("plan: {}", p.name()), share(k));
    }
    // The sampling route's line only where it was used, so a table without one keeps
    // its bytes.
    let routed = count(&|r| r.plan == Some(ChainPlanKind::Routed));
    if routed > 0 {
        line(
            &mut out,
            "plan: routed (sampling route + descent)",
            share(routed),
        );
    }
    line(
        &mut out,
        "with a contact",
        count(&|r| r.run.contact_steps > 0).to_string(),
    );
    line(
        &mut out,
        "closer than 1 mm (from the CSV's q)",
        count(&|r| r.run.min_clearance < LEAST_CLEARANCE_M).to_string(),
    );
    let closest = started
        .iter()
        .filter(|r| r.run.min_clearance.is_finite())
        .min_by(|a, b| a.run.min_clearance.total_cmp(&b.run.min_clearance))
        .map_or("-".into(), |r| {
            format!("{:.3} (#{})", r.run.min_clearance * 1e3, r.run.scene.index)
        });
    line(&mut out, "least clearance, mm (scene)", closest);
    let mut rest = runs.iter().filter(|r| !r.run.started());
    let first = rest.next();
    let k = first.map_or(0, |_| 1 + rest.count());
    line(
        &mut out,
        "not run (rejected, failed or panicked)",
        k.to_string(),
    );
    if let Some(r) = first {
        let what = format!("{} {}", r.run.outcome.name(), quoted(&r.run.reason));
        line(
            &mut out,
            &format!("  first: scene {}", r.run.scene.index),
            what,
        );
    }
    out
}
