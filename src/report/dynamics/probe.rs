//! Probing the engine: its acceleration after one step from a state, and the matrix and
//! force of its step identified from four such steps.

use super::states::relative;
use super::State;
use crate::model::arm::Robot;
use crate::sim::engine::{Engine, EngineError};
use nalgebra::{Matrix2, Vector2};

/// The engine's `q̈` (rad/s²) of one step of `h` (s) with one substep (Rapier's
/// scheme) from `(q, q̇)` under `tau` (N·m) and gravity `g` (m/s²), on a fresh engine.
pub fn engine_acceleration(
    robot: &Robot,
    state: &State,
    g: f64,
    h: f64,
) -> Result<Vector2<f64>, EngineError> {
    let mut engine = Engine::new(robot, &[], state.q, h, g)?.with_substeps(1)?;
    engine.set_state(&state.q, &state.qd);
    engine.step(&state.tau);
    Ok(engine.last_acceleration())
}

/// What the engine's step does at one state: `q̈_e = N⁻¹ (Γ − f)`.
///
/// ```
/// use nalgebra::Vector2;
/// use trajred::{model::arm::Robot, report::dynamics};
/// let robot = Robot::default();
/// let (q, qd) = (Vector2::new(0.3, 1.1), Vector2::new(2.0, -3.0));
/// let step = dynamics::engine_step_model(&robot, &q, &qd, 0.0, 1e-3, 10.0).unwrap();
/// // The step's torque-free force is the bias b(q, q̇) of eq. (1)…
/// let b = robot.bias(&q, &qd);
/// assert!((step.force - b).norm() <= 1e-9 * b.norm());
/// // …and its matrix is M + h·C_R.
/// let n = robot.mass_matrix(&q) + 1e-3 * dynamics::rapier_coriolis_matrix(&robot, &q, &qd);
/// assert!((step.matrix - n).norm() <= 1e-9 * n.norm());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepModel {
    /// The matrix `N` the step solves with, in kg·m² (Rapier's `M + h C_R`).
    pub matrix: Matrix2<f64>,
    /// The torque-free force `f` of the step, in N·m (`b + g`).
    pub force: Vector2<f64>,
    /// `‖Δq̈(k(e1 + e2)) − Δq̈(k e1) − Δq̈(k e2)‖ / ‖Δq̈(k(e1 + e2))‖`: 0 (to round-off)
    /// when the step is affine in the torque.
    pub affinity_residual: f64,
}

/// Identifies the engine's step of `h` (s) at `(q, q̇)` under gravity `g` (m/s²) from
/// four steps with torques `0`, `k e1`, `k e2`, `k (e1 + e2)` (`k = probe_torque`, N·m),
/// each on a fresh engine (see the [module docs](super)).
pub fn engine_step_model(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    g: f64,
    h: f64,
    probe_torque: f64,
) -> Result<StepModel, EngineError> {
    let k = probe_torque;
    let step = |tau: Vector2<f64>| {
        let state = State {
            q: *q,
            qd: *qd,
            tau,
        };
        engine_acceleration(robot, &state, g, h)
    };
    let a0 = step(Vector2::zeros())?;
    let d1 = step(Vector2::new(k, 0.0))? - a0;
    let d2 = step(Vector2::new(0.0, k))? - a0;
    let d12 = step(Vector2::new(k, k))? - a0;
    let inverse = Matrix2::from_columns(&[d1, d2]) / k;
    let matrix = inverse
        .try_inverse()
        .unwrap_or_else(|| Matrix2::from_element(f64::NAN));
    Ok(StepModel {
        matrix,
        force: -matrix * a0,
        affinity_residual: relative((d12 - d1 - d2).norm(), d12.norm()),
    })
}
