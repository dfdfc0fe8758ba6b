//! The sample loop of a run: measure, command, record, step, sample by sample, with
//! the new motions a long hold gives ([`Motions`]).

use super::blocked::block_cleared;
use super::build::{engine_for, new_motion_planner, rest_of_motion_planner};
use super::duration::{prepare_stretched, StretchUse};
use super::judge::{judge, Record};
use super::outcome::{BlockReason, Blocked, Episode, EpisodeError, Row};
use super::prepare::Prepared;
use crate::control::controller::{
    Command, Controller, REPLAN_ITERATIONS_MAX, REPLAN_ITERATIONS_PER_SAMPLE,
};
use crate::geometry::clearance::ArmClearance;
use crate::geometry::motion::{MovingScene, ObstacleState};
use crate::model::arm::Robot;
use crate::plan::planner::Planner;
use crate::scenario::Scenario;
use crate::sim::engine::Engine;
use crate::sim::stress::Stress;
use nalgebra::{Point2, Vector2};
use std::time::Instant;

/// Runs a scenario in the engine, end to end.
pub fn run(scenario: &Scenario) -> Result<Episode, EpisodeError> {
    run_timed(scenario, None)
}

/// [`run`], and when `step_times` is given, the wall-clock time of each control
/// sample's controller work (the obstacle measurement, the learning iterations, the
/// filter and the torque), in s, pushed into it (for `trajred compare`; never in tests).
pub fn run_timed(
    scenario: &Scenario,
    step_times: Option<&mut Vec<f64>>,
) -> Result<Episode, EpisodeError> {
    run_corrected(scenario, None, None, step_times)
}

/// [`run_timed`] with the plan's tracking input corrected before motion by
/// `correction` in target space ([`Planner::correct_range`]), when given and the run is
/// not blocked: one trial of learning across trials ([`crate::run::trials`]). With
/// `held`, the first motion's hold after `T` holds the arm at that point (m, at rest:
/// [`Controller::hold`]) instead of at the corrected plan's end, whose position and
/// velocity the correction shifted.
pub(super) fn run_corrected(
    scenario: &Scenario,
    correction: Option<&[f64]>,
    held: Option<Point2<f64>>,
    step_times: Option<&mut Vec<f64>>,
) -> Result<Episode, EpisodeError> {
    let planned = prepare_stretched(scenario)?;
    run_planned(scenario, planned, correction, held, step_times)
}

/// What [`prepare_stretched`] gives for a scenario: its plan learned before motion, the
/// stretched scenario (when stretched) and what the stretch did.
pub(super) type Planned = (Prepared, Option<Scenario>, StretchUse);

/// [`run_corrected`] from `planned`, the plan [`prepare_stretched`] learned for
/// `scenario` or for one that differs from it only in its `[stress]` (the learning
/// before motion does not depend on the noise): learning across trials learns the plan
/// once ([`Planner::correct_range`] leaves the learning's plan alone) and runs it
/// with each trial's noise.
pub(super) fn run_planned(
    scenario: &Scenario,
    (prepared, stretched, stretch): Planned,
    correction: Option<&[f64]>,
    held: Option<Point2<f64>>,
    mut step_times: Option<&mut Vec<f64>>,
) -> Result<Episode, EpisodeError> {
    let (prepared, stretched) = corrected(scenario, (prepared, stretched), correction);
    let scenario = stretched.as_ref().unwrap_or(scenario);
    let Prepared {
        controller,
        blocked,
        goal,
        pre_iterations,
        route,
        ..
    } = prepared;
    let plan_effort = controller.planner().effort();
    let plan_peak_torque = super::limits::plan_peak_torque(
        controller.planner(),
        controller.estimate(),
        scenario.gravity,
    );
    let initial_plan = (0..=scenario.samples)
        .map(|j| controller.planner().state(j).0)
        .collect();
    let last = scenario.samples + scenario.hold_samples;
    let mut run = SampleLoop::new(scenario, controller, blocked.as_ref(), goal, held)?;
    let mut diverged_at = None;
    for j in 0..=last {
        if !run.sample(j, step_times.as_deref_mut())? {
            diverged_at = Some(j as f64 * scenario.dt);
            break;
        }
    }
    let (blocked, goal) = match run.unblocked {
        true => (None, run.goal),
        false => (blocked, goal),
    };
    Ok(judge(Record {
        scenario,
        rows: run.rows,
        blocked,
        goal,
        controller: &run.controller,
        pre_iterations,
        initial_plan,
        plan_effort,
        plan_peak_torque,
        last_pair: run.last_pair,
        filter_infeasible: run.infeasible,
        replans: run.motions.replans,
        route,
        diverged_at,
        stretch,
    }))
}

