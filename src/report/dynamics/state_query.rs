//! One state on request (`trajred dynamics --state … --torque …`): the analytic terms
//! and the engine's and the scheme's accelerations there.

use super::{engine_acceleration, scheme_acceleration, DynamicsError, State};
use crate::model::arm::Robot;
use nalgebra::{Matrix2, Vector2};

/// A single state on request (`trajred dynamics --state … --torque …`), SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct SingleState {
    /// The arm.
    pub robot: Robot,
    /// The state and torques.
    pub state: State,
    /// Gravity along −y, in m/s².
    pub gravity: f64,
    /// The engine step, in s (one substep).
    pub dt: f64,
    /// Analytic `M(q)`, in kg·m².
    pub mass_matrix: Matrix2<f64>,
    /// Analytic `b(q, q̇)`, in N·m.
    pub bias: Vector2<f64>,
    /// Analytic `g(q)`, in N·m.
    pub gravity_torque: Vector2<f64>,
    /// Analytic `q̈ = M⁻¹(Γ − b − g)`, in rad/s².
    pub qdd_analytic: Vector2<f64>,
    /// The engine's `q̈` of one step of `dt`, in rad/s².
    pub qdd_engine: Vector2<f64>,
    /// The scheme's prediction of `qdd_engine`, `(M + dt·C_R)⁻¹(Γ − b − g)`, in rad/s².
    pub qdd_scheme: Vector2<f64>,
}

/// Evaluates one state: the analytic terms and both accelerations.
pub fn single_state(
    robot: &Robot,
    state: &State,
    gravity: f64,
    dt: f64,
) -> Result<SingleState, DynamicsError> {
    let (q, qd, tau) = (&state.q, &state.qd, &state.tau);
    if !(q
        .iter()
        .chain(qd.iter())
        .chain(tau.iter())
        .all(|x| x.is_finite()))
    {
        return Err(DynamicsError::Setting {
            name: "state",
            message: "angles, velocities and torques must be finite".into(),
        });
    }
    Ok(SingleState {
        robot: *robot,
        state: *state,
        gravity,
        dt,
        mass_matrix: robot.mass_matrix(q),
        bias: robot.bias(q, qd),
        gravity_torque: robot.gravity(q, gravity),
        qdd_analytic: robot.forward_dynamics(q, qd, tau, gravity),
        qdd_engine: engine_acceleration(robot, state, gravity, dt)?,
        qdd_scheme: scheme_acceleration(robot, q, qd, tau, gravity, dt),
    })
}
