//! One closed-loop run of a scenario: planner, controller and engine, sample by sample.
//!
//! Set-up builds the task (and detects a blocked target), the planner and the
//! controller, and runs the learning iterations allowed before motion. Then, for each
//! control sample `j = 0..N` (and the hold samples after `T`, see below), it measures
//! the engine state (with the scenario's sensor noise, [`crate::sim::stress`]), asks the
//! controller for the torque, records a [`Row`] of the *true* state, and steps the
//! engine once (`dt = h`) with that torque plus the scenario's torque disturbance.
//!
//! **Hold.** A scenario may ask the controller to keep holding the goal for `hold_s`
//! after `T` (the safety filter still on) before the outcome is judged; the default, 0,
//! judges it at `T`. An arm that is at its goal when a motion ends holds it by feedback
//! alone, and so does any arm once less than `2T` of the run is left. Otherwise an arm
//! that is not at its goal (held back by the filter, off its plan, or slowed by model
//! error) gets a new point-to-point motion, to the goal, at rest `T` after it starts,
//! with the same cost and learning (a new task with trajectory redundancy,
//! eqs. 21–31):
//!
//! - while it is planned, the arm holds still where the motion ended
//!   ([`Controller::hold`]), and the new plan learns at
//!   [`REPLAN_ITERATIONS_PER_SAMPLE`] iterations per sample (under a fifth of a 1 ms
//!   sample), its start moved to each new measured state ([`Planner::restart_from`]:
//!   the learned null-space input does not depend on the start, eq. 23);
//! - it starts once its plan has converged, after [`REPLAN_ITERATIONS_MAX`] iterations,
//!   or when only `2T` of the run is left, whichever comes first;
//! - when it ends the same rule applies again, so a long hold gives an arm several
//!   tries and always leaves at least `T` to settle.
//!
//! Pure feedback would drag such an arm along the barrier towards the goal through the
//! obstacle; a new plan learns a way around it.
//!
//! **Stopped.** When the arm ends at rest short of its goal (at rest at the last sample,
//! or on average over the last 100 ms: an arm held against the barrier jitters with the
//! sensor noise) and the safety filter was still changing the command in the last
//! 100 ms, the outcome is [`Outcome::Stopped`]:
//! the learned command kept asking for motion into an obstacle and the filter held the
//! arm instead. (An arm that the filter let go of and that is still on its way is
//! `missed`.)
//!
//! **Blocked target.** When the arm at the target would clear some obstacle by less
//! than the margin, the target cannot be reached without touching or grazing it. The run
//! then reports [`Outcome::Blocked`] and plans instead to come to rest at the last point
//! of the straight start–target line, walked from the start, where the arm still clears
//! every obstacle by twice the margin (the paper's Fig. 1f). So does a run with a via
//! point whose arm pose lies within the margin of an obstacle, and one for which the
//! global route finds no way ([`prepare`], [`crate::plan::route`]); [`BlockReason`]
//! says which.
//!
//! **Global route.** A plan still inside half the margin after
//! [`ROUTE_AFTER_ITERATIONS`] learning iterations before motion has the global route
//! searched; the route seeds a second planner, and the better plan is kept
//! ([`prepare`]).
//!
//! **Via points.** Each via point's position and velocity errors at its time are
//! reported ([`ViaResult`]); [`Outcome::Reached`] needs every via point met as well as
//! the target.

use crate::control::controller::{
    Command, Controller, REPLAN_ITERATIONS_MAX, REPLAN_ITERATIONS_PER_SAMPLE,
};
use crate::geometry::clearance::{ArmClearance, ArmPoints};
use crate::model::arm::{ElbowBranch, Robot};
use crate::model::lifted::LiftedModel;
use crate::plan::cost::ObstacleCost;
use crate::plan::planner::Planner;
use crate::plan::route::{NoRoute, RouteGrid, RouteSettings, Waypoint};
use crate::scenario::Scenario;
use crate::sim::engine::{Engine, EngineError};
use crate::sim::stress::Stress;
use nalgebra::{Point2, Vector2};

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// At the target within the position tolerance and at rest at `T`, every via point
    /// met ([`ViaResult::met`]).
    Reached,
    /// The target or a via point lies in an obstacle (with the arm's radius and the
    /// margin), or no route joins them ([`BlockReason`]); the arm stopped short.
    Blocked,
    /// The safety filter held the arm: the arm ended at rest (within the speed
    /// tolerance at the last sample, or on average over the last 100 ms) short of its
    /// goal, with the filter still changing the learned command
    /// in the last 100 ms (the command kept asking for motion into an obstacle).
    Stopped,
    /// None of these: the final error or speed is above its tolerance.
    Missed,
}

