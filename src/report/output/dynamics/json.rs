//! `dynamics.json` and the single-state JSON: SI units in every key's name, written
//! by the same deterministic [`to_text`] as `summary.json`.

use crate::report::dynamics::{
    Accelerations, ChainState, Convergence, EnergyDrift, MismatchRow, ModelTerms, Report,
    SingleState, State, TermError,
};
use crate::report::output::json::{arm, robot, to_text};
use nalgebra::{Matrix2, Vector2};
use serde_json::{json, Value};

fn v2(v: &Vector2<f64>) -> Value {
    json!([v[0], v[1]])
}

fn m2(m: &Matrix2<f64>) -> Value {
    json!([[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]])
}

fn state(s: &State) -> Value {
    json!({
        "q_rad": v2(&s.q),
        "qd_radps": v2(&s.qd),
        "torque_nm": v2(&s.tau),
    })
}

fn term(t: &TermError) -> Value {
    json!({
        "max_relative_error": t.max_relative,
        "worst_state": state(&t.worst),
    })
}

fn model_terms(m: &ModelTerms) -> Value {
    json!({
        "states": m.states,
        "gravity_mps2": m.gravity,
        "probe_dt_s": m.dt,
        "mass_matrix": term(&m.mass_matrix),
        "bias": term(&m.bias),
        "gravity_torque": term(&m.gravity_torque),
        "rapier_coriolis_matrix": term(&m.coriolis_matrix),
        "bias_single_step": term(&m.bias_single_step),
        "affinity_residual": m.affinity_residual,
    })
}

fn accelerations(a: &Accelerations) -> Value {
    json!({
        "states": a.states,
        "dt_s": a.dt,
        "gravity_mps2": a.gravity,
        "from_rest": term(&a.from_rest),
        "in_motion": term(&a.in_motion),
        "in_motion_expected_relative_error": a.in_motion_expected,
        "in_motion_residual": term(&a.in_motion_residual),
        "relative_error_per_step_turn_per_rad": a.per_step_turn,
        "sample_substeps": a.substeps,
        "sample_residual": term(&a.sample_residual),
        "sample_error": term(&a.sample_error),
        "sample_error_one_substep": term(&a.sample_error_one_substep),
    })
}

fn convergence(c: &Convergence) -> Value {
    json!({
        "profile": c.profile.name(),
        "description": c.profile.description(),
        "gravity_mps2": c.gravity,
        "horizon_s": c.horizon,
        "dt_s": c.dts,
        "substeps": c.substeps,
        "error_rad": c.errors,
        "error_one_substep_rad": c.errors_one_substep,
        "reference_error_rad": c.reference_errors,
        "pairwise_order": c.pairwise_orders,
        "order": c.order,
        "moved_rad": c.moved,
    })
}

fn energy(e: &EnergyDrift) -> Value {
    let rows: Vec<Value> = e
        .rows
        .iter()
        .map(|r| {
            json!({
                "dt_s": r.dt,
                "peak_gain_relative": r.peak_gain,
                "peak_time_s": r.peak_time,
                "peak_gain_midpoint_relative": r.peak_gain_midpoint,
                "peak_gain_after_1s_relative": r.peak_gain_after_1s,
                "final_change_relative": r.final_change,
            })
        })
        .collect();
    json!({
        "q0_rad": v2(&e.q0),
        "qd0_radps": v2(&e.qd0),
        "e0_j": e.e0,
        "duration_s": e.duration,
        "substeps": e.substeps,
        "rows": rows,
    })
}

fn mismatch(r: &MismatchRow) -> Value {
    json!({
        "scenario": r.scenario,
        "scale": r.scale,
        "outcome": r.outcome.name(),
        "final_error_m": r.final_error,
        "goal_error_m": r.goal_error,
        "final_speed_mps": r.final_speed,
        "peak_tracking_error_m": r.peak_tracking_error,
        "min_clearance_m": r.min_clearance,
        "contact_steps": r.contact_steps,
    })
}

/// The whole report as JSON text, ending with a newline. Non-finite numbers (e.g. the
/// clearance of a scenario without obstacles) are `null`.
pub fn report(r: &Report) -> String {
    let s = &r.settings;
    let settings = json!({
        "seed": format!("{:#x}", s.seed),
        "states": s.states,
        "max_speed_radps": s.max_speed,
        "max_torque_nm": v2(&s.max_torque),
        "gravity_mps2": s.gravity,
        "dt_s": s.dt,
        "substeps": s.substeps,
        "probe_torque_nm": s.probe_torque,
        "ladder_s": s.ladder,
        "horizon_s": s.horizon,
        "start_q_rad": v2(&s.start_q),
        "reference_step_s": s.reference_step,
        "energy_duration_s": s.energy_duration,
        "mismatch_scales": s.mismatch_scales,
    });
    to_text(&json!({
        "robot": robot(&r.robot),
        "settings": settings,
        "model_terms": model_terms(&r.model_terms),
        "accelerations": accelerations(&r.accelerations),
        "convergence": r.convergence.iter().map(convergence).collect::<Vec<_>>(),
        "energy": energy(&r.energy),
        "mismatch": r.mismatch.iter().map(mismatch).collect::<Vec<_>>(),
    }))
}

/// The single-state JSON text, ending with a newline: the state, `M` (kg·m²), `b`, `g`
/// (N·m, analytic), `qdd_analytic`, `qdd_engine` and the scheme's `qdd_scheme` (rad/s²).
pub fn single_state(s: &SingleState) -> String {
    to_text(&json!({
        "q_rad": v2(&s.state.q),
        "qd_radps": v2(&s.state.qd),
        "torque_nm": v2(&s.state.tau),
        "gravity_mps2": s.gravity,
        "dt_s": s.dt,
        "substeps": 1,
        "M_kgm2": m2(&s.mass_matrix),
        "b_nm": v2(&s.bias),
        "g_nm": v2(&s.gravity_torque),
        "qdd_analytic_radps2": v2(&s.qdd_analytic),
        "qdd_engine_radps2": v2(&s.qdd_engine),
        "qdd_scheme_radps2": v2(&s.qdd_scheme),
        "robot": robot(&s.robot),
    }))
}

/// The first `n` entries of `v`.
fn first(v: &[f64], n: usize) -> Value {
    json!(v[..n])
}

/// The JSON of a single state of an n-link chain: the keys of [`single_state`] with `n`
/// entries per joint vector and `n × n` matrices (no `qdd_scheme_radps2`: the scheme's
/// Coriolis matrix is identified for two links only).
pub fn chain_state(s: &ChainState) -> String {
    let n = s.chain.n();
    let m: Vec<Value> = (0..n)
        .map(|r| first(s.mass_matrix.row(r).transpose().as_slice(), n))
        .collect();
    to_text(&json!({
        "links": n,
        "q_rad": first(s.q.as_slice(), n),
        "qd_radps": first(s.qd.as_slice(), n),
        "torque_nm": first(s.tau.as_slice(), n),
        "gravity_mps2": s.gravity,
        "dt_s": s.dt,
        "substeps": 1,
        "M_kgm2": m,
        "b_nm": first(s.bias.as_slice(), n),
        "g_nm": first(s.gravity_torque.as_slice(), n),
        "qdd_analytic_radps2": first(s.qdd_analytic.as_slice(), n),
        "qdd_engine_radps2": first(s.qdd_engine.as_slice(), n),
        "robot": arm(&s.chain.base, s.chain.links()),
    }))
}
