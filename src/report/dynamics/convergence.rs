//! Section 3: the trajectories of each profile over the `dt` ladder, engine against
//! the RK4 reference, and the observed order.

use super::{rk4_zoh, DynamicsError, DynamicsSettings};
use crate::model::arm::Robot;
use crate::report::stats::log_log_slope;
use crate::sim::engine::Engine;
use nalgebra::Vector2;
use std::f64::consts::TAU;

/// A trajectory of section 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// `Γ(t) = (0.3 sin 2πt, 0.1 cos 3t)` N·m, gravity off.
    Torque,
    /// No torque, gravity on: a passive swing from rest.
    Swing,
}

impl Profile {
    /// Both profiles, in report order.
    pub const ALL: [Profile; 2] = [Profile::Torque, Profile::Swing];

    /// Short name used in the report and the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Profile::Torque => "torque",
            Profile::Swing => "swing",
        }
    }

    /// One line on what the profile is.
    pub fn description(&self) -> &'static str {
        match self {
            Profile::Torque => "torque profile (0.3 sin 2πt, 0.1 cos 3t) N·m, gravity off",
            Profile::Swing => "passive swing from rest under gravity, no torque",
        }
    }

    /// The torque at time `t` (s), in N·m.
    pub fn torque(&self, t: f64) -> Vector2<f64> {
        match self {
            Profile::Torque => Vector2::new(0.3 * (TAU * t).sin(), 0.1 * (3.0 * t).cos()),
            Profile::Swing => Vector2::zeros(),
        }
    }

    /// The gravity of the profile under the settings, in m/s².
    pub fn gravity(&self, settings: &DynamicsSettings) -> f64 {
        match self {
            Profile::Torque => 0.0,
            Profile::Swing => settings.gravity,
        }
    }
}

/// Section 3: one profile integrated over the `dt` ladder against RK4.
#[derive(Clone, Debug, PartialEq)]
pub struct Convergence {
    /// The profile.
    pub profile: Profile,
    /// Its gravity, in m/s².
    pub gravity: f64,
    /// Length of the trajectory, in s.
    pub horizon: f64,
    /// The control samples, in s.
    pub dts: Vec<f64>,
    /// Engine substeps per sample (count).
    pub substeps: usize,
    /// `‖q_engine(T) − q_rk4(T)‖` at each sample with `substeps` substeps, in rad.
    pub errors: Vec<f64>,
    /// The same with one substep per sample (Rapier's plain scheme at `dt`), in rad.
    pub errors_one_substep: Vec<f64>,
    /// The reference's own error at each step (RK4 against RK4 at half its step), in rad.
    pub reference_errors: Vec<f64>,
    /// `log(e_i / e_{i+1}) / log(dt_i / dt_{i+1})` for neighbouring steps (of `errors`).
    pub pairwise_orders: Vec<f64>,
    /// Least-squares slope of `log e` against `log dt` over the ladder (of `errors`).
    pub order: f64,
    /// `‖q_rk4(T) − q(0)‖` at the finest step: how far the arm moved, in rad.
    pub moved: f64,
}

/// Section 3: integrates `profile` over the ladder in the engine and by RK4.
pub fn convergence(
    robot: &Robot,
    profile: Profile,
    settings: &DynamicsSettings,
) -> Result<Convergence, DynamicsError> {
    settings.validate()?;
    let g = profile.gravity(settings);
    let q0 = settings.start_q;
    let mut out = Convergence {
        profile,
        gravity: g,
        horizon: settings.horizon,
        dts: settings.ladder.clone(),
        substeps: settings.substeps,
        errors: Vec::new(),
        errors_one_substep: Vec::new(),
        reference_errors: Vec::new(),
        pairwise_orders: Vec::new(),
        order: f64::NAN,
        moved: f64::NAN,
    };
    for &dt in &settings.ladder {
        let steps = (settings.horizon / dt).round() as usize;
        let mut engine = Engine::new(robot, &[], q0, dt, g)?.with_substeps(settings.substeps)?;
        let mut plain = Engine::new(robot, &[], q0, dt, g)?.with_substeps(1)?;
        for k in 0..steps {
            engine.step(&profile.torque(k as f64 * dt));
            plain.step(&profile.torque(k as f64 * dt));
        }
        let sub = (dt / settings.reference_step).ceil().max(1.0) as usize;
        let torque = |t| profile.torque(t);
        let reference = rk4_zoh(robot, torque, q0, g, dt, steps, sub);
        let finer = rk4_zoh(robot, torque, q0, g, dt, steps, 2 * sub);
        out.errors.push((engine.q() - reference).norm());
        out.errors_one_substep.push((plain.q() - reference).norm());
        out.reference_errors.push((reference - finer).norm());
        out.moved = (reference - q0).norm();
    }
    out.pairwise_orders = (1..out.dts.len())
        .map(|i| (out.errors[i - 1] / out.errors[i]).ln() / (out.dts[i - 1] / out.dts[i]).ln())
        .collect();
    out.order = log_log_slope(&out.dts, &out.errors);
    Ok(out)
}