impl Outcome {
    /// The word used in the console table and `summary.json`.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Blocked => "blocked",
            Outcome::Stopped => "stopped",
            Outcome::Missed => "missed",
        }
    }
}

/// One control sample of a run (one CSV row), SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Time, in s.
    pub t: f64,
    /// Joint angles, in rad.
    pub q: Vector2<f64>,
    /// Joint velocities, in rad/s.
    pub qd: Vector2<f64>,
    /// Torque applied over the step that starts here, in N·m.
    pub tau: Vector2<f64>,
    /// End-effector position, in m.
    pub x: Point2<f64>,
    /// End-effector velocity, in m/s.
    pub v: Vector2<f64>,
    /// Planned position in use, in m.
    pub x_plan: Point2<f64>,
    /// Planned velocity in use, in m/s.
    pub v_plan: Vector2<f64>,
    /// Task-space command `ν` given to operational space control (after the safety
    /// filter), in m/s².
    pub a_cmd: Vector2<f64>,
    /// Exact minimum arm–obstacle distance of the engine state, in m (∞ without obstacles).
    pub clearance: f64,
    /// Rapier's narrow phase held an arm–obstacle contact point with distance ≤ 0.
    pub contact: bool,
    /// The deepest penetration of those contact points, in m (0 without contact).
    pub penetration: f64,
    /// The safety filter changed the learned command at this sample.
    pub filter_active: bool,
    /// `‖ν − ν_cmd‖`, the safety filter's change of the command, in m/s².
    pub filter_dnu: f64,
}

/// Why the safety filter stopped the arm short of its goal.
#[derive(Clone, Debug, PartialEq)]
pub struct Stopped {
    /// The obstacle of the tightest constraint at the filter's last intervention.
    pub obstacle: usize,
    /// Its link (0 from the base, 1 to the tip).
    pub link: usize,
    /// The arm's final clearance to any obstacle, in m.
    pub final_clearance: f64,
    /// Distance from the final position to the goal, in m.
    pub goal_error: f64,
}

/// What makes a run blocked.
#[derive(Clone, Debug, PartialEq)]
pub enum BlockReason {
    /// The arm at the target would clear an obstacle by less than the margin.
    TargetInObstacle,
    /// The arm at via point `via` (0-based, in time order) would clear an obstacle by
    /// less than the margin.
    ViaInObstacle {
        /// The via point.
        via: usize,
    },
    /// No route at the margin joins the start, the via points and the target
    /// ([`crate::plan::route`]); [`Blocked::obstacles`] close the way.
    NoRoute {
        /// The closed leg: 0 from the start to the first via point (or the target),
        /// `k` from via point `k − 1` on.
        leg: usize,
        /// The workspace edge closes the way together with the obstacles.
        workspace_edge: bool,
    },
}

impl BlockReason {
    /// The words used in `summary.json`: `target in obstacle`, `via in obstacle` or
    /// `no route`.
    pub fn name(&self) -> &'static str {
        match self {
            BlockReason::TargetInObstacle => "target in obstacle",
            BlockReason::ViaInObstacle { .. } => "via in obstacle",
            BlockReason::NoRoute { .. } => "no route",
        }
    }
}

/// Why a run is blocked, and where the arm stops instead.
#[derive(Clone, Debug, PartialEq)]
pub struct Blocked {
    /// What blocks the run.
    pub reason: BlockReason,
    /// The obstacle that blocks the target or via point (the closest one), or the
    /// first of those that close the way.
    pub obstacle: usize,
    /// Every obstacle that blocks: those within the margin of the arm at the target or
    /// via point, or those that close the way.
    pub obstacles: Vec<usize>,
    /// The arm's clearance to [`Blocked::obstacle`] at the target (or via point), in m;
    /// for `no route`, the arm's clearance at the target to any obstacle.
    pub clearance_at_target: f64,
    /// Where the arm comes to rest instead, in m.
    pub stop: Point2<f64>,
}

impl Blocked {
    /// One line saying why, for a scenario with the clearance margin `margin` (m) and
    /// the target `target`.
    pub fn describe(&self, margin: f64, target: &Point2<f64>) -> String {
        let short = (target - self.stop).norm() * 1e3;
        let list = self
            .obstacles
            .iter()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        match &self.reason {
            BlockReason::TargetInObstacle => format!(
                "target blocked by obstacle {}: the arm there clears it by {:.1} mm, below \
                 the {:.0} mm margin; stopped {short:.1} mm short",
                self.obstacle,
                self.clearance_at_target * 1e3,
                margin * 1e3
            ),
            BlockReason::ViaInObstacle { via } => format!(
                "via point {via} in obstacle {}: the arm there clears it by {:.1} mm, below \
                 the {:.0} mm margin; stopped {short:.1} mm short of the target",
                self.obstacle,
                self.clearance_at_target * 1e3,
                margin * 1e3
            ),
            BlockReason::NoRoute {
                leg,
                workspace_edge,
            } => format!(
                "no route at the {:.0} mm margin {}: obstacle(s) {list}{} close the way; \
                 stopped {short:.1} mm short of the target",
                margin * 1e3,
                if *leg == 0 {
                    "from the start".to_string()
                } else {
                    format!("from via point {}", leg - 1)
                },
                if *workspace_edge {
                    " with the workspace edge"
                } else {
                    ""
                }
            ),
        }
    }
}

