//! Judging a run: one [`Record`] of what the loop saw in, one complete [`Episode`] out
//! (the outcome, the stop reason, the via points' errors and the run's figures).

use super::blocked::{target_occupied, via_occupied};
use super::outcome::{
    BlockReason, Blocked, Episode, Outcome, RouteUse, Row, Stopped, ViaResult, EVASION_GAP_S,
    VIA_VELOCITY_TOLERANCE_MPS,
};
use crate::control::controller::Controller;
use crate::plan::planner::Planner;
use crate::scenario::{Scenario, Via};
use nalgebra::{Point2, Vector2};

/// What the sample loop recorded and set-up decided: everything [`judge`] needs.
pub(super) struct Record<'a> {
    /// The scenario run.
    pub scenario: &'a Scenario,
    /// One row per control sample.
    pub rows: Vec<Row>,
    /// Set when the run is blocked.
    pub blocked: Option<Blocked>,
    /// Where the arm aimed to be at rest, in m.
    pub goal: Point2<f64>,
    /// The controller at the end of the run (the last plan followed).
    pub controller: &'a Controller,
    /// Learning iterations before motion (count).
    pub pre_iterations: usize,
    /// The plan as it stood when motion started, in m.
    pub initial_plan: Vec<Point2<f64>>,
    /// Effort of the plan when motion started, in m²/s³.
    pub plan_effort: f64,
    /// Per joint, the largest |Γ| along the plan when motion started, in N·m.
    pub plan_peak_torque: [f64; 2],
    /// The (link, obstacle) pair of the safety filter's last intervention.
    pub last_pair: Option<(usize, usize)>,
    /// Samples where no command met every barrier constraint (count).
    pub filter_infeasible: usize,
    /// New motions the hold gave, and a re-planned rest of the motion (count).
    pub replans: usize,
    /// What the global route did.
    pub route: RouteUse,
    /// When the state broke down, in s (the loop stopped there).
    pub diverged_at: Option<f64>,
    /// What the stretch to the least duration did.
    pub stretch: super::duration::StretchUse,
}

/// Judges a run: its outcome and the figures of its [`Episode`], complete.
pub(super) fn judge(record: Record) -> Episode {
    let Record {
        scenario,
        rows,
        blocked,
        goal,
        controller,
        pre_iterations,
        initial_plan,
        plan_effort,
        plan_peak_torque,
        last_pair,
        filter_infeasible,
        replans,
        route,
        diverged_at,
        stretch,
    } = record;
    let last = rows[rows.len() - 1];
    let end = End {
        error: (last.x - scenario.target).norm(),
        goal_error: (last.x - goal).norm(),
        speed: last.v.norm(),
    };
    let vias = via_results(scenario, &rows);
    let (outcome, stopped) = match diverged_at {
        Some(_) => (Outcome::Diverged, None),
        None => {
            let confirmed = blocked.as_ref().filter(|b| confirmed(scenario, b));
            outcome_of(scenario, &rows, confirmed, &end, &vias, last_pair)
        }
    };
    let planner = controller.planner();
    Episode {
        outcome,
        final_error: end.error,
        goal_error: end.goal_error,
        final_speed: end.speed,
        min_clearance: rows
            .iter()
            .map(|r| r.clearance)
            .fold(f64::INFINITY, f64::min),
        contact_steps: rows.iter().filter(|r| r.contact).count(),
        max_penetration: rows.iter().map(|r| r.penetration).fold(0.0, f64::max),
        filter_interventions: rows.iter().filter(|r| r.filter_active).count(),
        filter_peak_dnu: rows.iter().map(|r| r.filter_dnu).fold(0.0, f64::max),
        filter_infeasible,
        peak_torque: rows.iter().map(|r| r.tau.amax()).fold(0.0, f64::max),
        peak_tracking_error: rows
            .iter()
            .map(|r| (r.x - r.x_plan).norm())
            .fold(0.0, f64::max),
        pre_iterations,
        iterations: controller.iterations(),
        step_size: planner.step_size(),
        plan_min_clearance: planned_min_clearance(planner),
        initial_plan,
        plan_effort,
        replans,
        evasions: evasions(scenario, &rows),
        vias,
        route,
        limit_steps: super::limits::limit_steps(scenario, &rows),
        plan_peak_torque,
        stretch,
        scenario: scenario.clone(),
        rows,
        blocked,
        stopped,
        goal,
        diverged_at,
    }
}

/// A blocked run is at rest short of its target: its end-effector speed at the last
/// sample, or on average over the last 100 ms, at most this, in m/s (1 cm/s). A
/// blocked run still moving faster ends `missed`.
pub const BLOCKED_REST_SPEED_MPS: f64 = 0.01;

/// The end-effector's mean speed over the last 100 ms of `rows` (the distance it
/// moved over them, by their time), in m/s.
fn mean_end_speed(scenario: &Scenario, rows: &[Row]) -> f64 {
    let recent = ((0.1 / scenario.dt).round() as usize).max(1);
    let window = rows.len().min(recent + 1);
    let (first, last) = (rows[rows.len() - window], rows[rows.len() - 1]);
    let span = (window - 1).max(1) as f64 * scenario.dt;
    (last.x - first.x).norm() / span
}

