//! `dynamics.json` and the single-state JSON: SI units in every key's name, the same
//! deterministic [`Json`] writer as `summary.json`.

use crate::report::dynamics::{
    Accelerations, Convergence, EnergyDrift, MismatchRow, ModelTerms, Report, SingleState, State,
    TermError,
};
use crate::report::output::json::Json;
use nalgebra::{Matrix2, Vector2};

fn v2(v: &Vector2<f64>) -> Json {
    Json::from(vec![v[0], v[1]])
}

fn m2(m: &Matrix2<f64>) -> Json {
    Json::Arr(vec![
        Json::from(vec![m[(0, 0)], m[(0, 1)]]),
        Json::from(vec![m[(1, 0)], m[(1, 1)]]),
    ])
}

fn state(s: &State) -> Json {
    Json::obj()
        .with("q_rad", v2(&s.q))
        .with("qd_radps", v2(&s.qd))
        .with("torque_nm", v2(&s.tau))
}

fn term(t: &TermError) -> Json {
    Json::obj()
        .with("max_relative_error", t.max_relative)
        .with("worst_state", state(&t.worst))
}

fn model_terms(m: &ModelTerms) -> Json {
    Json::obj()
        .with("states", m.states)
        .with("gravity_mps2", m.gravity)
        .with("probe_dt_s", m.dt)
        .with("mass_matrix", term(&m.mass_matrix))
        .with("bias", term(&m.bias))
        .with("gravity_torque", term(&m.gravity_torque))
        .with("rapier_coriolis_matrix", term(&m.coriolis_matrix))
        .with("bias_single_step", term(&m.bias_single_step))
        .with("affinity_residual", m.affinity_residual)
}

fn accelerations(a: &Accelerations) -> Json {
    Json::obj()
        .with("states", a.states)
        .with("dt_s", a.dt)
        .with("gravity_mps2", a.gravity)
        .with("from_rest", term(&a.from_rest))
        .with("in_motion", term(&a.in_motion))
        .with("in_motion_expected_relative_error", a.in_motion_expected)
        .with("in_motion_residual", term(&a.in_motion_residual))
        .with("relative_error_per_step_turn_per_rad", a.per_step_turn)
        .with("sample_substeps", a.substeps)
        .with("sample_residual", term(&a.sample_residual))
        .with("sample_error", term(&a.sample_error))
        .with(
            "sample_error_one_substep",
            term(&a.sample_error_one_substep),
        )
}

fn convergence(c: &Convergence) -> Json {
    Json::obj()
        .with("profile", c.profile.name())
        .with("description", c.profile.description())
        .with("gravity_mps2", c.gravity)
        .with("horizon_s", c.horizon)
        .with("dt_s", c.dts.clone())
        .with("substeps", c.substeps)
        .with("error_rad", c.errors.clone())
        .with("error_one_substep_rad", c.errors_one_substep.clone())
        .with("reference_error_rad", c.reference_errors.clone())
        .with("pairwise_order", c.pairwise_orders.clone())
        .with("order", c.order)
        .with("moved_rad", c.moved)
}

fn energy(e: &EnergyDrift) -> Json {
    let rows: Vec<Json> = e
        .rows
        .iter()
        .map(|r| {
            Json::obj()
                .with("dt_s", r.dt)
                .with("peak_gain_relative", r.peak_gain)
                .with("peak_time_s", r.peak_time)
                .with("peak_gain_midpoint_relative", r.peak_gain_midpoint)
                .with("peak_gain_after_1s_relative", r.peak_gain_after_1s)
                .with("final_change_relative", r.final_change)
        })
        .collect();
    Json::obj()
        .with("q0_rad", v2(&e.q0))
        .with("qd0_radps", v2(&e.qd0))
        .with("e0_j", e.e0)
        .with("duration_s", e.duration)
        .with("substeps", e.substeps)
        .with("rows", rows)
}

fn mismatch(r: &MismatchRow) -> Json {
    Json::obj()
        .with("scenario", r.scenario.as_str())
        .with("scale", r.scale)
        .with("outcome", r.outcome.name())
        .with("final_error_m", r.final_error)
        .with("goal_error_m", r.goal_error)
        .with("final_speed_mps", r.final_speed)
        .with("peak_tracking_error_m", r.peak_tracking_error)
        .with("min_clearance_m", r.min_clearance)
        .with("contact_steps", r.contact_steps)
}

/// The whole report as JSON text, ending with a newline. Non-finite numbers (e.g. the
/// clearance of a scenario without obstacles) are `null`.
pub fn report(r: &Report) -> String {
    let s = &r.settings;
    let settings = Json::obj()
        .with("seed", format!("{:#x}", s.seed))
        .with("states", s.states)
        .with("max_speed_radps", s.max_speed)
        .with("max_torque_nm", v2(&s.max_torque))
        .with("gravity_mps2", s.gravity)
        .with("dt_s", s.dt)
        .with("substeps", s.substeps)
        .with("probe_torque_nm", s.probe_torque)
        .with("ladder_s", s.ladder.clone())
        .with("horizon_s", s.horizon)
        .with("start_q_rad", v2(&s.start_q))
        .with("reference_step_s", s.reference_step)
        .with("energy_duration_s", s.energy_duration)
        .with("mismatch_scales", s.mismatch_scales.clone());
    let mut text = Json::obj()
        .with("robot", crate::report::output::json::robot(&r.robot))
        .with("settings", settings)
        .with("model_terms", model_terms(&r.model_terms))
        .with("accelerations", accelerations(&r.accelerations))
        .with(
            "convergence",
            Json::Arr(r.convergence.iter().map(convergence).collect()),
        )
        .with("energy", energy(&r.energy))
        .with(
            "mismatch",
            Json::Arr(r.mismatch.iter().map(mismatch).collect()),
        )
        .render();
    text.push('\n');
    text
}

/// The single-state JSON text, ending with a newline: the state, `M` (kg·m²), `b`, `g`
/// (N·m, analytic), `qdd_analytic`, `qdd_engine` and the scheme's `qdd_scheme` (rad/s²).
pub fn single_state(s: &SingleState) -> String {
    let mut text = Json::obj()
        .with("q_rad", v2(&s.state.q))
        .with("qd_radps", v2(&s.state.qd))
        .with("torque_nm", v2(&s.state.tau))
        .with("gravity_mps2", s.gravity)
        .with("dt_s", s.dt)
        .with("substeps", 1usize)
        .with("M_kgm2", m2(&s.mass_matrix))
        .with("b_nm", v2(&s.bias))
        .with("g_nm", v2(&s.gravity_torque))
        .with("qdd_analytic_radps2", v2(&s.qdd_analytic))
        .with("qdd_engine_radps2", v2(&s.qdd_engine))
        .with("qdd_scheme_radps2", v2(&s.qdd_scheme))
        .with("robot", crate::report::output::json::robot(&s.robot))
        .render();
    text.push('\n');
    text
}
