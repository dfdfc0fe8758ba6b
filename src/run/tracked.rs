//! Plans the controller can track within the torque limits: a rollout of the closed
//! loop on the controller's own model before motion, and a wider margin when the motor
//! would saturate in it.
//!
//! A plan keeps [`crate::plan::regime::LIMIT_MARGIN`] inside every torque limit at its samples (the
//! torque the operational-space controller applies along the planned motion with the
//! estimated model, [`crate::plan::regime::planned_torque`]). The run's torque differs
//! from the plan's by its feedback terms, which act on the tracking error that the
//! held torque of each sample leaves (the plan is the exact zero-order hold of `ν` in
//! task space, eq. 6; the engine holds `Γ`, and the arm's acceleration drifts from `ν`
//! within the sample). Along most plans that is below 0.1 % of a limit. At the least
//! duration, where the least-effort plan rides both limits for a long arc, it is more:
//! the stretched runs of `trajred fuzz --limits --seed 1` scenes 1, 4, 9 and 11 asked up
//! to 0.97 % above their plans, and the motors saturated on 14–148 steps.
//!
//! So a plan with a torque limit is run once before motion in the engine with the
//! controller's model as the arm ([`saturates`]: no noise, no disturbance, the same
//! controller, the same motor limits), and when a motor saturates there the run is
//! planned again with the margin of the next of [`TRACKING_MARGINS`], warm-started
//! from its plan: over its own `T`, or for a stretched run from the stretched horizon
//! upward ([`super::duration`]'s search). With a perfect model that rollout is the run
//! itself, so such a run executes with no saturated step whenever one of the margins
//! gives a plan that keeps the limits in the rollout; under model error it is the
//! controller's own prediction. A run whose last margin still saturates, or whose `T`
//! has no plan within a wider margin, runs the last plan found, and its saturated
//! steps are counted as before.

use super::duration::{judge_at_margin, scaled, stretch_duration_at, LeastDuration, StretchUse};
use super::limits::limit_steps;
use super::outcome::EpisodeError;
use super::sample_loop::{run_planned, Planned};
use crate::scenario::Scenario;
use crate::sim::stress::StressSettings;

/// The wider margins inside the torque and speed limits tried in turn after
/// [`crate::plan::regime::LIMIT_MARGIN`] when the rollout saturates a motor (fractions of each limit).
pub const TRACKING_MARGINS: [f64; 3] = [0.005, 0.01, 0.02];

/// `planned` (the plan [`super::prepare_stretched`] learned for `scenario`), or the plan
/// of a wider margin when a motor saturates in the rollout of `planned` (module
/// documentation). The plans built are added to its [`StretchUse::plans`].
pub(super) fn within_limits(
    scenario: &Scenario,
    planned: Planned,
) -> Result<Planned, EpisodeError> {
    let limited = scenario.torque_limits.iter().any(Option::is_some);
    if !limited || planned.0.blocked.is_some() {
        return Ok(planned);
    }
    let mut planned = planned;
    for margin in TRACKING_MARGINS {
        if !saturates(scenario, &planned)? {
            break;
        }
        match widened(scenario, &planned, margin)? {
            Some(p) => planned = p,
            None => break,
        }
    }
    Ok(planned)
}

/// True when a motor saturates in the rollout of `planned` on the controller's own
/// model: the engine's arm is the estimate, without the scenario's noise and
/// disturbance, the torque limits the scenario's.
pub fn saturates(scenario: &Scenario, planned: &Planned) -> Result<bool, EpisodeError> {
    let mut own = planned.1.clone().unwrap_or_else(|| scenario.clone());
    own.robot = own.estimate();
    (own.mass_scale, own.inertia_scale) = (1.0, 1.0);
    own.stress = StressSettings::default();
    let rollout = (planned.0.clone(), None, StretchUse::default());
    let episode = run_planned(&own, rollout, None, None, None)?;
    let steps = limit_steps(&own, &episode.rows);
    Ok(steps.iter().any(|s| s.saturated > 0))
}

/// The run of `scenario` planned again with the plans aiming `margin` inside the limits,
/// warm-started from `planned`'s plan: over the horizon `planned` ran (its `T`, or the
/// stretched one and upward when it was stretched). `None` when none is found.
fn widened(
    scenario: &Scenario,
    (prepared, stretched, mut used): &Planned,
    margin: f64,
) -> Result<Option<Planned>, EpisodeError> {
    let Some(s) = stretched else {
        used.plans += 1;
        let found = judge_at_margin(scenario, Some(margin), Some(prepared))?;
        return Ok(found.map(|p| (p, None, used)));
    };
    // The stretched horizon was the shortest feasible at the narrower margin, to the
    // search's resolution: one resolution below it is infeasible at a wider one too.
    let step = ((super::duration::DURATION_RESOLUTION / s.dt).round() as usize).max(1);
    let from = LeastDuration {
        seconds: None,
        samples: s.samples,
        plans: 0,
        infeasible: s.samples.saturating_sub(step).max(scenario.samples),
    };
    let (run, plan) = stretch_duration_at(scenario, &from, Some(prepared), margin)?;
    used.plans += run.plans;
    Ok(plan.map(|p| {
        let s = scaled(scenario, run.samples);
        used.stretched_to = Some(s.duration);
        (p, Some(s), used)
    }))
}
