//! One closed-loop run of an n-link scenario ([`ChainRun`], 3 to 6 links): the
//! least-norm end-effector plan (eq. 21), the [`ChainController`] with both
//! redundancies (eqs. 5–8) and the Rapier [`ChainEngine`], sample by sample, then
//! judged as the two-link run is at `T` plus the hold: reached when the end effector is
//! within the position tolerance of the target and slower than the speed tolerance,
//! missed otherwise, diverged when the state broke down (not finite, or a joint faster
//! than [`BREAKDOWN_SPEED_RADPS`]).
//!
//! Each row records the *true* state: the joint angles and rates read from the engine,
//! and the end-effector position from the engine's pose of the last link (its frame
//! origin plus `l_n` along its axis), not from the forward kinematics of `q` (so the
//! two are an independent check of each other).
//!
//! Before motion the run predicts the internal motion along the plan
//! ([`ChainController::predicted_motion`]: `q̇ = J̄ ẋ_ff + N q̇_N`, the joint task's
//! null-space velocity) and reports the smallest singular value of `J` on it (the
//! plan's distance from a kinematic singularity) and its whole-arm clearance
//! ([`predicted_clearance`]). The plan is the least-norm one when that predicted arm
//! clears every obstacle by the margin, else the n-link planner's
//! ([`super::planned_controller`]); a run whose planner found no clear plan is
//! `blocked` ([`super::NO_ROUTE_WITHIN_BUDGET`]) and holds its start.

use super::chain_limits::{conclude, prepare_chain, ChainLimitUse};
use super::chain_moving::{hold_gains, scene_clearance, sized_for_motion, ChainMotion};
use super::chain_plan::{ChainPlanKind, ChainPlanning};
use super::judge::via_results_at;
use super::outcome::{EpisodeError, Outcome, ViaResult};
use crate::control::chain::{ChainController, ChainPlan};
use crate::control::safety::ChainSafetyFilter;
use crate::model::chain::{Chain, JointVector};
use crate::model::lifted::LiftedModel;
use crate::model::task::Task;
use crate::scenario::{task_through, ChainRun};
use crate::sim::engine::ChainEngine;
use nalgebra::{Point2, Vector2};

/// One control sample of an n-link run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainRow {
    /// Time, in s.
    pub t: f64,
    /// Joint angles, in rad (entries past `n` zero).
    pub q: JointVector,
    /// Joint velocities, in rad/s.
    pub qd: JointVector,
    /// Torque applied for the step that starts here (the controller's, as the safety
    /// filter let it through or changed it), in N·m.
    pub tau: JointVector,
    /// What the motors applied of it: [`ChainRow::tau`] saturated at the torque limits
    /// (equal to it without limits), in N·m.
    pub tau_applied: JointVector,
    /// The null-space part `Γ_N` (eq. 7) of the controller's torque, before the filter,
    /// in N·m.
    pub tau_null: JointVector,
    /// End-effector position from the engine's link poses, in m.
    pub x: Point2<f64>,
    /// End-effector velocity `J(q) q̇` of the true chain, in m/s.
    pub v: Vector2<f64>,
    /// Planned position, in m.
    pub x_plan: Point2<f64>,
    /// Planned velocity, in m/s.
    pub v_plan: Vector2<f64>,
    /// Task-space command `ν`, in m/s².
    pub a_cmd: Vector2<f64>,
    /// Exact minimum link–obstacle distance of the engine state, in m (∞ without
    /// obstacles).
    pub clearance: f64,
    /// Rapier's narrow phase held a link–obstacle contact point with distance ≤ 0.
    pub contact: bool,
    /// The safety filter changed the controller's torque at this sample.
    pub filter_active: bool,
    /// `‖Γ − Γ_c‖`, the safety filter's change of the torque, in N·m.
    pub filter_dtau: f64,
}

