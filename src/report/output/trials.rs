//! The outputs of learning across trials ([`crate::run::trials`]): `NAME_trials.csv`
//! (one row per trial), the `trials` array of `summary.json` and `NAME_trials.svg`
//! (the errors against the trial, log scale); the per-trial table of a campaign
//! ([`campaign_table`]); `gains.csv` and the table of a gain sweep ([`gains_csv`],
//! [`gains_table`]).

use super::plot::{decade_ticks, linear_ticks, Axes, Margins, Plot, Scale, Svg};
use super::{csv_text, num};
use crate::report::sweep::gains::GainMap;
use crate::run::trials::TrialRow;
use serde_json::{json, Value};

/// The columns of `NAME_trials.csv`.
const HEADER: [&str; 11] = [
    "trial",
    "outcome",
    "position_error_m",
    "velocity_error_mps",
    "via_position_error_m",
    "via_velocity_error_mps",
    "error_norm",
    "effort_m2ps3",
    "min_clearance_m",
    "filter_interventions",
    "contact_steps",
];

/// The text of `NAME_trials.csv`: one row per trial.
pub fn csv(rows: &[TrialRow]) -> String {
    csv_text(&mut ::csv::WriterBuilder::new(), |w| {
        w.write_record(HEADER)?;
        for r in rows {
            w.write_record([
                r.trial.to_string(),
                r.outcome.name().to_string(),
                num(r.position_error),
                num(r.velocity_error),
                num(r.via_position_error),
                num(r.via_velocity_error),
                num(r.error_norm),
                num(r.effort),
                num(r.min_clearance),
                r.filter_interventions.to_string(),
                r.contact_steps.to_string(),
            ])?;
        }
        Ok(())
    })
}

/// The `trials` array of a run's entry in `summary.json`.
pub fn json(rows: &[TrialRow]) -> Value {
    Value::Array(
        rows.iter()
            .map(|r| {
                json!({
                    "trial": r.trial,
                    "outcome": r.outcome.name().to_string(),
                    "position_error_m": r.position_error,
                    "velocity_error_mps": r.velocity_error,
                    "via_position_error_m": r.via_position_error,
                    "via_velocity_error_mps": r.via_velocity_error,
                    "error_norm": r.error_norm,
                    "effort_m2ps3": r.effort,
                    "min_clearance_m": r.min_clearance,
                    "filter_interventions": r.filter_interventions,
                    "contact_steps": r.contact_steps,
                })
            })
            .collect(),
    )
}

/// A line of the figure: its label, its colour and the figure of a trial it draws.
type Series = (&'static str, &'static str, fn(&TrialRow) -> f64);

/// The smallest error drawn, in m (or m/s): errors below it sit on the bottom edge.
const FLOOR: f64 = 1e-9;

