//! The plan an n-link run follows ([`planned_controller`]): the least-norm plan
//! (eq. 21) when its predicted arm ([`predicted_clearance`]) keeps the margin and the
//! planner's spare ([`ChainPlanSettings::spare`], room for the prediction's own error)
//! from every obstacle, else the one the n-link planner ([`ChainPlanner`]: trajectory redundancy
//! on the whole-arm clearance of the predicted arm) finds within its budget, else the
//! one it finds from the seed of a sampling route ([`super::chain_route`]). When the
//! planner finds none, the run is blocked ([`NO_ROUTE_WITHIN_BUDGET`]: a search that
//! ran out, not a proof that no route exists) and the arm holds still at its start, its
//! tip by the plan at rest and its internal motion by the posture task at the start
//! pose.

use super::chain::{chain_controller, chain_task, controller_for, predicted_clearance};
use super::chain_moving::scene_clearance;
use super::chain_route::{predicted_tip_drift, routed_search, MAX_TIP_DRIFT_M};
use super::outcome::EpisodeError;
use crate::control::chain::{ChainController, ChainPlan, JointTask};
use crate::model::lifted::LiftedModel;
use crate::plan::chain::{ChainPlanSettings, ChainPlanner, ChainRouteSettings};
use crate::scenario::ChainRun;

/// The reason of an n-link run whose planner found no clear plan: `blocked`, with the
/// search stated as what it is (it ran out of evaluations; it proves nothing).
pub const NO_ROUTE_WITHIN_BUDGET: &str = "no route found within budget";

/// Which plan an n-link run follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainPlanKind {
    /// The least-norm plan (eq. 21): its predicted arm keeps the margin.
    LeastNorm,
    /// The n-link planner's plan, whose predicted arm keeps the margin.
    Planned,
    /// None found within budget: the run is blocked and holds the start.
    NotFound,
    /// The planner's plan from the sampling route's seed ([`super::routed_search`]),
    /// after the descent from the least-norm plan found none; its predicted arm keeps
    /// the margin.
    Routed,
}

impl ChainPlanKind {
    /// The word in `summary.json` (`plan`): `least-norm`, `planned`, `routed` or `none
    /// found`.
    pub fn name(&self) -> &'static str {
        match self {
            ChainPlanKind::LeastNorm => "least-norm",
            ChainPlanKind::Planned => "planned",
            ChainPlanKind::NotFound => "none found",
            ChainPlanKind::Routed => "routed",
        }
    }
}

/// How an n-link run's plan was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainPlanning {
    /// Which plan.
    pub kind: ChainPlanKind,
    /// Evaluations of the predicted arm's cost the planner spent (count; 0 when it
    /// did not run).
    pub evaluations: usize,
    /// Its accepted steps (count).
    pub steps: usize,
}

impl ChainPlanning {
    /// The least-norm plan, no search.
    pub const LEAST_NORM: ChainPlanning = ChainPlanning {
        kind: ChainPlanKind::LeastNorm,
        evaluations: 0,
        steps: 0,
    };
}

/// The controller of an n-link run and how its plan was found (module doc).
pub fn planned_controller(s: &ChainRun) -> Result<(ChainController, ChainPlanning), EpisodeError> {
    let straight = chain_controller(s)?;
    let settings = ChainPlanSettings::for_margin(s.margin);
    // The least-norm plan is kept when its predicted arm clears what a planned one is
    // planned to (the margin and the spare for the prediction's error).
    let wanted = settings.margin + settings.spare;
    let clear = s.obstacles.is_empty() || predicted_clearance(s, &straight)?.0 >= wanted;
    if clear && super::chain_limits::within_stops(s, &straight) {
        return Ok((straight, ChainPlanning::LEAST_NORM));
    }
    let model = LiftedModel::new(s.arm.dt, s.samples, 2);
    let task = chain_task(s)?;
    let x0 = s.start_position();
    let z0 = [x0.x, x0.y, 0.0, 0.0];
    let obstacles = scene_clearance(straight.estimate(), s)?;
    let found = ChainPlanner::new(
        straight.internal_motion(),
        &obstacles,
        settings,
        (model, &task),
        (z0, s.arm.start_q),
    )?
    .with_stops(&s.arm.joint_limits)
    .search();
    let mut planning = ChainPlanning {
        kind: if found.clear {
            ChainPlanKind::Planned
        } else {
            ChainPlanKind::NotFound
        },
        evaluations: found.evaluations,
        steps: found.steps,
    };
    if found.clear {
        let planned = controller_for(s, found.plan)?;
        if predicted_tip_drift(&planned, &s.arm.start_q) <= MAX_TIP_DRIFT_M {
            return Ok((planned, planning));
        }
        planning.kind = ChainPlanKind::NotFound;
    }
    let route = ChainRouteSettings::default();
    let routed = routed_search(s, &straight, &obstacles, (settings, route))?;
    if let Some(again) = routed.found {
        planning.evaluations += again.evaluations;
        planning.steps += again.steps;
        let planned = controller_for(s, again.plan)?;
        if again.clear && predicted_tip_drift(&planned, &s.arm.start_q) <= MAX_TIP_DRIFT_M {
            planning.kind = ChainPlanKind::Routed;
            return Ok((planned, planning));
        }
    }
    Ok((holding_controller(s, model, z0)?, planning))
}

/// The controller of a blocked n-link run: the tip held at the start by a plan at rest,
/// and the internal motion held at the start pose by the posture task (whatever the
/// file's joint task). Holding the tip alone lets the rest of the arm move: the range
/// torque compensates gravity for the tip only, so under `joint_task = "none"` the
/// links fell into the ball they were kept from (24 of 35 blocked runs of `trajred
/// compare --redundancy --count 50 --seed 1`, mode T).
fn holding_controller(
    s: &ChainRun,
    model: LiftedModel,
    z0: [f64; 4],
) -> Result<ChainController, EpisodeError> {
    let rest = ChainPlan::from_input(model, vec![0.0; model.input_len()], z0);
    let mut hold = s.clone();
    hold.joint_task.task = JointTask::Posture;
    hold.joint_task.posture = s.arm.start_q;
    controller_for(&hold, rest)
}