/// A via point's result: the arm's state at the via point's time against the wanted one.
#[derive(Clone, Debug, PartialEq)]
pub struct ViaResult {
    /// The via point's time, in s.
    pub time: f64,
    /// The wanted position, in m.
    pub position: Point2<f64>,
    /// Distance of the end-effector from it at that time, in m.
    pub position_error: f64,
    /// Difference of the end-effector velocity from the wanted one, in m/s.
    pub velocity_error: f64,
    /// Within the position tolerance and [`VIA_VELOCITY_TOLERANCE_MPS`].
    pub met: bool,
}

/// Velocity tolerance of a via point, in m/s: a via point is met within the scenario's
/// position tolerance and this. The arm passes a via point in motion, so its velocity
/// error is the tracking loop's (`K_d` times the velocity error balances `K_p` times
/// the position error): 0.05 m/s is 50 mm/s.
pub const VIA_VELOCITY_TOLERANCE_MPS: f64 = 0.05;

/// Learning iterations before motion after which a plan that still clears some obstacle
/// by less than half the margin (see [`prepare`]) is judged stuck and the global route is searched
/// ([`crate::plan::route`]; see the module doc).
pub const ROUTE_AFTER_ITERATIONS: usize = 500;

/// The result of one run.
#[derive(Clone, Debug)]
pub struct Episode {
    /// The scenario that was run.
    pub scenario: Scenario,
    /// One row per control sample `j = 0..=N + hold samples`.
    pub rows: Vec<Row>,
    /// How the run ended.
    pub outcome: Outcome,
    /// Set when the target was blocked.
    pub blocked: Option<Blocked>,
    /// Set when the outcome is [`Outcome::Stopped`].
    pub stopped: Option<Stopped>,
    /// The point the run aimed to be at rest at, at `T`, in m.
    pub goal: Point2<f64>,
    /// Distance from the final position to the target, in m.
    pub final_error: f64,
    /// Distance from the final position to the goal (the stop point when blocked), in m.
    pub goal_error: f64,
    /// Final end-effector speed, in m/s.
    pub final_speed: f64,
    /// Smallest clearance over the run, in m.
    pub min_clearance: f64,
    /// Number of rows with an engine contact.
    pub contact_steps: usize,
    /// The deepest arm–obstacle penetration Rapier's narrow phase saw, in m (0: none).
    pub max_penetration: f64,
    /// Number of rows where the safety filter changed the command.
    pub filter_interventions: usize,
    /// Largest change of the command by the safety filter, in m/s².
    pub filter_peak_dnu: f64,
    /// Rows where no command met every barrier constraint (the least-violating was
    /// taken).
    pub filter_infeasible: usize,
    /// Largest |torque| of either joint over the run, in N·m.
    pub peak_torque: f64,
    /// Largest distance between the planned and the actual position, in m.
    pub peak_tracking_error: f64,
    /// Learning iterations before motion.
    pub pre_iterations: usize,
    /// Learning iterations in all.
    pub iterations: usize,
    /// The gradient step `α` used (eq. 25).
    pub step_size: f64,
    /// Smallest whole-arm clearance of the final plan, over its samples, in m.
    pub plan_min_clearance: f64,
    /// The plan as it stood when motion started: positions of samples `0..=N`, in m.
    pub initial_plan: Vec<Point2<f64>>,
    /// Effort `h·Σ|ν(j)|²` of the plan when motion started, in m²/s³.
    pub plan_effort: f64,
    /// New motions the hold gave an arm that was short of its goal when a motion ended.
    pub replans: usize,
    /// Per via point, in time order: the arm's errors at its time.
    pub vias: Vec<ViaResult>,
    /// What the global route did.
    pub route: RouteUse,
}

/// A run that could not be set up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The engine could not be built.
    #[error("engine: {0}")]
    Engine(EngineError),
    /// The geometry or task is unusable (already caught by scenario validation).
    #[error("{0}")]
    Setup(String),
}