/// A complete n-link run: the scenario, its rows and what they add up to.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainEpisode {
    /// The scenario run.
    pub scenario: ChainRun,
    /// One row per control sample, `0..=N + hold`.
    pub rows: Vec<ChainRow>,
    /// The outcome at the last row.
    pub outcome: Outcome,
    /// Distance of the end effector from the target at the last row, in m.
    pub final_error: f64,
    /// End-effector speed at the last row, in m/s.
    pub final_speed: f64,
    /// Each via point's result at its time (as for two links: met within the position
    /// tolerance and [`super::VIA_VELOCITY_TOLERANCE_MPS`]; a run that misses one is not
    /// `reached`).
    pub vias: Vec<ViaResult>,
    /// Largest `|x − x_plan|` over the motion (`0..=N`), in m.
    pub max_tracking_error: f64,
    /// `Σ |Γ|² h` over the run, in N²·m²·s.
    pub effort: f64,
    /// Smallest singular value of `J` along the predicted internal motion of the plan,
    /// in m.
    pub plan_min_singular_value: f64,
    /// Smallest singular value of `J` over the run's rows, in m.
    pub min_singular_value: f64,
    /// Samples where operational space control was not defined and the torque fell
    /// back to gravity compensation with joint damping (count).
    pub singular_steps: usize,
    /// Smallest whole-arm clearance along the predicted internal motion of the plan,
    /// in m (∞ without obstacles).
    pub plan_min_clearance: f64,
    /// Smallest whole-arm clearance over the run's rows, in m (∞ without obstacles).
    pub min_clearance: f64,
    /// Rows in contact with an obstacle (count).
    pub contact_steps: usize,
    /// Rows where the safety filter changed the controller's torque (count).
    pub filter_steps: usize,
    /// Rows where no torque met every half-space of the filter and it took the
    /// least-worst one (count).
    pub filter_infeasible_steps: usize,
    /// When the state broke down, the time of the last finite row, in s.
    pub diverged_at: Option<f64>,
    /// How the plan was found; a plan not found makes the run `blocked`
    /// ([`super::NO_ROUTE_WITHIN_BUDGET`]).
    pub planning: ChainPlanning,
    /// What the torque, joint and speed limits did (the run layer's `chain_limits`).
    pub limits: ChainLimitUse,
}

/// The task of an n-link scenario: through its via points, and at its target at rest
/// at `T`.
pub(super) fn chain_task(s: &ChainRun) -> Result<Task, EpisodeError> {
    Ok(task_through(&s.vias, s.arm.dt, s.samples, &s.target)?)
}

/// The controller of an n-link scenario following the least-norm plan from its start
/// to its target at rest at `T`, with its gains, joint task and estimated model.
pub fn chain_controller(s: &ChainRun) -> Result<ChainController, EpisodeError> {
    let x0 = s.start_position();
    let plan = ChainPlan::least_norm(
        LiftedModel::new(s.arm.dt, s.samples, 2),
        &chain_task(s)?,
        [x0.x, x0.y, 0.0, 0.0],
    )?;
    controller_for(s, plan)
}

/// The controller of an n-link scenario following `plan`, with its gains, joint task
/// and estimated model (and its obstacles, for the clearance task).
pub(super) fn controller_for(
    s: &ChainRun,
    plan: ChainPlan,
) -> Result<ChainController, EpisodeError> {
    let estimate = s.estimate();
    let controller = ChainController::new(
        plan,
        estimate,
        s.arm.gravity,
        (s.controller.kp, s.controller.kd),
        s.joint_task,
        s.arm.dt,
    );
    Ok(if s.obstacles.is_empty() {
        controller
    } else {
        controller.with_obstacles(scene_clearance(&estimate, s)?)
    })
}

