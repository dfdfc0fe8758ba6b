//! Building what a run needs from its scenario: the planner, the controller (with the
//! blocked decision it is built for), a new motion's planner in the hold, and the engine.

use super::blocked::{blocked_target, blocked_via};
use super::outcome::{Blocked, EpisodeError};
use crate::control::controller::Controller;
use crate::geometry::clearance::ArmClearance;
use crate::model::arm::Robot;
use crate::model::lifted::LiftedModel;
use crate::plan::cost::ObstacleCost;
use crate::plan::planner::Planner;
use crate::plan::regime::RegimeSettings;
use crate::scenario::Scenario;
use crate::sim::engine::Engine;
use nalgebra::{Point2, Vector2};

/// A planner for `task` from the measured joint state `(q, q̇)`, under the scenario's
/// cost, objective, regime bounds and limits (`regime_settings`) and the controller's
/// model `estimate`: set up (Gram matrix, `ν_R*`, step size, the objective's working
/// memory), not iterated.
pub fn planner_from(
    scenario: &Scenario,
    estimate: &Robot,
    clearance: ArmClearance,
    (q, qd): (Vector2<f64>, Vector2<f64>),
    task: &crate::model::task::Task,
) -> Result<Planner, EpisodeError> {
    let samples = task.samples();
    let model = LiftedModel::new(scenario.dt, samples, 2);
    let cost = ObstacleCost::new(
        scenario.cost,
        scenario.margin,
        scenario.paper_sigma,
        clearance,
        &scenario.obstacles,
        q,
        samples,
    )
    .with_scene(scenario.moving_scene());
    let x = estimate.tip(&q);
    let v = estimate.jacobian(&q) * qd;
    let z0 = [x.x, x.y, v.x, v.y];
    Planner::new(model, task, cost, z0, scenario.step_scale)
        .map(|p| {
            p.with_objective(scenario.objective)
                .with_regime(&regime_settings(scenario))
        })
        .map_err(EpisodeError::from)
}

/// The regime bounds an effort plan keeps ([`crate::plan::regime`]): the documented
/// defaults, with the scenario's torque, joint and speed limits and its gravity.
pub fn regime_settings(scenario: &Scenario) -> RegimeSettings {
    RegimeSettings {
        torque_limits: scenario.torque_limits,
        joint_limits: scenario.joint_limits,
        speed_limits: scenario.velocity_limits,
        gravity: scenario.gravity,
        ..RegimeSettings::default()
    }
}

/// Builds the controller of a scenario (planner set up, no iteration run yet), and the
/// blocked-target (or blocked via point) decision it was built for. The global route
/// is not searched here ([`super::prepare`] does that).
pub fn build_controller(
    scenario: &Scenario,
) -> Result<(Controller, Option<Blocked>, Point2<f64>), EpisodeError> {
    let estimate = scenario.estimate();
    let clearance = scenario.clearance_at(&estimate, 0.0)?;
    let blocked = super::limits::blocked_limits(scenario)
        .or_else(|| blocked_target(scenario, &clearance))
        .or_else(|| blocked_via(scenario, &clearance));
    let goal = blocked.as_ref().map_or(scenario.target, |b| b.stop);
    // A blocked run drops the via points: the arm only comes to rest.
    let with_vias = blocked.is_none();
    let controller = controller_to(scenario, clearance, &goal, with_vias)?;
    Ok((controller, blocked, goal))
}

/// The controller of a motion from the scenario's start to `goal` at rest at `T`,
/// through the via points when `with_vias`.
pub(super) fn controller_to(
    scenario: &Scenario,
    clearance: ArmClearance,
    goal: &Point2<f64>,
    with_vias: bool,
) -> Result<Controller, EpisodeError> {
    let estimate = scenario.estimate();
    let task = if with_vias {
        scenario.task_to(goal)
    } else {
        crate::model::task::Task::new(
            scenario.samples,
            2,
            vec![crate::model::task::Target {
                sample: scenario.samples,
                position: vec![goal.x, goal.y],
                velocity: vec![0.0, 0.0],
            }],
        )
    }?;
    let planner = planner_from(
        scenario,
        &estimate,
        clearance,
        (scenario.start_q, Vector2::zeros()),
        &task,
    )?;
    Ok(Controller::new(
        planner,
        estimate,
        scenario.gravity,
        scenario.controller,
    ))
}

/// The planner of a new motion in the hold (see [`crate::run`]): from the measured
/// joint state to `goal`, at rest after `samples` samples, its start movable
/// ([`Planner::restart_from`]); `None` when that is too short for a task with
/// trajectory redundancy.
pub fn new_motion_planner(
    scenario: &Scenario,
    state: (Vector2<f64>, Vector2<f64>),
    goal: &Point2<f64>,
    samples: usize,
) -> Result<Option<Planner>, EpisodeError> {
    let target = crate::model::task::Target {
        sample: samples,
        position: vec![goal.x, goal.y],
        velocity: vec![0.0, 0.0],
    };
    let Ok(task) = crate::model::task::Task::new(samples, 2, vec![target]) else {
        return Ok(None);
    };
    let estimate = scenario.estimate();
    let clearance = scenario.clearance_at(&estimate, 0.0)?;
    planner_from(scenario, &estimate, clearance, state, &task).map(|p| Some(p.with_restart(&task)))
}

/// The planner of the rest of the first motion once a block is re-judged clear
/// ([`super::blocked::block_cleared`]): from the measured joint state at sample `now`
/// through the via points to the target at rest at `T`, its samples counted from
/// `now`; `None` when a via point is already past or the rest is too short for a task
/// with trajectory redundancy.
pub fn rest_of_motion_planner(
    scenario: &Scenario,
    state: (Vector2<f64>, Vector2<f64>),
    now: usize,
) -> Result<Option<Planner>, EpisodeError> {
    let full = scenario.task_to(&scenario.target)?;
    let shifted: Option<Vec<_>> = full
        .targets()
        .iter()
        .map(|t| {
            let mut t = t.clone();
            t.sample = t.sample.checked_sub(now).filter(|&s| s > 0)?;
            Some(t)
        })
        .collect();
    let Some(targets) = shifted else {
        return Ok(None);
    };
    let Ok(task) = crate::model::task::Task::new(scenario.samples - now, 2, targets) else {
        return Ok(None);
    };
    let estimate = scenario.estimate();
    let clearance = scenario.clearance_at(&estimate, 0.0)?;
    planner_from(scenario, &estimate, clearance, state, &task).map(Some)
}

/// The engine of a scenario: its true arm at its start pose, its obstacles (the moving
/// ones on kinematic bodies, placed where they are at `t = 0`), `dt` and gravity.
pub fn engine_for(scenario: &Scenario) -> Result<Engine, EpisodeError> {
    let moving: Vec<bool> = (0..scenario.obstacles.len())
        .map(|k| scenario.motion_of(k).is_dynamic())
        .collect();
    let mut engine = Engine::with_moving_obstacles(
        &scenario.robot,
        &scenario.obstacles,
        &moving,
        scenario.start_q,
        scenario.dt,
        scenario.gravity,
    )
    .and_then(|engine| engine.with_substeps(scenario.engine_substeps))
    .and_then(|engine| engine.with_limits(scenario.torque_limits, scenario.joint_limits))?;
    if moving.contains(&true) {
        for (k, s) in scenario.obstacle_states(0.0).iter().enumerate() {
            if moving[k] {
                engine.set_obstacle(k, &s.center, s.present);
            }
        }
        // Apply the placement (and refresh the narrow phase) without advancing time.
        engine.set_state(&scenario.start_q, &Vector2::zeros());
    }
    Ok(engine)
}