/// Finds whether the target is blocked and, if so, where to stop instead.
pub fn blocked_target(scenario: &Scenario, clearance: &ArmClearance) -> Option<Blocked> {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    let qt = robot.inverse_kinematics(&scenario.target, branch, scenario.start_q[0])?;
    let (obstacle, clearance_at_target, obstacles) =
        within_margin(clearance, &qt, scenario.margin)?;
    // The walk stops short of every obstacle on the line, not only the blocking one:
    // the plan to the stop point then starts clear.
    let all: Vec<usize> = (0..clearance.obstacle_count()).collect();
    Some(Blocked {
        reason: BlockReason::TargetInObstacle,
        stop: stop_point(scenario, clearance, &all),
        obstacle,
        obstacles,
        clearance_at_target,
    })
}

/// The closest obstacle within `margin` of the arm at `q`, its clearance, and every
/// obstacle within the margin.
fn within_margin(
    clearance: &ArmClearance,
    q: &Vector2<f64>,
    margin: f64,
) -> Option<(usize, f64, Vec<usize>)> {
    let mut blocking: Option<(usize, f64)> = None;
    let mut all = Vec::new();
    clearance.for_each_pair_within(q, margin, |p| {
        if blocking.is_none_or(|(_, d)| p.distance < d) {
            blocking = Some((p.obstacle, p.distance));
        }
        if !all.contains(&p.obstacle) {
            all.push(p.obstacle);
        }
    });
    blocking.map(|(k, d)| (k, d, all))
}

/// Finds the first via point whose arm pose (on the start's elbow branch, like the
/// route) clears some obstacle by less than the margin.
pub fn blocked_via(scenario: &Scenario, clearance: &ArmClearance) -> Option<Blocked> {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    scenario.vias.iter().enumerate().find_map(|(via, v)| {
        let q = robot.inverse_kinematics(&v.position, branch, scenario.start_q[0])?;
        let (obstacle, d, obstacles) = within_margin(clearance, &q, scenario.margin)?;
        Some(Blocked {
            reason: BlockReason::ViaInObstacle { via },
            stop: stop_point(
                scenario,
                clearance,
                &(0..clearance.obstacle_count()).collect::<Vec<_>>(),
            ),
            obstacle,
            obstacles,
            clearance_at_target: d,
        })
    })
}

/// The last point of the straight start–target line, walked from the start in 0.5 mm
/// steps, before the first point where one of `obstacles` comes within twice the
/// margin of the arm (the paper's Fig. 1f).
fn stop_point(scenario: &Scenario, clearance: &ArmClearance, obstacles: &[usize]) -> Point2<f64> {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    let start = scenario.start_position();
    let q_at = |x: &Point2<f64>| robot.inverse_kinematics(x, branch, scenario.start_q[0]);
    let chord = scenario.target - start;
    let steps = (chord.norm() / 5e-4).ceil().max(1.0) as usize;
    let mut stop = start;
    for k in 1..=steps {
        let x = start + chord * (k as f64 / steps as f64);
        let close = q_at(&x).is_some_and(|q| {
            obstacles.iter().any(|&o| {
                [0, 1]
                    .iter()
                    .any(|&i| clearance.pair(i, o, &q, 2.0 * scenario.margin).is_some())
            })
        });
        if close {
            break;
        }
        stop = x;
    }
    stop
}

/// A planner for `task` from the measured joint state `(q, q̇)`, under the scenario's
/// cost, objective and the controller's model `estimate`: set up (Gram matrix, `ν_R*`,
/// step size, the objective's working memory), not iterated.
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
        .map(|p| p.with_objective(scenario.objective))
        .map_err(|e| EpisodeError::Setup(e.to_string()))
}

/// Builds the controller of a scenario (planner set up, no iteration run yet), and the
/// blocked-target (or blocked via point) decision it was built for. The global route
/// is not searched here ([`prepare`] does that).
pub fn build_controller(
    scenario: &Scenario,
) -> Result<(Controller, Option<Blocked>, Point2<f64>), EpisodeError> {
    let estimate = scenario.estimate();
    let clearance = scenario
        .clearance_at(&estimate, 0.0)
        .map_err(|e| EpisodeError::Setup(e.to_string()))?;
    let blocked =
        blocked_target(scenario, &clearance).or_else(|| blocked_via(scenario, &clearance));
    let goal = blocked.as_ref().map_or(scenario.target, |b| b.stop);
    // A blocked run drops the via points: the arm only comes to rest.
    let with_vias = blocked.is_none();
    let controller = controller_to(scenario, clearance, &goal, with_vias)?;
    Ok((controller, blocked, goal))
}

/// The controller of a motion from the scenario's start to `goal` at rest at `T`,
/// through the via points when `with_vias`.
fn controller_to(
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
    }
    .map_err(|e| EpisodeError::Setup(e.to_string()))?;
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