/// The plan of [`run_planned`] with `correction` served on top
/// ([`Planner::correct_range`]) unless the run is blocked, and the stretched scenario,
/// when there is one, with `scenario`'s `[stress]`.
fn corrected(
    scenario: &Scenario,
    (mut prepared, stretched): (Prepared, Option<Scenario>),
    correction: Option<&[f64]>,
) -> (Prepared, Option<Scenario>) {
    if let (Some(c), None) = (correction, &prepared.blocked) {
        prepared.controller.planner_mut().correct_range(c);
    }
    let stretched = stretched.map(|s| Scenario {
        stress: scenario.stress,
        ..s
    });
    (prepared, stretched)
}

/// The state of a run's sample loop.
struct SampleLoop<'a> {
    /// The scenario run.
    scenario: &'a Scenario,
    /// The true arm (the engine's), for the recorded task-space state.
    truth: Robot,
    /// The controller, its plan learned before motion.
    controller: Controller,
    /// Where the arm aims to be at rest, in m.
    goal: Point2<f64>,
    /// The true geometry (moving obstacles placed where they are), for the recorded
    /// clearance.
    geometry: ArmClearance,
    /// The engine.
    engine: Engine,
    /// The sensor noise and torque disturbance.
    stress: Stress,
    /// The motions followed and the one being planned.
    motions: Motions,
    /// The moving obstacles, when any.
    scene: Option<MovingScene>,
    /// The obstacles' true state at the sample.
    states: Vec<ObstacleState>,
    /// The obstacles' true state at the step's end.
    next: Vec<ObstacleState>,
    /// The rows recorded so far.
    rows: Vec<Row>,
    /// The (link, obstacle) pair of the safety filter's last intervention.
    last_pair: Option<(usize, usize)>,
    /// Samples where no command met every barrier constraint (count).
    infeasible: usize,
    /// A block to re-judge as the obstacles are observed ([`rejudged`]): the obstacles
    /// as measured at `t = 0`, movable.
    rejudge: Option<ArmClearance>,
    /// Set once a re-judged block cleared and the rest of the motion was re-planned to
    /// the target: the run is judged from what happened, not as blocked.
    unblocked: bool,
}

/// How often a block is re-judged as the obstacles are observed, in s.
pub const REJUDGE_EVERY_S: f64 = 0.01;

/// The shortest rest of the motion, and the least time to a via point's window, for
/// which a block re-judged clear is re-planned, in s.
pub const REJUDGE_LEAD_S: f64 = 0.1;

/// The obstacles at `t = 0` when `blocked` is a `target in obstacle` or `via in
/// obstacle` block of a moving scene, judged from a prediction: the block is re-judged
/// as the obstacles are observed ([`SampleLoop::restore_targets`]).
fn rejudged(
    scenario: &Scenario,
    blocked: Option<&Blocked>,
    geometry: &ArmClearance,
) -> Option<ArmClearance> {
    let reason = &blocked?.reason;
    let prediction = matches!(
        reason,
        BlockReason::TargetInObstacle | BlockReason::ViaInObstacle { .. }
    );
    (prediction && scenario.has_moving_obstacles()).then(|| geometry.clone())
}

