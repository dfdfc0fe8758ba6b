//! The outputs of learning across trials ([`crate::run::trials`]): `NAME_trials.csv`
//! (one row per trial), the `trials` array of `summary.json` and `NAME_trials.svg`
//! (the errors against the trial, log scale).

use super::plot::{decade_ticks, linear_ticks, Axes, Margins, Plot, Scale, Svg};
use super::{csv_text, num};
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
