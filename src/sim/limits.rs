//! The motor's amplifier: the torque a joint can apply (no Rapier here; the engine
//! applies what [`saturate`] lets through).

use crate::model::chain::{JointVector, MAX_LINKS};
use nalgebra::Vector2;

/// The torque one motor applies for the command `tau` (N·m): clamped to `±limit` (N·m;
/// `None`: no limit), and whether it was clamped (saturated).
pub fn saturate_joint(tau: f64, limit: Option<f64>) -> (f64, bool) {
    match limit {
        Some(l) if tau.abs() > l => (l.copysign(tau), true),
        _ => (tau, false),
    }
}

/// [`saturate`] for an n-link chain: each of the first `limits.len()` joints of `tau`
/// clamped by [`saturate_joint`] (entries past them left as they are).
pub fn saturate_chain(
    tau: &JointVector,
    limits: &[Option<f64>],
) -> (JointVector, [bool; MAX_LINKS]) {
    let mut applied = *tau;
    let mut saturated = [false; MAX_LINKS];
    for (i, l) in limits.iter().enumerate().take(MAX_LINKS) {
        (applied[i], saturated[i]) = saturate_joint(tau[i], *l);
    }
    (applied, saturated)
}

/// The torque the motors apply for the commanded `tau` (N·m): each joint's command
/// clamped to `±limits[i]` (N·m; `None`: no limit), and per joint whether it was
/// clamped (saturated).
pub fn saturate(tau: &Vector2<f64>, limits: &[Option<f64>; 2]) -> (Vector2<f64>, [bool; 2]) {
    let mut applied = *tau;
    let mut saturated = [false; 2];
    for i in 0..2 {
        (applied[i], saturated[i]) = saturate_joint(tau[i], limits[i]);
    }
    (applied, saturated)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_only_joints_above_their_limit() {
        let (a, s) = saturate(&Vector2::new(-5.0, 0.5), &[Some(2.0), Some(1.0)]);
        assert_eq!((a, s), (Vector2::new(-2.0, 0.5), [true, false]));
        let (a, s) = saturate(&Vector2::new(-5.0, 7.0), &[None, None]);
        assert_eq!((a, s), (Vector2::new(-5.0, 7.0), [false, false]));
    }
}