impl<'a> SampleLoop<'a> {
    /// The loop of `scenario` for `controller` (its plan learned), `blocked` and `goal`
    /// as set-up decided, the first motion's hold at `held` when given
    /// ([`run_corrected`]): the true arm and geometry, the engine, the obstacles at
    /// `t = 0`.
    fn new(
        scenario: &'a Scenario,
        controller: Controller,
        blocked: Option<&Blocked>,
        goal: Point2<f64>,
        held: Option<Point2<f64>>,
    ) -> Result<Self, EpisodeError> {
        let truth: Robot = scenario.robot;
        let geometry = scenario.clearance_at(&truth, 0.0)?;
        let last = scenario.samples + scenario.hold_samples;
        let states = scenario.obstacle_states(0.0);
        Ok(Self {
            scenario,
            truth,
            controller,
            goal,
            rejudge: rejudged(scenario, blocked, &geometry),
            geometry,
            engine: engine_for(scenario)?,
            stress: Stress::new(scenario.stress),
            motions: Motions {
                offset: 0,
                replans: 0,
                pending: None,
                last,
                held,
            },
            scene: scenario.moving_scene(),
            next: states.clone(),
            states,
            rows: Vec::with_capacity(last + 1),
            last_pair: None,
            infeasible: 0,
            unblocked: false,
        })
    }

    /// Sample `j`: measure the engine state (with the sensor noise), ask for the
    /// command, record its row, and step the engine with the disturbed torque; the
    /// controller work's wall-clock time, in s, pushed into `times` when given. Returns
    /// false, and steps nothing, when the state broke down: a joint angle or speed not
    /// finite (no row is recorded), or a torque not finite (the row records zero torque,
    /// nothing was applied); the run stops there ([`Outcome::Diverged`](super::Outcome)).
    fn sample(&mut self, j: usize, times: Option<&mut Vec<f64>>) -> Result<bool, EpisodeError> {
        let scenario = self.scenario;
        let t = j as f64 * scenario.dt;
        let timing = times.is_some();
        let mut started = self.observe_obstacles(t, timing);
        let (q, qd) = (self.engine.q(), self.engine.qd());
        if !finite(&q) || !finite(&qd) {
            return Ok(false);
        }
        let (qm, qdm) = self.stress.measure(&q, &qd);
        self.restore_targets(j, (&qm, &qdm))?;
        if started.is_none() {
            started = timing.then(Instant::now);
        }
        let cmd =
            self.motions
                .command(scenario, &mut self.controller, &self.goal, j, (&qm, &qdm))?;
        if let (Some(times), Some(started)) = (times, started) {
            times.push(started.elapsed().as_secs_f64());
        }
        let tau = self.stress.disturb(&cmd.torque);
        let broke = !finite(&tau);
        let tau = if broke { Vector2::zeros() } else { tau };
        if cmd.filter.active {
            self.last_pair = cmd.filter.pair.or(self.last_pair);
            self.infeasible += usize::from(cmd.filter.infeasible);
        }
        self.rows.push(Row {
            t,
            q,
            qd,
            tau,
            tau_applied: tau,
            x: self.truth.tip(&q),
            v: self.truth.jacobian(&q) * qd,
            x_plan: cmd.planned_position,
            v_plan: cmd.planned_velocity,
            a_cmd: cmd.acceleration,
            clearance: self.geometry.min_distance(&q),
            contact: false,
            penetration: 0.0,
            filter_active: cmd.filter.active,
            filter_dnu: cmd.filter.change,
        });
        if broke {
            return Ok(false);
        }
        // Rapier's narrow phase runs at the start of a step on the poses it starts from,
        // so the contact state of row j is known after the step that leaves it. The step
        // after the last row only serves that check.
        self.engine.step(&tau);
        self.rows[j].tau_applied = self.engine.last_applied_torque();
        self.rows[j].contact = self.engine.in_contact();
        self.rows[j].penetration = self.engine.deepest_penetration();
        Ok(true)
    }