/// `NAME_trials.svg`: the target position error (m) and speed at `T` (m/s) against
/// the trial, on a log scale, titled `name`.
pub fn figure(name: &str, rows: &[TrialRow]) -> String {
    let (width, height) = (560.0, 360.0);
    let frame = Margins::new(72.0, 24.0, 40.0, 56.0).frame(width, height);
    let series: [Series; 2] = [
        ("position error at T (m)", "#1f77b4", |r| r.position_error),
        ("speed at T (m/s)", "#d62728", |r| r.velocity_error),
    ];
    let values = rows
        .iter()
        .flat_map(|r| series.iter().map(move |s| (s.2)(r).max(FLOOR)));
    let (lo, hi) = values.fold((f64::INFINITY, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo_exp, hi_exp) = if hi > 0.0 {
        (lo.log10().floor() as i32, hi.log10().ceil() as i32)
    } else {
        (-9, 0)
    };
    let hi_exp = hi_exp.max(lo_exp + 1);
    let last = rows.len().max(2) as f64;
    let plot = Plot {
        frame,
        x: Scale::linear(1.0, last),
        y: Scale::log(10f64.powi(lo_exp), 10f64.powi(hi_exp)),
    };
    let mut svg = Svg::new(width, height, "");
    svg.text(
        width / 2.0,
        24.0,
        14.0,
        r#" text-anchor="middle""#,
        &format!("{name}: error against trial"),
    );
    let x_ticks = linear_ticks(1.0, last, rows.len().clamp(1, 10), 1.0);
    plot.axes(
        &mut svg,
        &Axes {
            x_ticks: &x_ticks,
            y_ticks: &decade_ticks(lo_exp, hi_exp),
            x_title: Some("trial"),
            y_title: "error",
        },
    );
    for (k, (label, colour, f)) in series.iter().enumerate() {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| plot.p(r.trial as f64, f(r).max(FLOOR)))
            .collect();
        svg.polyline(points, &format!(r#"stroke="{colour}" stroke-width="2""#));
        let y = frame.y + 16.0 + 16.0 * k as f64;
        let x = frame.x + frame.w - 8.0;
        svg.text(
            x,
            y,
            12.0,
            &format!(r#" text-anchor="end" fill="{colour}""#),
            label,
        );
    }
    svg.finish()
}

/// The columns `sweep.csv` and `fuzz.csv` add after their last when their runs learned
/// across trials (`--trials K`): the trials run (count; 1 for a blocked target, empty
/// for a run not started) and the first trial's position error at `T` (m); their other
/// columns are the last trial's.
pub const TRIAL_COLUMNS: [&str; 2] = ["trials", "first_error_m"];

/// The [`TRIAL_COLUMNS`] fields of a run with trial rows `rows`.
pub fn trial_fields(rows: &[TrialRow]) -> [String; 2] {
    match rows.first() {
        None => [String::new(), String::new()],
        Some(first) => [rows.len().to_string(), num(first.position_error)],
    }
}

/// The position error at `T` the campaign table counts runs within, in m (the
/// scenario default tolerance, 1 mm).
pub const WITHIN_M: f64 = 1e-3;

/// The per-trial table of a campaign that learned across trials (`sweep --trials`,
/// `fuzz --trials`), from each run's trial rows (runs that did not learn: empty). Per
/// trial: the runs that learned (more than one trial; a run whose target or via point
/// is blocked runs once, whatever its outcome), how many of them reached and ended
/// within [`WITHIN_M`] of the goal at `T`, their median and largest position error at
/// `T`, and over every run the contacts and the least clearance. Empty when no run had
/// trials.
pub fn campaign_table(runs: &[&[TrialRow]]) -> String {
    use std::fmt::Write;
    let trials = runs.iter().map(|r| r.len()).max().unwrap_or(0);
    if trials <= 1 {
        return String::new();
    }
    let mut out = format!(
        "per trial (the table above is the last trial's):\n{:>5} {:>8} {:>8} {:>16} {:>10} {:>10} {:>8} {:>10}\n",
        "trial",
        "learned",
        "reached",
        "within 1 mm",
        "median mm",
        "largest mm",
        "contacts",
        "least mm"
    );
    for k in 0..trials {
        let all: Vec<&TrialRow> = runs.iter().filter_map(|r| r.get(k)).collect();
        let learned: Vec<&TrialRow> = runs
            .iter()
            .filter(|r| r.len() > 1)
            .filter_map(|r| r.get(k))
            .collect();
        let errors: Vec<f64> = learned.iter().map(|r| r.position_error).collect();
        let within = errors.iter().filter(|e| **e <= WITHIN_M).count();
        let reached = learned
            .iter()
            .filter(|r| r.outcome == crate::run::Outcome::Reached)
            .count();
        let share = if learned.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{within} ({:.1} %)",
                100.0 * within as f64 / learned.len() as f64
            )
        };
        let largest = errors.iter().copied().fold(f64::NAN, f64::max);
        let least = all.iter().map(|r| r.min_clearance).fold(f64::NAN, f64::min);
        let contacts = all.iter().filter(|r| r.contact_steps > 0).count();
        let _ = writeln!(
            out,
            "{:>5} {:>8} {:>8} {share:>16} {:>10.4} {:>10.4} {contacts:>8} {:>10.2}",
            k + 1,
            learned.len(),
            reached,
            crate::report::stats::median(&errors) * 1e3,
            largest * 1e3,
            least * 1e3
        );
    }
    out
}

/// The columns of `gains.csv`.
const GAINS_HEADER: [&str; 10] = [
    "gain",
    "predicted_ratio",
    "measured_ratio",
    "trial",
    "outcome",
    "position_error_m",
    "velocity_error_mps",
    "error_norm",
    "min_clearance_m",
    "contact_steps",
];

/// The text of `gains.csv` (`trajred sweep --gains`): one row per gain and trial, with
/// the gain's predicted ratio `ρ(I − βJ)` and measured ratio `‖e₂‖/‖e₁‖` on each of
/// its rows (empty when not known).
pub fn gains_csv(map: &GainMap) -> String {
    let opt = |x: f64| if x.is_nan() { String::new() } else { num(x) };
    csv_text(&mut ::csv::WriterBuilder::new(), |w| {
        w.write_record(GAINS_HEADER)?;
        for g in &map.runs {
            for r in &g.rows {
                w.write_record([
                    num(g.gain),
                    opt(g.predicted),
                    opt(g.measured()),
                    r.trial.to_string(),
                    r.outcome.name().to_string(),
                    num(r.position_error),
                    num(r.velocity_error),
                    num(r.error_norm),
                    num(r.min_clearance),
                    r.contact_steps.to_string(),
                ])?;
            }
        }
        Ok(())
    })
}

/// The console table of a gain sweep: the boundary on `β` from the measured `J`, then
/// per gain the predicted and measured ratio per trial, whether it converges
/// (`ρ < 1`), the position error at `T` of every trial (mm) and its contacts.
pub fn gains_table(map: &GainMap) -> String {
    use std::fmt::Write;
    let mut out = format!(
        "gain sweep of `{}`: the trials converge for β < {:.3} (ρ(I − βJ) < 1, J measured)\n",
        map.name,
        map.boundary()
    );
    let trials = map.runs.iter().map(|g| g.rows.len()).max().unwrap_or(0);
    let _ = write!(
        out,
        "{:>6} {:>9} {:>9} {:>9}",
        "β", "ρ", "e₂/e₁", "converges"
    );
    for k in 1..=trials {
        let _ = write!(out, " {:>11}", format!("trial {k} mm"));
    }
    let _ = writeln!(out, " {:>8}", "contacts");
    for g in &map.runs {
        let converges = match g.predicted {
            p if p.is_nan() => "-",
            p if p < 1.0 => "yes",
            _ => "no",
        };
        let _ = write!(
            out,
            "{:>6} {:>9.4} {:>9.4} {converges:>9}",
            g.gain,
            g.predicted,
            g.measured()
        );
        for r in &g.rows {
            let _ = write!(out, " {:>11.3e}", r.position_error * 1e3);
        }
        let contacts = g.rows.iter().filter(|r| r.contact_steps > 0).count();
        let _ = writeln!(out, " {contacts:>8}");
    }
    out
}
