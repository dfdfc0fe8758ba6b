//! The report's settings: their defaults, a scenario's, and their check.

use super::DynamicsError;
use crate::scenario::Scenario;
use crate::sim::engine::{DEFAULT_SUBSTEPS, MAX_SUBSTEPS};
use nalgebra::Vector2;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Standard gravity used when the scenario has none (m/s²): a passive swing needs some.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Settings of the dynamics report, with their defaults; checked by
/// [`DynamicsSettings::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicsSettings {
    /// Seed of the SplitMix64 generator that draws the states (any value).
    pub seed: u64,
    /// Number of random states for the model terms and accelerations (count, ≥ 1).
    pub states: usize,
    /// Joint velocities are drawn uniformly in `±max_speed`, in rad/s (≥ 0).
    pub max_speed: f64,
    /// Joint torques are drawn uniformly in `±max_torque[j]`, in N·m (≥ 0).
    pub max_torque: Vector2<f64>,
    /// Gravity along −y for `g(q)`, the accelerations and the passive swing, in m/s² (> 0).
    pub gravity: f64,
    /// Engine step of the model-term probes and the accelerations, in s (> 0; the
    /// scenario's `dt`).
    pub dt: f64,
    /// Engine substeps per control sample for the per-sample checks of section 2 and
    /// the trajectories and energy of section 3 (count, 1 to `MAX_SUBSTEPS`; the
    /// scenario's `[engine] substeps_per_sample`).
    pub substeps: usize,
    /// Torque `k` of the probe steps that identify the engine's step
    /// ([`engine_step_model`]), in N·m (> 0; typical 0.1 to 10).
    ///
    /// [`engine_step_model`]: super::engine_step_model
    pub probe_torque: f64,
    /// The `dt` ladder for the trajectories and the energy, in s (each > 0, at least 2,
    /// strictly decreasing).
    pub ladder: Vec<f64>,
    /// Length of each trajectory, in s (> 0; a whole multiple of every ladder `dt`).
    pub horizon: f64,
    /// Start joint angles of the trajectories (at rest), in rad.
    pub start_q: Vector2<f64>,
    /// Largest RK4 step of the reference, in s (> 0).
    pub reference_step: f64,
    /// Length of the free motion for the energy, in s (> 0).
    pub energy_duration: f64,
    /// Start joint angles of the free motion, in rad.
    pub energy_q: Vector2<f64>,
    /// Start joint velocities of the free motion, in rad/s (not both zero).
    pub energy_qd: Vector2<f64>,
    /// Scales of the controller's estimated masses and inertias (each > 0; 1 is the
    /// exact model, kept as the baseline).
    pub mismatch_scales: Vec<f64>,
}

impl Default for DynamicsSettings {
    /// 200 states with speeds up to 10 rad/s and torques up to (2, 1) N·m, g = 9.81
    /// m/s², `dt` = 1 ms, [`DEFAULT_SUBSTEPS`] substeps per sample, probe torques of 10 N·m, the ladder
    /// 2, 1, 0.5, 0.25, 0.125 ms over 1 s from `(π/4, π/2)` with an RK4 step of at most
    /// 10 µs, 10 s of free motion from `q = (0.3, 1.1)` rad, `q̇ = (2, −3)` rad/s, and
    /// the scales 0.8, 0.9, 1, 1.1, 1.2.
    fn default() -> Self {
        Self {
            seed: 0x5EED_D1A6,
            states: 200,
            max_speed: 10.0,
            max_torque: Vector2::new(2.0, 1.0),
            gravity: STANDARD_GRAVITY,
            dt: 1e-3,
            substeps: DEFAULT_SUBSTEPS,
            probe_torque: 10.0,
            ladder: vec![2e-3, 1e-3, 0.5e-3, 0.25e-3, 0.125e-3],
            horizon: 1.0,
            start_q: Vector2::new(FRAC_PI_4, FRAC_PI_2),
            reference_step: 1e-5,
            energy_duration: 10.0,
            energy_q: Vector2::new(0.3, 1.1),
            energy_qd: Vector2::new(2.0, -3.0),
            mismatch_scales: vec![0.8, 0.9, 1.0, 1.1, 1.2],
        }
    }
}