/// What the global route did for a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RouteUse {
    /// The route was searched (the learning alone stayed stuck).
    pub searched: bool,
    /// The plan followed was seeded from the route.
    pub seeded: bool,
    /// Wall-clock-free cost of the search: clearance queries made (count).
    pub queries: usize,
}

/// A controller ready for motion: its plan learned before motion, the blocked decision,
/// the goal, and the learning iterations run.
pub struct Prepared {
    /// The controller.
    pub controller: Controller,
    /// Set when the run is blocked.
    pub blocked: Option<Blocked>,
    /// Where the arm aims to be at rest at `T`, in m.
    pub goal: Point2<f64>,
    /// Learning iterations before motion, of every plan tried.
    pub pre_iterations: usize,
    /// What the route did.
    pub route: RouteUse,
}

/// Smallest whole-arm clearance of a planner's current plan, over samples `0..=N`
/// (the arm on the start's branch), in m; `−∞` when a sample is out of reach.
pub fn plan_clearance(planner: &Planner) -> f64 {
    let clearance = planner.cost().clearance();
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&planner.cost().planned_q(0));
    (0..=planner.model().samples())
        .map(|j| {
            let x = planner.state(j).0;
            ArmPoints::from_tip(robot, &x, branch).map_or(f64::NEG_INFINITY, |arm| {
                let mut d = f64::INFINITY;
                clearance.for_each_pair_within_at(&arm, 1.0, |p| d = d.min(p.distance));
                d
            })
        })
        .fold(f64::INFINITY, f64::min)
}

/// Builds the controller and learns its plan before motion (see the module doc; a
/// blocked run's plan, to its stop point, learns the same way):
/// [`ROUTE_AFTER_ITERATIONS`] iterations (or the schedule's `pre_iterations_max`, when
/// smaller) from the least-norm plan; a plan that still clears some obstacle by less
/// than half the margin (or 90 % of the start pose's clearance, when that is smaller)
/// then has the global route searched. No route makes the run
/// `blocked`. With a route and iterations left, a second planner is seeded from it
/// and learns with the rest of the budget; it is kept when it clears half the margin,
/// else the first one learns its rest too and the plan that clears more is kept.
pub fn prepare(scenario: &Scenario) -> Result<Prepared, EpisodeError> {
    let (mut controller, blocked, goal) = build_controller(scenario)?;
    let settings = *controller.settings();
    let (max, tol) = (settings.pre_iterations_max, settings.convergence);
    let mut route = RouteUse::default();
    if scenario.obstacles.is_empty() {
        let pre_iterations = controller.prepare();
        return Ok(Prepared {
            controller,
            blocked,
            goal,
            pre_iterations,
            route,
        });
    }
    let fresh = controller.planner().clone();
    let mut a = fresh.clone();
    let first = a.converge(ROUTE_AFTER_ITERATIONS.min(max), tol);
    // A start pose closer than the margin bounds every plan's clearance: judge the
    // plan against 90 % of it then.
    let start_clearance = fresh.cost().clearance().min_distance(&scenario.start_q);
    let enough = (0.5 * scenario.margin).min(0.9 * start_clearance);
    if plan_clearance(&a) >= enough {
        if !a.is_converged(tol) {
            a.converge(max - first, tol);
        }
        let pre_iterations = a.iterations();
        controller.replan(a);
        return Ok(Prepared {
            controller,
            blocked,
            goal,
            pre_iterations,
            route,
        });
    }
    route.searched = true;
    let clearance = fresh.cost().clearance();
    let mut grid = RouteGrid::new(
        clearance,
        scenario.margin,
        &scenario.start_q,
        &RouteSettings::default(),
    );
    // A blocked run's plan goes to its stop point, without the via points.
    let with_vias = blocked.is_none();
    let waypoints = waypoints_for(scenario, &goal, with_vias);
    let found = grid.search(clearance, &scenario.start_q, &waypoints);
    route.queries = grid.queries;
    let found = match (found, &blocked) {
        (Ok(r), _) if first < max => r,
        (Err(no), None) => return blocked_by_no_route(scenario, no, route),
        _ => {
            // No iterations left to learn from the route (the paper's schedule), or a
            // blocked run's stop point without a route: the first plan goes on alone.
            if !a.is_converged(tol) {
                a.converge(max - first, tol);
            }
            let pre_iterations = a.iterations();
            controller.replan(a);
            return Ok(Prepared {
                controller,
                blocked,
                goal,
                pre_iterations,
                route,
            });
        }
    };
    let mut b = fresh;
    let nu = found.reference_input(
        controller.estimate(),
        scenario.dt,
        Vector2::zeros(),
        &waypoints,
    );
    b.seed_null_space(&nu);
    b.converge(max - first, tol);
    let seeded_clear = plan_clearance(&b);
    let (keep, other, seeded) = if seeded_clear >= enough {
        (b, a, true)
    } else {
        if !a.is_converged(tol) {
            a.converge(max - first, tol);
        }
        if seeded_clear > plan_clearance(&a) {
            (b, a, true)
        } else {
            (a, b, false)
        }
    };
    route.seeded = seeded;
    let pre_iterations = keep.iterations() + other.iterations();
    controller.replan(other);
    controller.replan(keep);
    Ok(Prepared {
        controller,
        blocked,
        goal,
        pre_iterations,
        route,
    })
}

