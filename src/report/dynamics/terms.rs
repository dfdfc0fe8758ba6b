//! Section 1: the analytic model terms `M`, `b`, `g` (eq. 1) and Rapier's Coriolis
//! matrix against the terms recovered from the engine.

use super::states::{relative, states};
use super::{
    engine_acceleration, engine_step_model, rapier_coriolis_matrix, DynamicsError,
    DynamicsSettings, State, TermError,
};
use crate::model::arm::Robot;
use crate::sim::engine::Engine;
use nalgebra::Vector2;

/// Section 1: the analytic `M`, `b`, `g` against the terms recovered from the engine.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelTerms {
    /// Number of states compared.
    pub states: usize,
    /// Gravity used for `g(q)`, in m/s².
    pub gravity: f64,
    /// The step of the probe steps, in s.
    pub dt: f64,
    /// Mass matrix `M(q)` (Frobenius norm).
    pub mass_matrix: TermError,
    /// Bias `b(q, q̇)`, identified from the step ([`engine_step_model`]).
    pub bias: TermError,
    /// Gravity torques `g(q)`, identified from the step at rest.
    pub gravity_torque: TermError,
    /// Rapier's implicit Coriolis matrix `(N − M_e)/h` against
    /// [`rapier_coriolis_matrix`] (Frobenius norm).
    pub coriolis_matrix: TermError,
    /// Bias read naively from a single torque-free step, `−M_e q̈_e`: off by the scheme's
    /// `h C_R q̈_e` term, O(h |q̇|).
    pub bias_single_step: TermError,
    /// Largest [`StepModel::affinity_residual`] over all probes.
    ///
    /// [`StepModel::affinity_residual`]: super::StepModel::affinity_residual
    pub affinity_residual: f64,
}

/// Section 1: compares the model terms at the seeded states.
pub fn model_terms(
    robot: &Robot,
    settings: &DynamicsSettings,
) -> Result<ModelTerms, DynamicsError> {
    settings.validate()?;
    let (g, h, k) = (settings.gravity, settings.dt, settings.probe_torque);
    let mut out = ModelTerms {
        states: settings.states,
        gravity: g,
        dt: h,
        mass_matrix: TermError::new(),
        bias: TermError::new(),
        gravity_torque: TermError::new(),
        coriolis_matrix: TermError::new(),
        bias_single_step: TermError::new(),
        affinity_residual: 0.0,
    };
    let mut engine = Engine::new(robot, &[], Vector2::zeros(), h, 0.0)?.with_substeps(1)?;
    for drawn in states(settings) {
        // The terms take no torque (the probes bring their own).
        let s = State {
            tau: Vector2::zeros(),
            ..drawn
        };
        engine.set_state(&s.q, &s.qd);
        let m_engine = engine.mass_matrix();
        let m = robot.mass_matrix(&s.q);
        out.mass_matrix
            .add(relative((m_engine - m).norm(), m.norm()), &s);

        let moving = engine_step_model(robot, &s.q, &s.qd, 0.0, h, k)?;
        let b = robot.bias(&s.q, &s.qd);
        out.bias
            .add(relative((moving.force - b).norm(), b.norm()), &s);
        let c = rapier_coriolis_matrix(robot, &s.q, &s.qd);
        let c_engine = (moving.matrix - m_engine) / h;
        out.coriolis_matrix
            .add(relative((c_engine - c).norm(), c.norm()), &s);

        let b_single = -m_engine * engine_acceleration(robot, &s, 0.0, h)?;
        out.bias_single_step
            .add(relative((b_single - b).norm(), b.norm()), &s);

        let rest = engine_step_model(robot, &s.q, &Vector2::zeros(), g, h, k)?;
        let g_ref = robot.gravity(&s.q, g);
        out.gravity_torque
            .add(relative((rest.force - g_ref).norm(), g_ref.norm()), &s);
        out.affinity_residual = out
            .affinity_residual
            .max(moving.affinity_residual)
            .max(rest.affinity_residual);
    }
    Ok(out)
}