impl DynamicsSettings {
    /// The defaults for a scenario: its `dt`, substeps and start angles, and its gravity when it
    /// has some (else [`STANDARD_GRAVITY`]), unless `gravity` (m/s²) overrides it.
    pub fn for_scenario(scenario: &Scenario, gravity: Option<f64>) -> Self {
        let g = gravity.unwrap_or(if scenario.gravity > 0.0 {
            scenario.gravity
        } else {
            STANDARD_GRAVITY
        });
        Self {
            gravity: g,
            dt: scenario.dt,
            substeps: scenario.engine_substeps,
            start_q: scenario.start_q,
            ..Self::default()
        }
    }

    /// Checks every setting; the error names the setting and what is allowed.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        self.validate_draws()?;
        self.validate_steps()?;
        self.validate_ladder()?;
        self.validate_motion()
    }

    /// The drawn states: their count, speeds and torques, and the gravity.
    fn validate_draws(&self) -> Result<(), DynamicsError> {
        if self.states == 0 {
            return bad("states", "must be at least 1".into());
        }
        if !non_negative(self.max_speed) {
            return bad(
                "max_speed",
                format!("{} rad/s must be finite and ≥ 0", self.max_speed),
            );
        }
        if !(non_negative(self.max_torque[0]) && non_negative(self.max_torque[1])) {
            return bad("max_torque", "both must be finite and ≥ 0 N·m".into());
        }
        if !positive(self.gravity) {
            return bad(
                "gravity",
                format!(
                    "{} m/s² must be finite and > 0 (the passive swing needs gravity)",
                    self.gravity
                ),
            );
        }
        Ok(())
    }

    /// The engine's step: its length, substeps and probe torque.
    fn validate_steps(&self) -> Result<(), DynamicsError> {
        if !positive(self.dt) {
            return bad("dt", format!("{} s must be finite and > 0", self.dt));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return bad(
                "substeps",
                format!("{} must be from 1 to {MAX_SUBSTEPS}", self.substeps),
            );
        }
        if !positive(self.probe_torque) {
            return bad(
                "probe_torque",
                format!("{} N·m must be finite and > 0", self.probe_torque),
            );
        }
        Ok(())
    }

    /// The `dt` ladder and the horizon, a whole multiple of each of its steps.
    fn validate_ladder(&self) -> Result<(), DynamicsError> {
        if self.ladder.len() < 2
            || !self.ladder.iter().all(|&d| positive(d))
            || self.ladder.windows(2).any(|w| w[1] >= w[0])
        {
            return bad(
                "ladder",
                "needs at least two finite positive steps, strictly decreasing".into(),
            );
        }
        if !positive(self.horizon) {
            return bad(
                "horizon",
                format!("{} s must be finite and > 0", self.horizon),
            );
        }
        for &d in &self.ladder {
            let n = self.horizon / d;
            if (n - n.round()).abs() > 1e-6 * n {
                return bad(
                    "horizon",
                    format!("{} s is not a whole multiple of dt = {d} s", self.horizon),
                );
            }
        }
        Ok(())
    }

    /// The starts of the trajectories and the free motion, the reference's step, the
    /// free motion's length and the mismatch scales.
    fn validate_motion(&self) -> Result<(), DynamicsError> {
        if !(self.start_q.iter().all(|x| x.is_finite())
            && self.energy_q.iter().all(|x| x.is_finite())
            && self.energy_qd.iter().all(|x| x.is_finite()))
        {
            return bad("start", "joint angles and velocities must be finite".into());
        }
        if self.energy_qd == Vector2::zeros() {
            return bad(
                "energy_qd",
                "must not be zero (free motion needs energy)".into(),
            );
        }
        if !positive(self.reference_step) {
            return bad(
                "reference_step",
                format!("{} s must be > 0", self.reference_step),
            );
        }
        if !positive(self.energy_duration) {
            return bad(
                "energy_duration",
                format!("{} s must be > 0", self.energy_duration),
            );
        }
        if !self.mismatch_scales.iter().all(|&s| positive(s)) {
            return bad("mismatch_scales", "each must be finite and > 0".into());
        }
        Ok(())
    }
}

/// The error of the setting `name`, with what is wrong and what is allowed.
fn bad(name: &'static str, message: String) -> Result<(), DynamicsError> {
    Err(DynamicsError::Setting { name, message })
}

/// True for a finite `x > 0`.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// True for a finite `x ≥ 0`.
fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}
