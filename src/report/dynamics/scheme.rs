//! The engine's step written out on the analytic model: Rapier's implicit Coriolis
//! matrix and its symplectic Euler scheme, with one substep and with `k`.

use super::State;
use crate::model::arm::Robot;
use nalgebra::{Matrix2, Vector2};

/// Rapier's implicit Coriolis matrix `C_R(q, q̇)` (N·m·s/rad): `∂b/∂q̇` plus
/// `m2 c2 (l1 − c1) sin q2 · q̇2 · [[1, 0], [1, 0]]` (see the [module docs](super)).
///
/// ```
/// use nalgebra::{Matrix2, Vector2};
/// use trajred::{model::arm::Robot, report::dynamics::rapier_coriolis_matrix};
/// let robot = Robot::default();
/// let q = Vector2::new(0.3, 1.1);
/// // Zero at rest; with the elbow still (q̇2 = 0) it is ∂b/∂q̇ = m2 l1 c2 sin q2 ·
/// // [[0, −2 q̇1], [2 q̇1, 0]].
/// assert_eq!(rapier_coriolis_matrix(&robot, &q, &Vector2::zeros()), Matrix2::zeros());
/// let c = rapier_coriolis_matrix(&robot, &q, &Vector2::new(1.0, 0.0));
/// let h = 0.34 * 1.93 * 0.19 * q[1].sin();
/// assert!((c - Matrix2::new(0.0, -2.0 * h, 2.0 * h, 0.0)).norm() < 1e-15);
/// ```
pub fn rapier_coriolis_matrix(robot: &Robot, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
    let [a, b] = robot.links;
    let s2 = q[1].sin();
    let hq = b.mass * a.length * b.com * s2;
    let jacobian = hq * Matrix2::new(-2.0 * qd[1], -2.0 * (qd[0] + qd[1]), 2.0 * qd[0], 0.0);
    let extra = b.mass * b.com * (a.length - a.com) * s2 * qd[1];
    jacobian + extra * Matrix2::new(1.0, 0.0, 1.0, 0.0)
}

/// The acceleration one engine step of `h` (s) takes from `(q, q̇)` under torques `tau`
/// (N·m) and gravity `g` (m/s²): `(M + h C_R)⁻¹ (Γ − b − g)`, in rad/s². NaN if the
/// matrix is singular (never for a physical arm at these steps).
pub fn scheme_acceleration(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
    g: f64,
    h: f64,
) -> Vector2<f64> {
    let lhs = robot.mass_matrix(q) + h * rapier_coriolis_matrix(robot, q, qd);
    let rhs = tau - robot.bias(q, qd) - robot.gravity(q, g);
    lhs.lu()
        .solve(&rhs)
        .unwrap_or_else(|| Vector2::from_element(f64::NAN))
}

/// One step of the engine's scheme, written out on the analytic model: returns
/// `(q⁺, q̇⁺)` with `q̇⁺ = q̇ + h q̈_e` and `q⁺ = q + h q̇⁺` (rad, rad/s).
pub fn scheme_step(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
    g: f64,
    h: f64,
) -> (Vector2<f64>, Vector2<f64>) {
    let qd_next = qd + h * scheme_acceleration(robot, q, qd, tau, g, h);
    (q + h * qd_next, qd_next)
}

/// `k` steps of the engine's scheme of `h/k` each ([`scheme_step`]), the torque held:
/// what one control sample of `h` with `k` substeps computes, written out on the
/// analytic model. Returns `(q⁺, q̇⁺)` (rad, rad/s).
pub fn substepped_scheme_step(
    robot: &Robot,
    state: &State,
    g: f64,
    h: f64,
    substeps: usize,
) -> (Vector2<f64>, Vector2<f64>) {
    let d = h / substeps.max(1) as f64;
    let (mut q, mut qd) = (state.q, state.qd);
    for _ in 0..substeps.max(1) {
        (q, qd) = scheme_step(robot, &q, &qd, &state.tau, g, d);
    }
    (q, qd)
}
