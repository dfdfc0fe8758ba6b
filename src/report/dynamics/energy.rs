//! Section 3, energy: the engine's energy in free motion over the `dt` ladder.

use super::{DynamicsError, DynamicsSettings};
use crate::model::arm::Robot;
use crate::sim::engine::Engine;
use nalgebra::Vector2;

/// Section 3, energy: one `dt` of the free motion, [`DynamicsSettings::substeps`]
/// substeps per sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyRow {
    /// The control sample, in s.
    pub dt: f64,
    /// Largest `(E(q_n, q̇_n) − E0)/E0` over the run (relative; > 0 is a gain).
    pub peak_gain: f64,
    /// When it occurred, in s.
    pub peak_time: f64,
    /// Largest relative gain of the half-substep-consistent measure
    /// `E(q_n − δ/2·q̇_n, q̇_n)`, `δ = dt/k` (with one substep `E((q_{n−1} + q_n)/2, q̇_n)`).
    pub peak_gain_midpoint: f64,
    /// Largest relative gain after the first second.
    pub peak_gain_after_1s: f64,
    /// `(E(T) − E0)/E0` at the end (relative; < 0 is a loss).
    pub final_change: f64,
}

/// Section 3, energy: free motion (gravity off, no torque) over the ladder.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyDrift {
    /// Start joint angles, in rad.
    pub q0: Vector2<f64>,
    /// Start joint velocities, in rad/s.
    pub qd0: Vector2<f64>,
    /// Start energy `½ q̇ᵀMq̇`, in J.
    pub e0: f64,
    /// Length of the run, in s.
    pub duration: f64,
    /// Engine substeps per sample (count).
    pub substeps: usize,
    /// One row per `dt` of the ladder.
    pub rows: Vec<EnergyRow>,
}

/// Section 3, energy: runs the free motion at each `dt` of the ladder.
pub fn energy_drift(
    robot: &Robot,
    settings: &DynamicsSettings,
) -> Result<EnergyDrift, DynamicsError> {
    settings.validate()?;
    let (q0, qd0) = (settings.energy_q, settings.energy_qd);
    let energy = |q: &Vector2<f64>, qd: &Vector2<f64>| robot.energy(q, qd, 0.0);
    let e0 = energy(&q0, &qd0);
    let mut rows = Vec::new();
    for &dt in &settings.ladder {
        let steps = (settings.energy_duration / dt).round().max(1.0) as usize;
        let mut engine = Engine::new(robot, &[], q0, dt, 0.0)?.with_substeps(settings.substeps)?;
        engine.set_state(&q0, &qd0);
        let mut row = EnergyRow {
            dt,
            peak_gain: f64::NEG_INFINITY,
            peak_time: 0.0,
            peak_gain_midpoint: f64::NEG_INFINITY,
            peak_gain_after_1s: f64::NEG_INFINITY,
            final_change: 0.0,
        };
        // The last substep's chord: q_n − q_(n−1/k) = δ·q̇_n with δ = dt/k.
        let delta = dt / settings.substeps as f64;
        for n in 1..=steps {
            engine.step(&Vector2::zeros());
            let (q, qd) = (engine.q(), engine.qd());
            let t = n as f64 * dt;
            let gain = (energy(&q, &qd) - e0) / e0;
            if gain > row.peak_gain {
                row.peak_gain = gain;
                row.peak_time = t;
            }
            let mid = (energy(&(q - 0.5 * delta * qd), &qd) - e0) / e0;
            row.peak_gain_midpoint = row.peak_gain_midpoint.max(mid);
            if t > 1.0 {
                row.peak_gain_after_1s = row.peak_gain_after_1s.max(gain);
            }
            row.final_change = gain;
        }
        rows.push(row);
    }
    Ok(EnergyDrift {
        q0,
        qd0,
        e0,
        duration: settings.energy_duration,
        substeps: settings.substeps,
        rows,
    })
}
