//! The outputs of an n-link run ([`ChainEpisode`], 3 to 6 links): its CSV, its entry of
//! `summary.json` and its line of the console table.
//!
//! CSV columns: `t` (s); `q1..qn` (rad, each relative to the previous link);
//! `dq1..dqn` (rad/s); `tau1..taun` (N·m, applied over the step that starts at the
//! row); `taun1..taunn` (N·m) its null-space part `Γ_N` (eq. 7); `x,y` (m, from the
//! engine's pose of the last link) and `vx,vy` (m/s) of the end effector;
//! `x_plan,y_plan,vx_plan,vy_plan` the plan's sample; `ax_cmd,ay_cmd` the task-space
//! command `ν` (m/s²); `clearance` the exact minimum link–obstacle distance of the
//! engine state (m, `inf` without obstacles) and `contact` 1 when Rapier's narrow phase
//! held a link–obstacle contact point with distance ≤ 0 (obstacles are static, listed
//! in `summary.json`); `filter_active` 1 when the safety filter changed the
//! controller's torque at the row ([`crate::control::safety::ChainSafetyFilter`]; the
//! `tau` columns are what was applied, `taun` the controller's null-space part before
//! the filter) and `filter_dtau` how much (N·m, `‖Γ − Γ_c‖`).
//!
//! `summary.json` keys as the two-link runs have them where they mean the same
//! (`outcome`, `final_error_m`, `final_speed_mps`, `peak_tracking_error_m`, `robot`,
//! `start_q_rad`, `target_m`, …), per-link arrays of length `n` (`start_q_rad`,
//! `final_q_rad`, `peak_torque_nm`, `peak_null_torque_nm`), the joint task, the
//! smallest singular value of `J` and the whole-arm clearance along the predicted
//! internal motion and the run, the safety filter's counts (`filter_interventions`,
//! `filter_infeasible_steps`, the two-link names) and whether it was on
//! (`safety_filter`), and the obstacles. A scene with moving obstacles adds what
//! [`super::chain_moving`] says.

use super::json::{arm, extend, obstacle, to_text};
use super::{csv_text, num};
use crate::model::chain::JointVector;
use crate::run::{ChainEpisode, ChainPlanKind, ChainRow, NO_ROUTE_WITHIN_BUDGET};
use serde_json::{json, Value};
use std::fmt::Write;

/// The CSV header of an `n`-link run.
pub fn header(n: usize) -> String {
    let mut h = String::from("t");
    for name in ["q", "dq", "tau", "taun"] {
        for i in 1..=n {
            let _ = write!(h, ",{name}{i}");
        }
    }
    h.push_str(
        ",x,y,vx,vy,x_plan,y_plan,vx_plan,vy_plan,ax_cmd,ay_cmd,clearance,contact,filter_active,\
         filter_dtau",
    );
    h
}

/// The CSV text of an n-link run.
pub fn csv(e: &ChainEpisode) -> String {
    let n = e.scenario.arm.chain.n();
    let limits = super::chain_limits::shown(e);
    let mut head = header(n);
    if limits {
        head.push_str(&super::chain_limits::applied_header(n));
    }
    head.push_str(&super::chain_moving::header(e));
    csv_text(&mut ::csv::WriterBuilder::new(), |w| {
        w.write_record(head.split(','))?;
        for r in &e.rows {
            w.write_field(num(r.t))?;
            for v in [&r.q, &r.qd, &r.tau, &r.tau_null] {
                for x in v.iter().take(n) {
                    w.write_field(num(*x))?;
                }
            }
            let rest = [
                r.x.x,
                r.x.y,
                r.v.x,
                r.v.y,
                r.x_plan.x,
                r.x_plan.y,
                r.v_plan.x,
                r.v_plan.y,
                r.a_cmd.x,
                r.a_cmd.y,
                r.clearance,
            ];
            for x in rest {
                w.write_field(num(x))?;
            }
            w.write_field(u8::from(r.contact).to_string())?;
            w.write_field(u8::from(r.filter_active).to_string())?;
            w.write_field(num(r.filter_dtau))?;
            for x in r.tau_applied.iter().take(if limits { n } else { 0 }) {
                w.write_field(num(*x))?;
            }
            for c in super::chain_moving::cells(e, r.t) {
                w.write_field(c)?;
            }
            w.write_record(None::<&[u8]>)?;
        }
        Ok(())
    })
}

/// The largest `|v_i|` over the rows, per joint (`n` entries), of the joint vectors
/// `pick` takes from each row.
fn peaks(e: &ChainEpisode, pick: impl Fn(&ChainRow) -> JointVector) -> Vec<f64> {
    let n = e.scenario.arm.chain.n();
    (0..n)
        .map(|i| e.rows.iter().map(|r| pick(r)[i].abs()).fold(0.0, f64::max))
        .collect()
}

