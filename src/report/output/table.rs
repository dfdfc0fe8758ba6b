//! The console table: one row per scenario. `filter` counts the samples where the
//! safety filter changed the learned command. Below it, one line per via point (its
//! errors at its time, met or missed) and one per blocked run (why).

use crate::sim::episode::Episode;
use std::fmt::Write;

/// The table text for runs and their wall times (s).
pub fn render(runs: &[(Episode, f64)]) -> String {
    let mut out = String::new();
    let w = runs
        .iter()
        .map(|(e, _)| e.scenario.name.len())
        .fold(12, usize::max);
    let _ = writeln!(
        out,
        "{:<w$} {:<8} {:>10} {:>11} {:>14} {:>8} {:>7} {:>10} {:>10} {:>9}",
        "scenario",
        "outcome",
        "error mm",
        "speed mm/s",
        "clearance mm",
        "contact",
        "filter",
        "peak N·m",
        "iterations",
        "wall ms"
    );
    for (e, wall) in runs {
        let clearance = if e.min_clearance.is_finite() {
            format!("{:.2}", e.min_clearance * 1e3)
        } else {
            "-".to_string()
        };
        let _ = writeln!(
            out,
            "{:<w$} {:<8} {:>10.3} {:>11.3} {:>14} {:>8} {:>7} {:>10.3} {:>10} {:>9.1}",
            e.scenario.name,
            e.outcome.name(),
            e.final_error * 1e3,
            e.final_speed * 1e3,
            clearance,
            e.contact_steps,
            e.filter_interventions,
            e.peak_torque,
            e.iterations,
            wall * 1e3
        );
    }
    for (e, _) in runs {
        via_lines(&mut out, e);
    }
    out
}

/// One line per via point of a run, and the reason of a blocked run.
fn via_lines(out: &mut String, e: &Episode) {
    let name = &e.scenario.name;
    for (k, v) in e.vias.iter().enumerate() {
        let _ = writeln!(
            out,
            "{name}: via {k} at {} s: {:.3} mm, {:.1} mm/s off, {}",
            v.time,
            v.position_error * 1e3,
            v.velocity_error * 1e3,
            if v.met { "met" } else { "missed" }
        );
    }
    if let Some(b) = &e.blocked {
        if !matches!(b.reason, crate::sim::episode::BlockReason::TargetInObstacle) {
            let _ = writeln!(
                out,
                "{name}: {}",
                b.describe(e.scenario.margin, &e.scenario.target)
            );
        }
    }
}