/// The speed a run ended at, as `blocked` judges it: the smaller of the last row's
/// end-effector speed and `mean_end_speed`, in m/s. A blocked run ends at most
/// [`BLOCKED_REST_SPEED_MPS`].
pub fn end_speed(scenario: &Scenario, rows: &[Row]) -> f64 {
    rows[rows.len() - 1]
        .v
        .norm()
        .min(mean_end_speed(scenario, rows))
}

/// Where a run ended, against its target and its goal.
struct End {
    /// Distance from the final position to the target, in m.
    error: f64,
    /// Distance from the final position to the goal, in m.
    goal_error: f64,
    /// Final end-effector speed, in m/s.
    speed: f64,
}

/// The outcome of a run from its rows, and why the filter stopped the arm when it did
/// (see [`crate::run`]).
fn outcome_of(
    scenario: &Scenario,
    rows: &[Row],
    blocked: Option<&Blocked>,
    end: &End,
    vias: &[ViaResult],
    last_pair: Option<(usize, usize)>,
) -> (Outcome, Option<Stopped>) {
    let last = rows[rows.len() - 1];
    let goal_error = end.goal_error;
    let at_rest = end.speed <= scenario.speed_tolerance;
    let reached = end.error <= scenario.position_tolerance && at_rest && vias.iter().all(|v| v.met);
    // Held: the filter changed the command within the last 100 ms of the run.
    let recent = ((0.1 / scenario.dt).round() as usize).max(1);
    let held = rows.iter().rev().take(recent).any(|r| r.filter_active);
    // Stopped where it is: its mean speed over those 100 ms within the speed tolerance.
    // (An arm the barrier holds jitters with the sensor noise, which `k₀` turns into
    // command noise; it goes nowhere, though its speed at the last sample may exceed
    // the tolerance.)
    let mean_speed = mean_end_speed(scenario, rows);
    let stays = at_rest || mean_speed <= scenario.speed_tolerance;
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
    // Blocked is at rest short of the target: an arm still moving is not.
    let resting = end.speed.min(mean_speed) <= BLOCKED_REST_SPEED_MPS;
    let outcome = if blocked.is_some() && resting {
        Outcome::Blocked
    } else if reached {
        Outcome::Reached
    } else if stopped.is_some() {
        Outcome::Stopped
    } else {
        Outcome::Missed
    };
    (outcome, stopped)
}

/// A block is kept as the outcome when what happened bears it out: a `target in
/// obstacle` judged from the prediction needs the target truly occupied over
/// `[T, T + hold]` ([`target_occupied`]), a `via in obstacle` its via point truly
/// occupied in its window ([`via_occupied`]); the other reasons stand as judged.
fn confirmed(scenario: &Scenario, blocked: &Blocked) -> bool {
    match blocked.reason {
        BlockReason::TargetInObstacle => target_occupied(scenario),
        BlockReason::ViaInObstacle { via } => via_occupied(scenario, via),
        _ => true,
    }
}

/// The evasions in the hold: bursts of rows after `T` in which the filter changed the
/// command, a burst ending after [`EVASION_GAP_S`] without.
fn evasions(scenario: &Scenario, rows: &[Row]) -> usize {
    let gap = (EVASION_GAP_S / scenario.dt).round() as usize;
    let mut count = 0;
    let mut quiet = usize::MAX;
    for r in rows
        .iter()
        .filter(|r| r.t > scenario.duration + 0.5 * scenario.dt)
    {
        if r.filter_active {
            count += usize::from(quiet > gap);
            quiet = 0;
        } else {
            quiet = quiet.saturating_add(1);
        }
    }
    count
}

/// Smallest whole-arm clearance of the last plan followed (the hold's new motion when
/// there was one), over its planned joint states, in m.
fn planned_min_clearance(planner: &Planner) -> f64 {
    let clearance = planner.cost().clearance();
    (0..=planner.model().samples())
        .map(|j| planner.cost().planned_q(j))
        .map(|q| clearance.min_distance(&q))
        .fold(f64::INFINITY, f64::min)
}

/// Each via point's errors at its time (the row of its sample).
fn via_results(scenario: &Scenario, rows: &[Row]) -> Vec<ViaResult> {
    via_results_at(
        &scenario.vias,
        (scenario.dt, scenario.position_tolerance),
        rows.len(),
        |j| (rows[j].x, rows[j].v),
    )
}

/// Each of `vias`' errors at its time, for samples of `dt` (s) and the position
/// tolerance `tolerance` (m): `state(j)` is the end effector's position (m) and
/// velocity (m/s) at row `j` of `rows` rows (the last row for a via past them).
pub(super) fn via_results_at(
    vias: &[Via],
    (dt, tolerance): (f64, f64),
    rows: usize,
    state: impl Fn(usize) -> (Point2<f64>, Vector2<f64>),
) -> Vec<ViaResult> {
    vias.iter()
        .map(|v| {
            let j = ((v.time / dt).round() as usize).min(rows.saturating_sub(1));
            let (x, xd) = state(j);
            let (position_error, velocity_error) =
                ((x - v.position).norm(), (xd - v.velocity).norm());
            ViaResult {
                time: v.time,
                position: v.position,
                position_error,
                velocity_error,
                met: position_error <= tolerance && velocity_error <= VIA_VELOCITY_TOLERANCE_MPS,
            }
        })
        .collect()
}