/// The summary object of an n-link run; `csv` is the name of its CSV file.
pub fn episode(e: &ChainEpisode, csv: &str) -> Value {
    let s = &e.scenario;
    let n = s.arm.chain.n();
    let list = |v: &JointVector| v.iter().take(n).copied().collect::<Vec<f64>>();
    let final_q = e.rows.last().map(|r| list(&r.q)).unwrap_or_default();
    let mut j = json!({
        "name": s.arm.name,
        "description": s.description,
        "links": n,
        "outcome": e.outcome.name(),
        "blocked_reason": blocked_reason(e),
        "plan": e.planning.kind.name(),
        "plan_evaluations": e.planning.evaluations,
        "final_error_m": e.final_error,
        "final_speed_mps": e.final_speed,
        "peak_tracking_error_m": e.max_tracking_error,
        "effort_nm2s": e.effort,
        "peak_torque_nm": peaks(e, |r| r.tau),
        "peak_null_torque_nm": peaks(e, |r| r.tau_null),
        "plan_min_singular_value_m": e.plan_min_singular_value,
        "min_singular_value_m": e.min_singular_value,
        "singular_steps": e.singular_steps,
        "min_clearance_m": e.min_clearance,
        "plan_min_clearance_m": e.plan_min_clearance,
        "contact_steps": e.contact_steps,
    });
    extend(
        &mut j,
        json!({
            "filter_interventions": e.filter_steps,
            "filter_peak_dtau_nm": e.rows.iter().map(|r| r.filter_dtau).fold(0.0, f64::max),
            "filter_infeasible_steps": e.filter_infeasible_steps,
            "safety_filter": s.controller.safety.enabled,
            "csv": csv,
            "duration_s": s.duration,
            "dt_s": s.arm.dt,
            "samples": s.samples,
            "hold_s": s.hold,
            "gravity_mps2": s.arm.gravity,
            "start_q_rad": list(&s.arm.start_q),
            "final_q_rad": final_q,
            "start_m": [s.start_position().x, s.start_position().y],
            "target_m": [s.target.x, s.target.y],
            "joint_task": s.joint_task.task.name(),
            "posture_q_rad": list(&s.joint_task.posture),
            "joint_task_kp_per_s2": s.joint_task.kp,
            "joint_task_kd_per_s": s.joint_task.kd,
            "kp_per_s2": s.controller.kp,
            "kd_per_s": s.controller.kd,
            "mass_scale": s.mass_scale,
            "inertia_scale": s.inertia_scale,
            "engine_substeps": s.engine_substeps,
            "robot": arm(&s.arm.chain.base, s.arm.chain.links()),
            "obstacles": s.obstacles.iter().map(obstacle).collect::<Vec<_>>(),
        }),
    );
    // A file with via points gets the two-link summary's `via` list; one without keeps
    // its bytes.
    if !e.vias.is_empty() {
        j["via"] = e.vias.iter().map(super::json::via).collect();
    }
    extend(&mut j, super::chain_limits::summary_keys(e));
    if let Some(moving) = super::chain_moving::summary(e) {
        extend(&mut j, moving);
    }
    j
}

/// The reason of a blocked run ([`NO_ROUTE_WITHIN_BUDGET`]), `null` otherwise.
fn blocked_reason(e: &ChainEpisode) -> Option<&'static str> {
    (e.planning.kind == ChainPlanKind::NotFound)
        .then_some(NO_ROUTE_WITHIN_BUDGET)
        .or_else(|| super::chain_limits::blocked_reason(e))
}

/// The whole `summary.json` text of n-link runs and their CSV file names.
pub fn summary(runs: &[(&ChainEpisode, String)]) -> String {
    let list: Vec<Value> = runs.iter().map(|(e, csv)| episode(e, csv)).collect();
    to_text(&json!({ "scenarios": list }))
}

/// The console table of n-link runs and their wall times (s).
pub fn table(runs: &[(ChainEpisode, f64)]) -> String {
    let mut out = String::new();
    let w = runs
        .iter()
        .map(|(e, _)| e.scenario.arm.name.len())
        .fold(12, usize::max);
    let _ = writeln!(
        out,
        "{:<w$} {:>5} {:<8} {:<9} {:>10} {:>11} {:>12} {:>14} {:>8} {:>10} {:>9}",
        "scenario",
        "links",
        "outcome",
        "task",
        "error mm",
        "speed mm/s",
        "tracking mm",
        "clearance mm",
        "contact",
        "peak N·m",
        "wall ms"
    );
    for (e, wall) in runs {
        let peak = super::chain_limits::peak_cell(e, &peaks(e, |r| r.tau));
        let _ = writeln!(
            out,
            "{:<w$} {:>5} {:<8} {:<9} {:>10.3} {:>11.3} {:>12.4} {:>14.3} {:>8} {:>10} {:>9.0}",
            e.scenario.arm.name,
            e.scenario.arm.chain.n(),
            e.outcome.name(),
            e.scenario.joint_task.task.name(),
            1e3 * e.final_error,
            1e3 * e.final_speed,
            1e3 * e.max_tracking_error,
            1e3 * e.min_clearance,
            e.contact_steps,
            peak,
            1e3 * wall
        );
    }
    out
}
