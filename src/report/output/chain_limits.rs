//! What the torque, joint and speed limits add to an n-link run's outputs
//! ([`crate::run::ChainLimitUse`]), only when the scenario sets a limit (or `stretch`):
//! a run without any keeps every byte.
//!
//! CSV: `tau1_applied..taun_applied` (N·m) after `filter_dtau`, what the motors applied
//! (the `tau` columns saturated at the torque limits; the `tau` columns are the
//! command), as the two-link CSV's `tau1_applied,tau2_applied`.
//!
//! `summary.json`: per-link arrays of length `n`, `torque_limit_nm`,
//! `joint_limits_rad`, `velocity_limit_radps` (`null` where none),
//! `plan_peak_torque_nm` (the plan's largest `|Γᵢ|` at its samples), `saturated_steps`,
//! `joint_limit_steps`, `speed_limit_steps` (rows that met a limit); `least_duration_s`
//! (the shortest horizon whose plan keeps the limits, searched when the plan over `T`
//! breaks a torque or speed limit; `null` otherwise), `stretched_to_s` (the horizon run
//! instead, `stretch`), `stretch_plans` (plans the search built); a limit block's
//! `blocked_reason` (`torque limit`, `joint limit`, `speed limit`), `blocked_joint` (1 at
//! the base) and `blocked_message`.
//!
//! Console: the `peak N·m` cell reads `peak/limit` when the joint of the largest peak
//! has a torque limit.

use crate::run::{Blocked, ChainEpisode};
use serde_json::{json, Value};
use std::fmt::Write;

/// True when the run's outputs carry its limits (some limit or `stretch` set).
pub fn shown(e: &ChainEpisode) -> bool {
    e.scenario.arm.has_limits() || e.scenario.stretch
}

/// The CSV header's applied-torque columns of an `n`-link run (`,tau1_applied,…`).
pub fn applied_header(n: usize) -> String {
    let mut h = String::new();
    for i in 1..=n {
        let _ = write!(h, ",tau{i}_applied");
    }
    h
}

/// The keys the limits add to the summary of `e` (module doc); none when not
/// [`shown`].
pub fn summary_keys(e: &ChainEpisode) -> Value {
    if !shown(e) {
        return json!({});
    }
    let s = &e.scenario;
    let a = &s.arm;
    let l = &e.limits;
    let steps = |f: fn(&crate::run::LimitSteps) -> usize| l.steps.iter().map(f).collect::<Vec<_>>();
    let blocked = l.blocked.as_ref().map(|reason| {
        let b = Blocked {
            reason: reason.clone(),
            obstacle: 0,
            obstacles: Vec::new(),
            clearance_at_target: f64::NAN,
            stop: s.start_position(),
        };
        (
            reason.joint().map(|j| j + 1),
            b.describe(s.margin, &s.target),
        )
    });
    json!({
        "torque_limit_nm": a.torque_limits,
        "joint_limits_rad": a.joint_limits,
        "velocity_limit_radps": a.velocity_limits,
        "plan_peak_torque_nm": l.plan_peak_torque,
        "saturated_steps": steps(|s| s.saturated),
        "joint_limit_steps": steps(|s| s.joint_limit),
        "speed_limit_steps": steps(|s| s.speed_limit),
        "least_duration_s": l.stretch.least_duration,
        "stretched_to_s": l.stretch.stretched_to,
        "stretch_plans": l.stretch.plans,
        "blocked_joint": blocked.as_ref().and_then(|b| b.0),
        "blocked_message": blocked.map(|b| b.1),
    })
}

/// The reason word of a run blocked by a limit, when it was.
pub fn blocked_reason(e: &ChainEpisode) -> Option<&'static str> {
    e.limits.blocked.as_ref().map(|b| b.name())
}

/// The console's `peak N·m` cell: the largest peak (N·m, two decimals), as
/// `peak/limit` when its joint has a torque limit.
pub fn peak_cell(e: &ChainEpisode, peaks: &[f64]) -> String {
    let (joint, peak) =
        peaks
            .iter()
            .enumerate()
            .fold((0, 0.0_f64), |b, (i, p)| if *p > b.1 { (i, *p) } else { b });
    match e.scenario.arm.torque_limits.get(joint).copied().flatten() {
        Some(limit) => format!("{peak:.2}/{limit}"),
        None => format!("{peak:.2}"),
    }
}