/// The smallest whole-arm clearance (m, ∞ without obstacles) along the predicted
/// internal motion of `controller`'s plan from the start of `s`, and the obstacle
/// closest to it then: what the plan counts on before motion.
pub fn predicted_clearance(
    s: &ChainRun,
    controller: &ChainController,
) -> Result<(f64, Option<usize>), EpisodeError> {
    if s.obstacles.is_empty() {
        return Ok((f64::INFINITY, None));
    }
    let geometry = scene_clearance(controller.estimate(), s)?;
    let mut best = (f64::INFINITY, None);
    for (j, q) in controller
        .predicted_motion(&s.arm.start_q)
        .iter()
        .enumerate()
    {
        geometry.for_each_pair_within_at(q, j as f64 * s.arm.dt, 1e3, |p| {
            if p.distance < best.0 {
                best = (p.distance, Some(p.obstacle));
            }
        });
    }
    Ok(best)
}

/// The safety filter of an n-link scenario on joint torques
/// ([`ChainSafetyFilter`]): its `[controller] safety_*` settings, the controller's
/// estimated chain and gravity, the scene's obstacles.
pub fn chain_filter(s: &ChainRun) -> Result<ChainSafetyFilter, EpisodeError> {
    Ok(sized_for_motion(
        ChainSafetyFilter::new(
            s.controller.safety,
            &s.estimate(),
            s.arm.gravity,
            s.arm.dt,
            &s.obstacles,
        )?
        .with_torque_limits(&s.arm.torque_limits),
        s,
    ))
}

/// Gains `(k, d)` (1/s², 1/s) of the fallback torque at a singular pose: gravity
/// compensation with damping, `Γ = ĝ(q) − M̂ d q̇` ([`joint_hold`]).
const FALLBACK_GAINS: (f64, f64) = (0.0, 20.0);

/// Gains `(k, d)` (1/s², 1/s; 20 rad/s, critically damped) of the hold of a blocked
/// run: the whole arm held at its start pose `q₀` in joint space ([`joint_hold`]). Holding
/// only the tip, by operational space control on a plan at rest, left the internal
/// motion to the joint task, and the range torque compensates gravity for the tip only:
/// under `joint_task = "none"` the links of blocked runs sagged into the ball they had
/// been kept from (24 of the 35 blocked mode-T runs of `trajred compare --redundancy
/// --count 50 --seed 1`).
const HOLD_GAINS: (f64, f64) = (400.0, 40.0);

/// `Γ = ĝ(q) + M̂(q) (k (q₀ − q) − d q̇)` (N·m) of the estimated chain `e` under gravity
/// `g` (m/s²) for the gains `(k, d)` (1/s², 1/s).
fn joint_hold(
    e: &Chain,
    g: f64,
    (q0, q, qd): (&JointVector, &JointVector, &JointVector),
    (k, d): (f64, f64),
) -> JointVector {
    e.gravity(q, g) + e.mass_matrix(q) * (k * (q0 - q) - d * qd)
}

/// Runs an n-link scenario in the engine, end to end, on the plan
/// [`super::planned_controller`] chooses.
pub fn run_chain(s: &ChainRun) -> Result<ChainEpisode, EpisodeError> {
    let ((s, controller, planning), limits) = prepare_chain(s)?;
    run_planned(&s, controller, planning, limits)
}

/// [`run_chain`] with the controller `controller` (the same scenario with another
/// joint task, say, for comparing the end-effector paths under the same plan), its
/// plan counted as the least-norm one.
pub fn run_chain_with(
    s: &ChainRun,
    controller: ChainController,
) -> Result<ChainEpisode, EpisodeError> {
    run_planned(
        s,
        controller,
        ChainPlanning::LEAST_NORM,
        ChainLimitUse::default(),
    )
}