    /// Every [`REJUDGE_EVERY_S`] of the first motion, while at least [`REJUDGE_LEAD_S`]
    /// of it is left: re-judges a block from the prediction of the latest measurement
    /// ([`block_cleared`]); once it clears, the rest of the motion is re-planned from
    /// the measured state `(q, q̇)` through the via points to the target
    /// ([`rest_of_motion_planner`], converged before it starts), the goal is the target
    /// again, and the block is not re-judged any more. The plan's targets are restored
    /// as the obstacle is observed (issue 18).
    fn restore_targets(
        &mut self,
        j: usize,
        (qm, qdm): (&Vector2<f64>, &Vector2<f64>),
    ) -> Result<(), EpisodeError> {
        let scenario = self.scenario;
        let every = ((REJUDGE_EVERY_S / scenario.dt).round() as usize).max(1);
        let lead = (REJUDGE_LEAD_S / scenario.dt).round() as usize;
        let (Some(geometry), Some(scene)) =
            (&self.rejudge, self.controller.planner().cost().scene())
        else {
            return Ok(());
        };
        if j % every != 0 || self.motions.offset != 0 || j + lead > scenario.samples {
            return Ok(());
        }
        if !block_cleared(scenario, scene, geometry, j + lead) {
            return Ok(());
        }
        let Some(mut planner) = rest_of_motion_planner(scenario, (*qm, *qdm), j)? else {
            return Ok(());
        };
        let t = j as f64 * scenario.dt;
        planner.observe_obstacles(t, t, &self.states);
        let settings = &scenario.controller;
        planner.converge(
            settings.pre_iterations_max.max(REPLAN_ITERATIONS_MAX),
            settings.convergence,
        );
        self.controller.replan(planner);
        self.motions.offset = j;
        self.motions.replans += 1;
        self.goal = scenario.target;
        self.rejudge = None;
        self.unblocked = true;
        Ok(())
    }

    /// The obstacles' true state at `t` (s), when some move: measured (exactly) by the
    /// controller, placed in the true geometry, and driven in the engine to where they
    /// are at the step's end. Returns when the controller work started, when `timing`.
    fn observe_obstacles(&mut self, t: f64, timing: bool) -> Option<Instant> {
        let scene = self.scene.as_ref()?;
        let dt = self.scenario.dt;
        scene.truth(t, &mut self.states);
        scene.truth(t + dt, &mut self.next);
        for &k in scene.dynamic() {
            let s = &self.states[k];
            self.geometry.place(k, s.center, s.present);
            self.engine
                .drive_obstacle(k, &self.next[k].center, s.present);
        }
        let started = timing.then(Instant::now);
        let offset = self.motions.offset as f64 * dt;
        self.controller.observe(t, offset, &self.states);
        if let Some((planner, _)) = &mut self.motions.pending {
            planner.observe_obstacles(t, t, &self.states);
        }
        started
    }
}

/// True when every component of `v` is finite.
fn finite(v: &Vector2<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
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
    /// Where the first motion's hold holds the arm, when learning across trials set it.
    held: Option<Point2<f64>>,
}

impl Motions {
    /// The command at sample `j` for the measured joint state `(q, q̇)`: the current
    /// motion's, or, in a long hold, the hold's while a new motion is planned (see
    /// [`crate::run`]).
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
        let motion_end = self.offset + controller.planner().model().samples();
        if self.pending.is_none() && j == motion_end && self.last - j >= 2 * n {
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
            None => match self.held {
                Some(h) if self.replans == 0 && j >= n => controller.hold(&h, qm, qdm),
                _ => controller.step(j - self.offset, qm, qdm),
            },
        })
    }
}
