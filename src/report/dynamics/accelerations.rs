//! Section 2: the engine's accelerations against the analytic ones, after one step and
//! over one control sample of `k` substeps.

use super::reference::exact_mean_acceleration;
use super::states::{relative, states};
use super::{
    scheme_acceleration, substepped_scheme_step, DynamicsError, DynamicsSettings, State, TermError,
};
use crate::model::arm::Robot;
use crate::sim::engine::Engine;
use nalgebra::Vector2;

/// Section 2: the engine's `q̈` after one step against the analytic `M⁻¹(Γ − b − g)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Accelerations {
    /// Number of states.
    pub states: usize,
    /// The step, in s.
    pub dt: f64,
    /// Gravity, in m/s².
    pub gravity: f64,
    /// From rest (`q̇ = 0`): largest `‖q̈_e − q̈‖ / ‖q̈‖`. Expected: round-off.
    pub from_rest: TermError,
    /// In motion: largest `‖q̈_e − q̈‖ / ‖q̈‖` against the textbook `q̈`.
    pub in_motion: TermError,
    /// In motion: the same discrepancy as the scheme predicts it, from
    /// [`scheme_acceleration`]: the expected size.
    pub in_motion_expected: f64,
    /// In motion: largest `‖q̈_e − q̈_scheme‖ / ‖q̈‖`, engine against the scheme's formula.
    pub in_motion_residual: TermError,
    /// In motion: largest discrepancy divided by `dt·max|q̇_j|` (rad), the constant `c` in
    /// "relative error ≈ c·h·|q̇|".
    pub per_step_turn: f64,
    /// Substeps `k` of the per-sample checks below (count).
    pub substeps: usize,
    /// One control sample of `dt` with `k` substeps: largest relative difference of its
    /// mean acceleration `(q̇⁺ − q̇)/dt` from that of [`substepped_scheme_step`], relative
    /// to the exact mean. Expected: round-off.
    pub sample_residual: TermError,
    /// One control sample with `k` substeps: largest relative error of its mean
    /// acceleration against the exact mean (RK4, 64 steps per sample, torque held).
    pub sample_error: TermError,
    /// The same with one substep per sample: the error `k` substeps divide.
    pub sample_error_one_substep: TermError,
}

/// Section 2, per control sample: the `k`-substep step against the written-out scheme
/// and both against the exact mean acceleration.
fn sample_checks(
    robot: &Robot,
    settings: &DynamicsSettings,
    out: &mut Accelerations,
) -> Result<(), DynamicsError> {
    let (g, h, k) = (settings.gravity, settings.dt, settings.substeps);
    let mut one = Engine::new(robot, &[], Vector2::zeros(), h, g)?.with_substeps(1)?;
    let mut many = Engine::new(robot, &[], Vector2::zeros(), h, g)?.with_substeps(k)?;
    for s in states(settings) {
        let exact = exact_mean_acceleration(robot, &s, g, h, 64);
        let scale = exact.norm();
        let mean = |engine: &mut Engine| {
            engine.set_state(&s.q, &s.qd);
            engine.step(&s.tau);
            engine.last_acceleration()
        };
        let (a1, ak) = (mean(&mut one), mean(&mut many));
        let scheme = (substepped_scheme_step(robot, &s, g, h, k).1 - s.qd) / h;
        out.sample_residual
            .add(relative((ak - scheme).norm(), scale), &s);
        out.sample_error
            .add(relative((ak - exact).norm(), scale), &s);
        out.sample_error_one_substep
            .add(relative((a1 - exact).norm(), scale), &s);
    }
    Ok(())
}

/// Section 2: compares accelerations at the seeded states, from rest and in motion.
pub fn accelerations(
    robot: &Robot,
    settings: &DynamicsSettings,
) -> Result<Accelerations, DynamicsError> {
    settings.validate()?;
    let (g, h) = (settings.gravity, settings.dt);
    let mut out = Accelerations {
        states: settings.states,
        dt: h,
        gravity: g,
        from_rest: TermError::new(),
        in_motion: TermError::new(),
        in_motion_expected: 0.0,
        in_motion_residual: TermError::new(),
        per_step_turn: 0.0,
        substeps: settings.substeps,
        sample_residual: TermError::new(),
        sample_error: TermError::new(),
        sample_error_one_substep: TermError::new(),
    };
    let mut engine = Engine::new(robot, &[], Vector2::zeros(), h, g)?.with_substeps(1)?;
    let mut step = |s: &State| {
        engine.set_state(&s.q, &s.qd);
        engine.step(&s.tau);
        engine.last_acceleration()
    };
    for s in states(settings) {
        let rest = State {
            qd: Vector2::zeros(),
            ..s
        };
        let reference = robot.forward_dynamics(&rest.q, &rest.qd, &rest.tau, g);
        let a = step(&rest);
        out.from_rest
            .add(relative((a - reference).norm(), reference.norm()), &rest);

        let reference = robot.forward_dynamics(&s.q, &s.qd, &s.tau, g);
        let predicted = scheme_acceleration(robot, &s.q, &s.qd, &s.tau, g, h);
        let a = step(&s);
        let scale = reference.norm();
        let rel = relative((a - reference).norm(), scale);
        out.in_motion.add(rel, &s);
        out.in_motion_expected = out
            .in_motion_expected
            .max(relative((predicted - reference).norm(), scale));
        out.in_motion_residual
            .add(relative((a - predicted).norm(), scale), &s);
        let turn = h * s.qd.amax();
        if turn > 0.0 {
            out.per_step_turn = out.per_step_turn.max(rel / turn);
        }
    }
    sample_checks(robot, settings, &mut out)?;
    Ok(out)
}
