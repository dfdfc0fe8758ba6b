//! The moving fuzz's outputs: `fuzz.csv` (the static fuzz's columns and seven more,
//! one row a scene, deterministic) and the console table by class
//! ([`crate::report::fuzz::moving`]).
//!
//! The seven columns after the static fuzz's ([`super::fuzz::HEADER`]): `class`
//! (`passable` or `threat`, empty when not run); `prediction`; `hold_s` (s);
//! `motions` (each obstacle's motion, joined by `+`); `contact_kind` (`appeared on
//! arm`, `other`, or empty without contact); `target_clear` (`yes` when the arm at the
//! target clears every obstacle by the margin over `[T, T + hold]`, where they truly
//! are); `end_speed_mps` (the smaller of the last sample's and the last 100 ms mean
//! end-effector speed, m/s); `evasions` (count).

use super::fuzz::{kinds, opt, pct, quoted};
use crate::report::fuzz::moving::{ended, Class, ContactKind, MovingRun};
use crate::report::fuzz::{FuzzRun, FuzzSettings};
use crate::report::sweep::SweepOutcome;
use crate::run::{Outcome, BLOCKED_REST_SPEED_MPS};
use std::fmt::Write;

/// The columns after the static fuzz's.
pub const EXTRA: &str =
    "class,prediction,hold_s,motions,contact_kind,target_clear,end_speed_mps,evasions";

/// The text of the moving fuzz's `fuzz.csv`.
pub fn csv(runs: &[MovingRun]) -> String {
    super::fuzz::csv_with(runs, EXTRA, |r| &r.run, extra_cells)
}

/// A run's cells of the [`EXTRA`] columns.
fn extra_cells(r: &MovingRun) -> Vec<String> {
    let ran = r.class.is_some();
    vec![
        r.class.map_or("", |c| c.name()).to_string(),
        r.prediction.to_string(),
        opt(r.hold),
        r.motions.join("+"),
        match r.contact {
            Some(ContactKind::AppearedOnArm) => "appeared on arm",
            Some(ContactKind::Other) => "other",
            None => "",
        }
        .to_string(),
        if !ran {
            String::new()
        } else if r.target_clear {
            "yes".into()
        } else {
            "no".into()
        },
        opt(r.end_speed),
        if ran {
            r.evasions.to_string()
        } else {
            String::new()
        },
    ]
}

/// A line of the table: a name and one figure per class.
fn line(out: &mut String, name: &str, cells: [String; 2]) {
    let _ = writeln!(out, "{name:<44} {:>16} {:>16}", cells[0], cells[1]);
}

/// `k` and its share of `of`.
fn share(k: usize, of: usize) -> String {
    format!("{k} ({})", pct(k, of))
}

/// The console table: per class (passable, threat) the outcomes, the contacts by
/// whose they were, the closest approach, `blocked` while moving, `blocked` for its
/// target with the target clear over `[T, T + hold]`, and the evasions in the hold; then the scenes
/// not run.
pub fn table(settings: &FuzzSettings, runs: &[MovingRun]) -> String {
    let of = |c: Class| runs.iter().filter(move |r| r.class == Some(c));
    let classes = [Class::Passable, Class::Threat];
    let n = classes.map(|c| of(c).count());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "trajred fuzz --moving --seed {}{}: {} scenes, {} passable, {} threat",
        settings.seed,
        if settings.filter { "" } else { " --no-filter" },
        runs.len(),
        n[0],
        n[1]
    );
    line(&mut out, "", classes.map(|c| c.name().to_string()));
    let count = |f: &dyn Fn(&MovingRun) -> bool| {
        let k = classes.map(|c| of(c).filter(|r| f(r)).count());
        [share(k[0], n[0]), share(k[1], n[1])]
    };
    for o in [
        Outcome::Reached,
        Outcome::Blocked,
        Outcome::Stopped,
        Outcome::Missed,
        Outcome::Diverged,
    ] {
        line(&mut out, o.name(), count(&|r| ended(r, o)));
        if o == Outcome::Blocked {
            blocked_kinds(&mut out, runs);
        }
    }
    line(&mut out, "contact (any)", count(&|r| r.contact.is_some()));
    let kind = |k: ContactKind| move |r: &MovingRun| r.contact == Some(k);
    line(
        &mut out,
        "  an obstacle appearing on the arm",
        count(&kind(ContactKind::AppearedOnArm)),
    );
    line(&mut out, "  other", count(&kind(ContactKind::Other)));
    let moving = |r: &MovingRun| ended(r, Outcome::Blocked) && r.end_speed > BLOCKED_REST_SPEED_MPS;
    line(&mut out, "blocked while moving (> 1 cm/s)", count(&moving));
    let clear = |r: &MovingRun| {
        ended(r, Outcome::Blocked) && r.target_clear && r.run.reason.starts_with("target blocked")
    };
    line(
        &mut out,
        "blocked (target), target clear in [T, T+hold]",
        count(&clear),
    );
    line(
        &mut out,
        "with evasions in the hold",
        count(&|r| r.evasions > 0),
    );
    let closest = classes.map(|c| {
        of(c)
            .filter(|r| r.run.min_clearance.is_finite())
            .min_by(|a, b| a.run.min_clearance.total_cmp(&b.run.min_clearance))
            .map_or("-".into(), |r| {
                format!("{:.3} (#{})", r.run.min_clearance * 1e3, r.run.scene.index)
            })
    });
    line(&mut out, "closest approach, mm (scene)", closest);
    not_run(&mut out, runs);
    out
}

/// The blocked runs of each class by kind of reason, one line a kind.
fn blocked_kinds(out: &mut String, runs: &[MovingRun]) {
    let of = |c: Class| -> Vec<FuzzRun> {
        runs.iter()
            .filter(|r| r.class == Some(c))
            .map(|r| r.run.clone())
            .collect()
    };
    let (p, t) = (of(Class::Passable), of(Class::Threat));
    let blocked = SweepOutcome::Run(Outcome::Blocked);
    let (kp, kt) = (kinds(&p, blocked), kinds(&t, blocked));
    let mut names: Vec<&String> = kp.iter().chain(&kt).map(|(k, _)| k).collect();
    names.sort();
    names.dedup();
    let get = |list: &[(String, usize)], k: &str| {
        list.iter()
            .find(|(x, _)| x == k)
            .map_or(0, |(_, n)| *n)
            .to_string()
    };
    for k in names {
        line(out, &format!("  {k}"), [get(&kp, k), get(&kt, k)]);
    }
}

/// The scenes not run (rejected, failed, panicked), with the first one's reason.
fn not_run(out: &mut String, runs: &[MovingRun]) {
    let rest: Vec<&MovingRun> = runs.iter().filter(|r| r.class.is_none()).collect();
    let _ = write!(
        out,
        "not run (rejected, failed or panicked): {}",
        rest.len()
    );
    match rest.first() {
        Some(r) => {
            let _ = writeln!(
                out,
                "; first: scene {} {} {}",
                r.run.scene.index,
                r.run.outcome.name(),
                quoted(&r.run.reason)
            );
        }
        None => out.push('\n'),
    }
}
