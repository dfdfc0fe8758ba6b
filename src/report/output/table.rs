//! The console table: one row per scenario. `filter` counts the samples where the
//! safety filter changed the learned command. `peak N·m` is the largest commanded joint
//! torque; when that joint has a `torque_limit_nm`, the cell shows it as
//! `peak/limit`. A `!` after it (in the space before the next column, so the layout is
//! unchanged) marks a run whose command exceeded a link's limit (the motor saturated);
//! a footnote under the table names the link, its peak and its limit.
//! Below it, one line per via point (its errors at its time, met or missed) and one per
//! blocked run (why: the target, a via point or the route).

use crate::run::Episode;
use std::fmt::Write;

/// The peak torque of one joint over a run, against the limit its link gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkTorque {
    /// Largest |torque| of the joint that drives the link, over every row, in N·m.
    pub peak: f64,
    /// The link's `torque_limit_nm`, in N·m (`None`: no limit given).
    pub limit: Option<f64>,
    /// True when a limit is given and the peak is above it.
    pub exceeded: bool,
}

/// The peak torque of each joint of a run (link 1 from the base, link 2 to the tip),
/// against the scenario's per-link limits. The motors saturate at the limits; the
/// peaks are of the command.
pub fn link_torques(e: &Episode) -> [LinkTorque; 2] {
    std::array::from_fn(|i| {
        let peak = e.rows.iter().map(|r| r.tau[i].abs()).fold(0.0, f64::max);
        let limit = e.scenario.torque_limits[i];
        LinkTorque {
            peak,
            limit,
            exceeded: limit.is_some_and(|l| peak > l),
        }
    })
}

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
    let mut over = Vec::new();
    for (e, wall) in runs {
        let clearance = if e.min_clearance.is_finite() {
            format!("{:.2}", e.min_clearance * 1e3)
        } else {
            "-".to_string()
        };
        let torques = link_torques(e);
        for (i, t) in torques.iter().enumerate() {
            if let (true, Some(limit)) = (t.exceeded, t.limit) {
                over.push(format!(
                    "{} link {}: {:.3} N·m > {} N·m",
                    e.scenario.name,
                    i + 1,
                    t.peak,
                    limit
                ));
            }
        }
        let flag = if torques.iter().any(|t| t.exceeded) {
            "!"
        } else {
            " "
        };
        let _ = writeln!(
            out,
            "{:<w$} {:<8} {:>10.3} {:>11.3} {:>14} {:>8} {:>7} {:>10}{flag}{:>10} {:>9.1}",
            e.scenario.name,
            e.outcome.name(),
            e.final_error * 1e3,
            e.final_speed * 1e3,
            clearance,
            e.contact_steps,
            e.filter_interventions,
            peak_cell(e.peak_torque, &torques),
            e.iterations,
            wall * 1e3
        );
    }
    if !over.is_empty() {
        let _ = writeln!(
            out,
            "! commanded joint torque above the link's torque_limit_nm (the motor saturated at it): {}",
            over.join("; ")
        );
    }
    for (e, _) in runs {
        via_lines(&mut out, e);
    }
    out
}

/// The `peak N·m` cell: the overall peak (N·m, 3 decimals), as `peak/limit` (2
/// decimals) when the joint that gives it has a torque limit.
fn peak_cell(peak: f64, torques: &[LinkTorque; 2]) -> String {
    let joint = if torques[0].peak >= torques[1].peak {
        0
    } else {
        1
    };
    match torques[joint].limit {
        Some(limit) => format!("{peak:.2}/{limit}"),
        None => format!("{peak:.3}"),
    }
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
    // Every blocked run says why: the target, a via point or the route.
    if let Some(b) = &e.blocked {
        let least = match (b.reason.joint(), e.stretch.least_duration) {
            (Some(_), Some(t)) => format!("; least duration {t:.3} s"),
            _ => String::new(),
        };
        let _ = writeln!(
            out,
            "{name}: {}{least}",
            b.describe(e.scenario.margin, &e.scenario.target)
        );
    }
    if let Some(t) = e.stretch.stretched_to {
        let least = e.stretch.least_duration.unwrap_or(t);
        let _ = writeln!(
            out,
            "{name}: stretched to {t:.3} s, the least duration whose plan keeps half its \
             margin inside the limits (least duration {least:.3} s; {} plans)",
            e.stretch.plans
        );
    } else if e.scenario.stretch && e.stretch.plans > 0 && e.blocked.is_some() {
        let _ = writeln!(
            out,
            "{name}: no horizon up to {}x T keeps the limits ({} plans); not stretched",
            crate::run::STRETCH_CAP,
            e.stretch.plans
        );
    }
}
