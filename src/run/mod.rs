//! One closed-loop run of a scenario: planner, controller and engine, sample by sample.
//!
//! The run layer sits on the scenario (what to run) and the engine (where), and is
//! split along its seams: the outcome types ([`Episode`], [`Outcome`], [`Blocked`], …),
//! set-up (the blocked-target and blocked-via checks, the planner, controller and engine
//! built for a scenario, and [`prepare`] with the global route as its fallback), the
//! sample loop ([`run`], [`run_timed`]), and judging (what the loop recorded in, a
//! complete [`Episode`] out).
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
//!   ([`Controller::hold`](crate::control::controller::Controller::hold)), and the new plan learns at
//!   [`REPLAN_ITERATIONS_PER_SAMPLE`](crate::control::controller::REPLAN_ITERATIONS_PER_SAMPLE) iterations per sample (under a fifth of a 1 ms
//!   sample), its start moved to each new measured state ([`Planner::restart_from`](crate::plan::planner::Planner::restart_from):
//!   the learned null-space input does not depend on the start, eq. 23);
//! - it starts once its plan has converged, after [`REPLAN_ITERATIONS_MAX`](crate::control::controller::REPLAN_ITERATIONS_MAX) iterations,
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
//! says which. With moving obstacles a `target in obstacle` or `via in obstacle` block
//! is judged from the prediction and re-judged every
//! [`REJUDGE_EVERY_S`] as the obstacles are observed:
//! once it clears, the rest of the motion is re-planned through the via points to the
//! target and the run is judged from what happened.
//!
//! **Global route.** A plan still inside half the margin after
//! [`ROUTE_AFTER_ITERATIONS`] learning iterations before motion has the global route
//! searched; the route seeds a second planner, and the better plan is kept
//! ([`prepare`]).
//!
//! **Trials.** [`run_trials`] runs a scene several times, correcting the tracking input
//! after each trial from the errors it measured at the targets ([`trials`], the
//! point-to-point learning of the paper's ref. \[7\]).
//!
//! **Stretch.** A run whose plan breaks a torque or speed limit has its least duration
//! searched by bisection over `T`, and with `stretch` runs over it ([`least_duration`],
//! [`prepare_stretched`]).
//!
//! **Via points.** Each via point's position and velocity errors at its time are
//! reported ([`ViaResult`]); [`Outcome::Reached`] needs every via point met as well as
//! the target.

mod blocked;
mod budget;
mod build;
mod chain;
mod chain_limits;
mod chain_moving;
mod chain_plan;
mod chain_route;
mod chain_tracked;
mod duration;
mod judge;
mod limits;
mod outcome;
mod prepare;
mod sample_loop;
mod tracked;
pub mod trials;
mod warm;

pub use blocked::{blocked_target, blocked_via, target_occupied, via_occupied, VIA_WINDOW_S};
pub use budget::{
    learn_within, Stop, CLEAR_ITERATIONS, ROUTE_AFTER_EVALUATIONS, STALL_DECREASE, STALL_WINDOW,
};
pub use build::{build_controller, engine_for, new_motion_planner, planner_from};
pub use chain::{
    chain_controller, chain_filter, predicted_clearance, run_chain, run_chain_with, ChainEpisode,
    ChainRow, BREAKDOWN_SPEED_RADPS,
};
pub use chain_limits::{
    chain_feasible, chain_least_duration, chain_plan_breach, chain_scaled, planned_limits,
    prepare_chain, ChainLimitUse, ChainPrepared, PlannedLimits, CHAIN_LIMIT_MARGIN,
    CHAIN_STRETCH_CAP,
};
pub use chain_moving::is_moving as chain_is_moving;
pub use chain_plan::{planned_controller, ChainPlanKind, ChainPlanning, NO_ROUTE_WITHIN_BUDGET};
pub use chain_route::{
    chain_waypoints, predicted_tip_drift, routed_search, Routed, MAX_TIP_DRIFT_M,
};
pub use chain_tracked::chain_saturates;
pub use duration::{
    breach, feasible, feasible_from, feasible_with_margin, half_margin, least_duration,
    least_duration_planned, prepare_stretched, scaled, stretch_duration, Breach, LeastDuration,
    StretchUse, DURATION_RESOLUTION, STRETCH_CAP,
};
pub use judge::{end_speed, BLOCKED_REST_SPEED_MPS};
pub use limits::{
    blocked_limits, limit_steps, plan_breach, plan_peak_torque, LimitSteps, TRACKING_SPEED_MAX,
};
pub use outcome::{
    BlockReason, Blocked, Episode, EpisodeError, Outcome, RouteUse, Row, Stopped, ViaResult,
    EVASION_GAP_S, VIA_VELOCITY_TOLERANCE_MPS,
};
pub use prepare::{plan_clearance, prepare, waypoints_for, Prepared, ROUTE_AFTER_ITERATIONS};
pub use sample_loop::{run, run_timed, REJUDGE_EVERY_S, REJUDGE_LEAD_S};
pub use tracked::{saturates, TRACKING_MARGINS};
pub use trials::{run_trials, TrialCampaign, TrialRow, TrialSettings, Trials};
pub use warm::time_scaled_input;