/// [`run_chain`] with the controller `controller` whose plan was found as `planning`
/// says, and what the limits did (`limits`: blocked by one, the run holds its start).
pub(super) fn run_planned(
    s: &ChainRun,
    controller: ChainController,
    planning: ChainPlanning,
    limits: ChainLimitUse,
) -> Result<ChainEpisode, EpisodeError> {
    let truth = s.arm.chain;
    let mut engine = ChainEngine::new(&truth, &s.arm.start_q, s.arm.dt, s.arm.gravity)?
        .with_substeps(s.engine_substeps)?
        .with_obstacles(&s.obstacles)?
        .with_limits(&s.arm.torque_limits, &s.arm.joint_limits)?;
    let geometry = scene_clearance(&truth, s)?;
    let mut filter = chain_filter(s)?;
    let moving = ChainMotion::new(s, &engine);
    let mut infeasible = 0;
    let predicted = controller.predicted_motion(&s.arm.start_q);
    let plan_min_singular_value = min_singular(&truth, predicted.iter());
    let plan_min_clearance = predicted_clearance(s, &controller)?.0;
    let last = s.samples + s.hold_samples;
    let holding = planning.kind == ChainPlanKind::NotFound || limits.blocked.is_some();
    let mut rows = Vec::with_capacity(last + 1);
    let (mut singular_steps, mut diverged_at) = (0, None);
    for j in 0..=last {
        let t = j as f64 * s.arm.dt;
        if let Some(m) = &moving {
            m.at(s, t, (&mut engine, &mut filter, &geometry));
        }
        let (q, qd) = engine.state();
        if !sound(&q, &qd) {
            diverged_at = rows.last().map(|r: &ChainRow| r.t).or(Some(t));
            break;
        }
        let (cmd, singular) = command(s, &controller, (j, &q, &qd), holding);
        singular_steps += usize::from(singular);
        let (tau_c, tau_null, a_cmd, (x_plan, v_plan)) = cmd;
        let (tau, filtered) = filter.filter(&q, &qd, &tau_c);
        infeasible += usize::from(filtered.infeasible);
        rows.push(ChainRow {
            t,
            q,
            qd,
            tau,
            tau_applied: tau,
            tau_null,
            x: engine_tip(&engine, &truth),
            v: truth.jacobian(&q) * qd,
            x_plan,
            v_plan,
            a_cmd,
            clearance: geometry.min_distance(&q),
            contact: false,
            filter_active: filtered.active,
            filter_dtau: filtered.change,
        });
        if !finite(&tau) {
            diverged_at = Some(t);
            break;
        }
        // The narrow phase runs at the start of a step on the poses it starts from.
        engine.step(&tau);
        if let Some(r) = rows.last_mut() {
            r.contact = engine.in_contact();
            r.tau_applied = engine.last_applied_torque();
        }
    }
    let mut e = judge(
        s,
        rows,
        (plan_min_singular_value, singular_steps, diverged_at),
    );
    e.plan_min_clearance = plan_min_clearance;
    e.filter_infeasible_steps = infeasible;
    e.planning = planning;
    if planning.kind == ChainPlanKind::NotFound && e.outcome != Outcome::Diverged {
        e.outcome = Outcome::Blocked;
    }
    conclude(&mut e, limits);
    Ok(e)
}

/// What sample `j` applies at `(q, q̇)`: the torque, its null-space part, `ν` and the
/// planned state, and whether operational space control was undefined there. A
/// blocked run (`holding`) holds its start pose in joint space; a singular pose falls
/// back to gravity compensation with damping.
#[allow(clippy::type_complexity)]
fn command(
    s: &ChainRun,
    controller: &ChainController,
    (j, q, qd): (usize, &JointVector, &JointVector),
    holding: bool,
) -> (
    (
        JointVector,
        JointVector,
        Vector2<f64>,
        (Point2<f64>, Vector2<f64>),
    ),
    bool,
) {
    if let Some(c) = (!holding).then(|| controller.step(j, q, qd)).flatten() {
        let planned = (c.planned_position, c.planned_velocity);
        return ((c.torque, c.null_torque, c.acceleration, planned), false);
    }
    let gains = if holding {
        hold_gains(s, HOLD_GAINS)
    } else {
        FALLBACK_GAINS
    };
    let tau = joint_hold(
        controller.estimate(),
        s.arm.gravity,
        (&s.arm.start_q, q, qd),
        gains,
    );
    let rest = (
        JointVector::zeros(),
        Vector2::zeros(),
        controller.plan().state(j),
    );
    ((tau, rest.0, rest.1, rest.2), !holding)
}

