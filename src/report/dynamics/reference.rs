//! The references the engine is measured against: classic RK4 of the analytic model
//! (eq. 1) under a zero-order hold of the torque.

use super::State;
use crate::model::arm::Robot;
use nalgebra::Vector2;

/// RK4 of the analytic model from rest at `q0` over `steps` control samples of `dt`
/// (s), the torque `torque(t)` (N·m) sampled at each sample's start and held over it
/// (the zero-order hold the engine sees), `sub` RK4 steps per sample
/// ([`Robot::rk4_hold`]); `q(T)` in rad.
pub fn rk4_zoh(
    robot: &Robot,
    torque: impl Fn(f64) -> Vector2<f64>,
    q0: Vector2<f64>,
    g: f64,
    dt: f64,
    steps: usize,
    sub: usize,
) -> Vector2<f64> {
    let (mut q, mut qd) = (q0, Vector2::zeros());
    for k in 0..steps {
        let tau = torque(k as f64 * dt);
        (q, qd) = robot.rk4_hold(&q, &qd, &tau, g, dt, sub);
    }
    q
}

/// The exact `(q̇⁺ − q̇)/h` of a sample of `h` under a held torque: RK4 of eq. (1) with
/// `sub` steps, in rad/s².
pub(super) fn exact_mean_acceleration(
    robot: &Robot,
    s: &State,
    g: f64,
    h: f64,
    sub: usize,
) -> Vector2<f64> {
    let (_, qd) = robot.rk4_hold(&s.q, &s.qd, &s.tau, g, h, sub);
    (qd - s.qd) / h
}
