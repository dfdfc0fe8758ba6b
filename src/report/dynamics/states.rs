//! The seeded states the model terms and accelerations are compared at, and the
//! largest relative error over them.

use super::DynamicsSettings;
use crate::rng::SplitMix64;
use nalgebra::Vector2;
use std::f64::consts::PI;

/// One drawn state: joint angles (rad), velocities (rad/s) and torques (N·m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Joint angles, in rad.
    pub q: Vector2<f64>,
    /// Joint velocities, in rad/s.
    pub qd: Vector2<f64>,
    /// Joint torques, in N·m.
    pub tau: Vector2<f64>,
}

/// The seeded states of a report: angles uniform over the whole circle `[−π, π)`,
/// velocities uniform in `±max_speed`, torques uniform in `±max_torque`.
pub fn states(settings: &DynamicsSettings) -> Vec<State> {
    let mut rng = SplitMix64::new(settings.seed);
    let (v, t) = (settings.max_speed, settings.max_torque);
    (0..settings.states)
        .map(|_| State {
            q: Vector2::new(rng.uniform(-PI, PI), rng.uniform(-PI, PI)),
            qd: Vector2::new(rng.uniform(-v, v), rng.uniform(-v, v)),
            tau: Vector2::new(rng.uniform(-t[0], t[0]), rng.uniform(-t[1], t[1])),
        })
        .collect()
}

/// `‖error‖ / ‖reference‖`, 0 for an exact zero and ∞ for a non-zero error on a zero
/// reference.
pub(super) fn relative(error: f64, reference: f64) -> f64 {
    if error == 0.0 {
        0.0
    } else if reference > 0.0 {
        error / reference
    } else {
        f64::INFINITY
    }
}

/// The largest relative error of one model term over the states, and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TermError {
    /// Largest `‖engine − analytic‖ / ‖analytic‖` (Frobenius norm for `M`).
    pub max_relative: f64,
    /// The state where it occurred.
    pub worst: State,
}

impl TermError {
    pub(super) fn new() -> Self {
        Self {
            max_relative: 0.0,
            worst: State {
                q: Vector2::zeros(),
                qd: Vector2::zeros(),
                tau: Vector2::zeros(),
            },
        }
    }

    pub(super) fn add(&mut self, rel: f64, state: &State) {
        // A NaN is kept as the worst.
        if rel.is_nan() || rel > self.max_relative {
            self.max_relative = rel;
            self.worst = *state;
        }
    }
}
