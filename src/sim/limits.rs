//! The motor's amplifier: the torque a joint can apply (no Rapier here; the engine
//! applies what [`saturate`] lets through).

use nalgebra::Vector2;

/// The torque the motors apply for the commanded `tau` (N·m): each joint's command
/// clamped to `±limits[i]` (N·m; `None`: no limit), and per joint whether it was
/// clamped (saturated).
pub fn saturate(tau: &Vector2<f64>, limits: &[Option<f64>; 2]) -> (Vector2<f64>, [bool; 2]) {
    let mut applied = *tau;
    let mut saturated = [false; 2];
    for i in 0..2 {
        if let Some(l) = limits[i] {
            if applied[i].abs() > l {
                applied[i] = l.copysign(applied[i]);
                saturated[i] = true;
            }
        }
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