/// The via points (when `with_vias`) and the goal as the route's waypoints.
fn waypoints_for(scenario: &Scenario, goal: &Point2<f64>, with_vias: bool) -> Vec<Waypoint> {
    let vias = if with_vias { &scenario.vias[..] } else { &[] };
    let mut out: Vec<Waypoint> = vias
        .iter()
        .map(|v| Waypoint {
            sample: (v.time / scenario.dt).round() as usize,
            position: v.position,
            velocity: v.velocity,
        })
        .collect();
    out.push(Waypoint {
        sample: scenario.samples,
        position: *goal,
        velocity: Vector2::zeros(),
    });
    out
}

/// A run blocked because no route exists: the arm comes to rest on the straight line
/// short of the first obstacle that closes the way (all of them when none is on it).
fn blocked_by_no_route(
    scenario: &Scenario,
    no: NoRoute,
    route: RouteUse,
) -> Result<Prepared, EpisodeError> {
    let estimate = scenario.estimate();
    let clearance = scenario
        .clearance_at(&estimate, 0.0)
        .map_err(|e| EpisodeError::Setup(e.to_string()))?;
    let all: Vec<usize> = (0..scenario.obstacles.len()).collect();
    let stop = stop_point(scenario, &clearance, &all);
    let branch = ElbowBranch::of(&scenario.start_q);
    let at_target = estimate
        .inverse_kinematics(&scenario.target, branch, scenario.start_q[0])
        .map_or(f64::NAN, |q| clearance.min_distance(&q));
    let blocked = Blocked {
        reason: BlockReason::NoRoute {
            leg: no.leg,
            workspace_edge: no.workspace_edge,
        },
        obstacle: no.obstacles.first().copied().unwrap_or(0),
        obstacles: no.obstacles,
        clearance_at_target: at_target,
        stop,
    };
    let mut controller = controller_to(scenario, clearance, &stop, false)?;
    let pre_iterations = controller.prepare();
    Ok(Prepared {
        controller,
        blocked: Some(blocked),
        goal: stop,
        pre_iterations,
        route,
    })
}

/// The planner of a new motion in the hold (see the module doc): from the measured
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
    let clearance = scenario
        .clearance_at(&estimate, 0.0)
        .map_err(|e| EpisodeError::Setup(e.to_string()))?;
    planner_from(scenario, &estimate, clearance, state, &task).map(|p| Some(p.with_restart(&task)))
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
    .map_err(EpisodeError::Engine)?;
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

/// Runs a scenario in the engine, end to end.
pub fn run(scenario: &Scenario) -> Result<Episode, EpisodeError> {
    run_timed(scenario, None)
}