/// The outcome and the figures of a run's rows.
fn judge(
    s: &ChainRun,
    rows: Vec<ChainRow>,
    (plan_sv, singular_steps, diverged_at): (f64, usize, Option<f64>),
) -> ChainEpisode {
    let truth = &s.arm.chain;
    let last = rows.last();
    let final_error = last.map_or(f64::NAN, |r| (r.x - s.target).norm());
    let final_speed = last.map_or(f64::NAN, |r| r.v.norm());
    let vias = via_results_at(&s.vias, (s.arm.dt, s.position_tolerance), rows.len(), |j| {
        (rows[j].x, rows[j].v)
    });
    let outcome = if diverged_at.is_some() {
        Outcome::Diverged
    } else if final_error <= s.position_tolerance
        && final_speed <= s.speed_tolerance
        && vias.iter().all(|v| v.met)
    {
        Outcome::Reached
    } else {
        Outcome::Missed
    };
    let max_tracking_error = rows
        .iter()
        .take(s.samples + 1)
        .map(|r| (r.x - r.x_plan).norm())
        .fold(0.0, f64::max);
    let effort = rows.iter().map(|r| r.tau.norm_squared()).sum::<f64>() * s.arm.dt;
    let min_singular_value = min_singular(truth, rows.iter().map(|r| &r.q));
    let min_clearance = rows
        .iter()
        .map(|r| r.clearance)
        .fold(f64::INFINITY, f64::min);
    let contact_steps = rows.iter().filter(|r| r.contact).count();
    let filter_steps = rows.iter().filter(|r| r.filter_active).count();
    ChainEpisode {
        scenario: s.clone(),
        rows,
        outcome,
        final_error,
        final_speed,
        vias,
        max_tracking_error,
        effort,
        plan_min_singular_value: plan_sv,
        min_singular_value,
        singular_steps,
        plan_min_clearance: f64::INFINITY,
        min_clearance,
        contact_steps,
        filter_steps,
        filter_infeasible_steps: 0,
        diverged_at,
        planning: ChainPlanning::LEAST_NORM,
        limits: ChainLimitUse::default(),
    }
}

/// The smallest singular value of `chain`'s tip Jacobian over the poses `qs`, in m.
fn min_singular<'a>(chain: &Chain, qs: impl Iterator<Item = &'a JointVector>) -> f64 {
    qs.map(|q| chain.smallest_singular_value(q))
        .fold(f64::INFINITY, f64::min)
}

/// The end-effector position from the engine's pose of the last link, in m.
fn engine_tip(engine: &ChainEngine, chain: &Chain) -> Point2<f64> {
    let frames = engine.link_frames();
    let l = chain.links()[chain.n() - 1].length;
    frames
        .last()
        .map_or(Point2::new(f64::NAN, f64::NAN), |(o, a)| {
            o + l * Vector2::new(a.cos(), a.sin())
        })
}

/// True when every entry of `v` is finite.
fn finite(v: &JointVector) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// A joint faster than this (rad/s, about 160 turns a second) means the n-link state
/// broke down even while its numbers stay finite: at `h` = 1 ms the joint would turn
/// a radian in each of 16 engine substeps, which no step resolves. (Scene 137 of
/// `fuzz --links 4 --seed 3` reached 650 rad/s and then 1e160 rad/s without a NaN, and
/// was judged `missed`.)
pub const BREAKDOWN_SPEED_RADPS: f64 = 1.0e3;

/// True when the state `(q, q̇)` has not broken down: finite, no joint faster than
/// [`BREAKDOWN_SPEED_RADPS`].
fn sound(q: &JointVector, qd: &JointVector) -> bool {
    finite(q) && finite(qd) && qd.amax() <= BREAKDOWN_SPEED_RADPS
}
