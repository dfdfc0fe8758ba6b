//! The online controller (eqs. 27–31) on top of operational space control (eqs. 2–4).
//!
//! At control sample `j` the controller runs `r` learning iterations of the planner
//! (several, or some before motion starts, are allowed because the feed-forward never
//! depends on measurements: ERRATA, eq. 31), then commands
//!
//! ```text
//! ν(j) = ν_T(j) + K_p (x_ff(j) − x(j)) + K_d (ẋ_ff(j) − ẋ(j))        (eqs. 28–31)
//! Γ    = Jᵀ (Λ̂ ν + μ̂ + p̂)                                          (eqs. 3–4)
//! ```
//!
//! with the sign of eq. (29) corrected (ERRATA) and the hat terms from the controller's
//! *estimated* arm model, which is kept apart from the engine's true one. After the last
//! sample `N` it holds the final planned state with feedback only.

use crate::arm::Robot;
use crate::planner::Planner;
use nalgebra::{Point2, Vector2};

/// Gains and learning schedule of the online controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Position gain `K_p`, in 1/s².
    pub kp: f64,
    /// Velocity gain `K_d`, in 1/s.
    pub kd: f64,
    /// Learning iterations `r` per control sample (count).
    pub iterations_per_sample: usize,
    /// Learning iterations allowed before motion starts, stopping early once the plan has
    /// converged (count; 0 for the paper's schedule).
    pub pre_iterations_max: usize,
    /// A plan has converged when no planned position moves by more than this in one
    /// iteration, in m.
    pub convergence: f64,
}

impl Default for ControllerSettings {
    /// The project's defaults: a critically damped feedback pair with a 60 rad/s natural
    /// frequency (`K_d = 2√K_p`; `ω h = 0.06` at 1 kHz), one iteration per sample, and a
    /// plan iterated to convergence before motion starts (up to 5000 iterations, 0.1 µm
    /// per iteration). At 60 rad/s a ±20 % error in the estimated masses and inertias
    /// still ends within 0.5 mm and 1 cm/s of the target (20 rad/s leaves 2.3 mm and
    /// 4 cm/s on `fig1e`).
    fn default() -> Self {
        Self {
            kp: 3600.0,
            kd: 120.0,
            iterations_per_sample: 1,
            pre_iterations_max: 5000,
            convergence: 1e-7,
        }
    }
}

impl ControllerSettings {
    /// The paper's schedule (Sec. IV-B): `r = 1`, no iterations before motion, `K = 50`
    /// for both the position and the velocity gain.
    pub fn paper() -> Self {
        Self {
            kp: 50.0,
            kd: 50.0,
            iterations_per_sample: 1,
            pre_iterations_max: 0,
            convergence: 1e-7,
        }
    }
}

/// What the controller commands at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Joint torques `Γ`, in N·m.
    pub torque: Vector2<f64>,
    /// Task-space command `ν` (feed-forward plus feedback), in m/s².
    pub acceleration: Vector2<f64>,
    /// Planned position `x_ff(j)` in use, in m.
    pub planned_position: Point2<f64>,
    /// Planned velocity `ẋ_ff(j)` in use, in m/s.
    pub planned_velocity: Vector2<f64>,
}

/// The online point-to-point learning controller.
#[derive(Clone, Debug)]
pub struct Controller {
    planner: Planner,
    estimate: Robot,
    gravity: f64,
    settings: ControllerSettings,
}

impl Controller {
    /// A controller driving `planner`'s plan with the estimated arm `estimate` under the
    /// estimated gravity `gravity` (m/s², along −y).
    pub fn new(
        planner: Planner,
        estimate: Robot,
        gravity: f64,
        settings: ControllerSettings,
    ) -> Self {
        Self {
            planner,
            estimate,
            gravity,
            settings,
        }
    }

    /// Learning iterations before motion starts: until converged, at most
    /// `pre_iterations_max`. Returns how many ran.
    pub fn prepare(&mut self) -> usize {
        self.planner
            .converge(self.settings.pre_iterations_max, self.settings.convergence)
    }

    /// The command at control sample `j` (`0..=N`) for the measured joint state.
    /// Runs `r` learning iterations first for `j < N`. Allocates nothing.
    pub fn step(&mut self, j: usize, q: &Vector2<f64>, qd: &Vector2<f64>) -> Command {
        let n = self.planner.model().samples();
        let feed_forward = if j < n {
            for _ in 0..self.settings.iterations_per_sample {
                self.planner.iterate();
            }
            self.planner.input(j)
        } else {
            Vector2::zeros()
        };
        let (x_ff, v_ff) = self.planner.state(j.min(n));
        let x = self.estimate.tip(q);
        let v = self.estimate.jacobian(q) * qd;
        let nu = feed_forward + self.settings.kp * (x_ff - x) + self.settings.kd * (v_ff - v);
        let torque = self
            .estimate
            .operational_space_torque(q, qd, &nu, self.gravity)
            .unwrap_or_else(|| self.estimate.bias(q, qd) + self.estimate.gravity(q, self.gravity));
        Command {
            torque,
            acceleration: nu,
            planned_position: x_ff,
            planned_velocity: v_ff,
        }
    }

    /// The planner behind the controller.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The settings in use.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }
}