/// [`run`], and when `step_times` is given, the wall-clock time of each control
/// sample's controller work (the obstacle measurement, the learning iterations, the
/// filter and the torque), in s, pushed into it (for `trajred compare`; never in tests).
pub fn run_timed(
    scenario: &Scenario,
    mut step_times: Option<&mut Vec<f64>>,
) -> Result<Episode, EpisodeError> {
    let Prepared {
        mut controller,
        blocked,
        goal,
        pre_iterations,
        route,
    } = prepare(scenario)?;
    let truth: Robot = scenario.robot;
    let mut geometry = scenario
        .clearance_at(&truth, 0.0)
        .map_err(|e| EpisodeError::Setup(e.to_string()))?;
    let mut engine = engine_for(scenario)?;

    let plan_effort = controller.planner().effort();
    let initial_plan = (0..=scenario.samples)
        .map(|j| controller.planner().state(j).0)
        .collect();

    let last = scenario.samples + scenario.hold_samples;
    let mut stress = Stress::new(scenario.stress);
    let mut rows = Vec::with_capacity(last + 1);
    let mut last_pair = None;
    let mut infeasible = 0;
    let mut motions = Motions {
        offset: 0,
        replans: 0,
        pending: None,
        last,
    };
    let scene = scenario.moving_scene();
    let mut states = scenario.obstacle_states(0.0);
    let mut next = states.clone();
    for j in 0..=last {
        let t = j as f64 * scenario.dt;
        let mut started = None;
        if let Some(scene) = &scene {
            // The obstacles' true state now: measured (exactly) by the controller,
            // placed in the true geometry, and driven in the engine to where they are
            // at the step's end.
            scene.truth(t, &mut states);
            scene.truth(t + scenario.dt, &mut next);
            for &k in scene.dynamic() {
                geometry.place(k, states[k].center, states[k].present);
                engine.drive_obstacle(k, &next[k].center, states[k].present);
            }
            started = step_times.as_ref().map(|_| std::time::Instant::now());
            controller.observe(t, motions.offset as f64 * scenario.dt, &states);
            if let Some((planner, _)) = &mut motions.pending {
                planner.observe_obstacles(t, t, &states);
            }
        }
        let (q, qd) = (engine.q(), engine.qd());
        let (qm, qdm) = stress.measure(&q, &qd);
        if started.is_none() {
            started = step_times.as_ref().map(|_| std::time::Instant::now());
        }
        let cmd = motions.command(scenario, &mut controller, &goal, j, (&qm, &qdm))?;
        if let (Some(times), Some(started)) = (step_times.as_deref_mut(), started) {
            times.push(started.elapsed().as_secs_f64());
        }
        let tau = stress.disturb(&cmd.torque);
        if cmd.filter.active {
            last_pair = cmd.filter.pair.or(last_pair);
            infeasible += usize::from(cmd.filter.infeasible);
        }
        rows.push(Row {
            t,
            q,
            qd,
            tau,
            x: truth.tip(&q),
            v: truth.jacobian(&q) * qd,
            x_plan: cmd.planned_position,
            v_plan: cmd.planned_velocity,
            a_cmd: cmd.acceleration,
            clearance: geometry.min_distance(&q),
            contact: false,
            penetration: 0.0,
            filter_active: cmd.filter.active,
            filter_dnu: cmd.filter.change,
        });
        // Rapier's narrow phase runs at the start of a step on the poses it starts from,
        // so the contact state of row j is known after the step that leaves it. The step
        // after the last row only serves that check.
        engine.step(&tau);
        rows[j].contact = engine.in_contact();
        rows[j].penetration = engine.deepest_penetration();
    }
    let mut episode = summarise(
        scenario,
        rows,
        blocked,
        goal,
        &controller,
        pre_iterations,
        initial_plan,
        last_pair,
    );
    episode.filter_infeasible = infeasible;
    episode.replans = motions.replans;
    episode.route = route;
    episode.plan_effort = plan_effort;
    Ok(episode)
}

/// The motions of a run: the sample the current one started at, the new motions a long
/// hold gave, and the one being planned while the arm holds still.
struct Motions {
    /// The sample at which the motion being followed started.
    offset: usize,
    /// New motions given so far.
    replans: usize,
    /// A new motion being planned while the arm holds still: its planner (its start
    /// moved to each measured state; a fresh planner, so its iterations are the ones run
    /// for it) and the point held.
    pending: Option<(Planner, Point2<f64>)>,
    /// The last sample of the run.
    last: usize,
}

impl Motions {
    /// The command at sample `j` for the measured joint state `(q, q̇)`: the current
    /// motion's, or, in a long hold, the hold's while a new motion is planned (see the
    /// module doc).
    fn command(
        &mut self,
        scenario: &Scenario,
        controller: &mut Controller,
        goal: &Point2<f64>,
        j: usize,
        (qm, qdm): (&Vector2<f64>, &Vector2<f64>),
    ) -> Result<Command, EpisodeError> {
        let n = scenario.samples;
        let settings = &scenario.controller;
        let estimate = controller.estimate();
        let (xm, vm) = (estimate.tip(qm), estimate.jacobian(qm) * qdm);
        if self.pending.is_none() && j == self.offset + n && self.last - j >= 2 * n {
            // A motion ends with at least 2T of the run left: an arm short of its goal
            // holds still while a new motion to the goal is planned.
            let off = (xm - goal).norm() > scenario.position_tolerance
                || vm.norm() > scenario.speed_tolerance;
            if off {
                self.pending = new_motion_planner(scenario, (*qm, *qdm), goal, n)?.map(|p| (p, xm));
            }
        }
        let replan_max = settings.pre_iterations_max.max(REPLAN_ITERATIONS_MAX);
        Ok(match self.pending.take() {
            Some((mut planner, hold)) => {
                planner.restart_from([xm.x, xm.y, vm.x, vm.y]);
                planner.converge(REPLAN_ITERATIONS_PER_SAMPLE, settings.convergence);
                // Start once converged, out of iterations, or when only 2T is left.
                if planner.is_converged(settings.convergence)
                    || planner.iterations() >= replan_max
                    || self.last - j <= 2 * n
                {
                    controller.replan(planner);
                    self.offset = j;
                    self.replans += 1;
                    controller.step(0, qm, qdm)
                } else {
                    let cmd = controller.hold(&hold, qm, qdm);
                    self.pending = Some((planner, hold));
                    cmd
                }
            }
            None => controller.step(j - self.offset, qm, qdm),
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    scenario: &Scenario,
    rows: Vec<Row>,
    blocked: Option<Blocked>,
    goal: Point2<f64>,
    controller: &Controller,
    pre_iterations: usize,
    initial_plan: Vec<Point2<f64>>,
    last_pair: Option<(usize, usize)>,
) -> Episode {
    let last = rows[rows.len() - 1];
    let final_error = (last.x - scenario.target).norm();
    let goal_error = (last.x - goal).norm();
    let final_speed = last.v.norm();
    let at_rest = final_speed <= scenario.speed_tolerance;
    let filter_interventions = rows.iter().filter(|r| r.filter_active).count();
    let vias = via_results(scenario, &rows);
    let reached =
        final_error <= scenario.position_tolerance && at_rest && vias.iter().all(|v| v.met);
    // Held: the filter changed the command within the last 100 ms of the run.
    let recent = ((0.1 / scenario.dt).round() as usize).max(1);
    let held = rows.iter().rev().take(recent).any(|r| r.filter_active);
    // Stopped where it is: its mean speed over those 100 ms within the speed tolerance.
    // (An arm the barrier holds jitters with the sensor noise, which `k₀` turns into
    // command noise; it goes nowhere, though its speed at the last sample may exceed
    // the tolerance.)
    let window = rows.len().min(recent + 1);
    let first = rows[rows.len() - window];
    let span = (window - 1).max(1) as f64 * scenario.dt;
    let stays = at_rest || (last.x - first.x).norm() / span <= scenario.speed_tolerance;
    let stopped = match last_pair {
        Some((link, obstacle))
            if blocked.is_none()
                && !reached
                && stays
                && held
                && goal_error > scenario.position_tolerance =>
        {
            Some(Stopped {
                obstacle,
                link,
                final_clearance: last.clearance,
                goal_error,
            })
        }
        _ => None,
    };
    let outcome = if blocked.is_some() {
        Outcome::Blocked
    } else if reached {
        Outcome::Reached
    } else if stopped.is_some() {
        Outcome::Stopped
    } else {
        Outcome::Missed
    };
    let planner = controller.planner();
    let clearance = planner.cost().clearance();
    // The last plan followed: the hold's new motion when there was one.
    let plan_min_clearance = (0..=planner.model().samples())
        .map(|j| planner.cost().planned_q(j))
        .map(|q| clearance.min_distance(&q))
        .fold(f64::INFINITY, f64::min);
    Episode {
        outcome,
        final_error,
        goal_error,
        final_speed,
        min_clearance: rows
            .iter()
            .map(|r| r.clearance)
            .fold(f64::INFINITY, f64::min),
        contact_steps: rows.iter().filter(|r| r.contact).count(),
        max_penetration: rows.iter().map(|r| r.penetration).fold(0.0, f64::max),
        filter_interventions,
        filter_peak_dnu: rows.iter().map(|r| r.filter_dnu).fold(0.0, f64::max),
        filter_infeasible: 0,
        peak_torque: rows.iter().map(|r| r.tau.amax()).fold(0.0, f64::max),
        peak_tracking_error: rows
            .iter()
            .map(|r| (r.x - r.x_plan).norm())
            .fold(0.0, f64::max),
        pre_iterations,
        iterations: controller.iterations(),
        step_size: planner.step_size(),
        plan_min_clearance,
        initial_plan,
        plan_effort: f64::NAN,
        replans: 0,
        vias,
        route: RouteUse::default(),
        scenario: scenario.clone(),
        rows,
        blocked,
        stopped,
        goal,
    }
}

/// Each via point's errors at its time (the row of its sample).
fn via_results(scenario: &Scenario, rows: &[Row]) -> Vec<ViaResult> {
    scenario
        .vias
        .iter()
        .map(|v| {
            let j = ((v.time / scenario.dt).round() as usize).min(rows.len() - 1);
            let (position_error, velocity_error) = (
                (rows[j].x - v.position).norm(),
                (rows[j].v - v.velocity).norm(),
            );
            ViaResult {
                time: v.time,
                position: v.position,
                position_error,
                velocity_error,
                met: position_error <= scenario.position_tolerance
                    && velocity_error <= VIA_VELOCITY_TOLERANCE_MPS,
            }
        })
        .collect()
}
