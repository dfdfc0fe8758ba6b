//! The torque, joint and speed limits of an n-link run (`robot.links[i]`:
//! `torque_limit_nm`, `joint_limits_rad`, `velocity_limit_radps`) and its `stretch`, as
//! the two-link run has them ([`super::limits`], [`super::duration`]).
//!
//! **The plan's torque.** Along the prediction of the internal motion
//! ([`crate::plan::chain::InternalMotion::states_along`]: `q(j)`, and
//! `q̇(j) = J̄ẋ(j) + N u(j)`), the torque the controller applies with its estimated
//! model and the tip on the plan, `Γ(j) = M̂ q̈ + b̂ + ĝ` with `q̈` in closed form
//! ([`ChainController::planned_torque`], eqs. 1, 5–8), at every sample `j < N`, and at
//! rest at the end (`j = N`, the holding torque). The joint speeds are the
//! prediction's `q̇(j)`, the angles its `q(j)`.
//!
//! **The margins.** A plan keeps its limits when `|Γᵢ| ≤ (1 − m)·limit` and
//! `|q̇ᵢ| ≤ (1 − m)·limit` with `m` = [`CHAIN_LIMIT_MARGIN`] (2.5 %: the prediction's
//! own error and the feedback terms have that room before the motor saturates; the
//! two-link plan, whose torque is exact along its inverse kinematics, keeps 0.25 %). At
//! 1 % a 4-link run stretched to its least duration saturated joint 3 for 18 samples
//! (`fuzz --links 4 --limits --stretch --seed 1` scene 8: the run's `|Γ₃|` 1.9 % above
//! the prediction's, its null-space part following the predicted internal motion only
//! so closely); the 60 stretched or limited runs of `--seed 1` at 3, 4 and 5 links
//! otherwise stayed within 0.8 % of their predicted peak. Every joint faster than
//! [`TRACKING_SPEED_MAX`] breaks the tracking whatever the limits, and every predicted
//! angle keeps `JOINT_MARGIN/2` (5 mrad) inside its stops (the planner aims at
//! `JOINT_MARGIN`, [`crate::plan::chain::ChainPlanner::with_stops`]).
//!
//! **Blocks.** The first limit the plan breaks ([`chain_plan_breach`]: a joint's stops,
//! the holding torque at the end, a speed, a torque, joint 1 first) blocks the run
//! before it moves (it holds its start). A torque or speed breach of the plan
//! ([`Breach::Plan`]) has a least duration: the shortest horizon (to 1 ms,
//! [`super::DURATION_RESOLUTION`]) whose plan keeps every limit with the margin, found
//! by [`super::duration`]'s bracket (`2T, 4T, …` up to [`super::STRETCH_CAP`]`·T`) and
//! bisection over the horizon, each horizon planned afresh (the n-link plan is the
//! least-norm one or the planner's, both deterministic; counted in plans, never timed).
//! A joint-limit or holding-torque block has none (`null`). With `stretch` the run uses
//! that horizon ([`chain_scaled`]: via-point times scaled with it) and reports it as
//! `stretched_to_s`: the plan at the least duration keeps the margin, so the stretched
//! horizon is the least duration itself unless the rollout of its plan on the
//! controller's own model saturates a motor, when it grows until it does not
//! ([`super::chain_tracked`]).

use super::chain::{ChainEpisode, ChainRow};
use super::chain_plan::{planned_controller, ChainPlanKind, ChainPlanning};
use super::duration::{
    breach_of, doubling_tries, resolution_samples, scale_vias, search, Breach, LeastDuration,
    StretchUse,
};
use super::limits::{joint_steps, LimitSteps, TRACKING_SPEED_MAX};
use super::outcome::{BlockReason, EpisodeError, Outcome};
use crate::control::chain::ChainController;
use crate::plan::regime::JOINT_MARGIN;
use crate::scenario::{ChainRun, MAX_SAMPLES};

/// The margin an n-link plan keeps inside its torque and speed limits, as a fraction of
/// the limit (module doc).
pub const CHAIN_LIMIT_MARGIN: f64 = 0.025;

/// The longest horizon the n-link least-duration search tries, as a multiple of `T`
/// (the two-link search's [`super::STRETCH_CAP`] is 16): each try plans afresh, with the
/// n-link planner when obstacles are in the way, and a plan over `16 T` is a long one.
/// A torque limit at 30 % of the plan's peak needs `√(1/0.3) T ≈ 1.8 T` without gravity.
pub const CHAIN_STRETCH_CAP: usize = 4;

/// What an n-link run's limits did (all empty when it sets none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainLimitUse {
    /// The limit the plan breaks: the run is `blocked` and holds its start.
    pub blocked: Option<BlockReason>,
    /// Per joint, the largest `|Γᵢ|` of the plan run (or blocked) at its samples
    /// `j < N`, in N·m (`plan_peak_torque_nm`).
    pub plan_peak_torque: Vec<f64>,
    /// Per joint, the rows that met a limit.
    pub steps: Vec<LimitSteps>,
    /// The least duration searched and the horizon stretched to.
    pub stretch: StretchUse,
}

/// An n-link run ready to go: the scenario (scaled when stretched), its controller and
/// how its plan was found.
pub type ChainPrepared = (ChainRun, ChainController, ChainPlanning);

/// `s` over a horizon of `samples` samples, its via points' times scaled with it and
/// their velocities by the inverse ratio (as [`super::scaled`] does for two links).
pub fn chain_scaled(s: &ChainRun, samples: usize) -> ChainRun {
    let mut out = s.clone();
    out.samples = samples;
    out.duration = scale_vias(&mut out.vias, s.arm.dt, (s.samples, samples));
    out
}

/// Per joint, the figures of a plan's predicted motion that its limits bound.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedLimits {
    /// The largest `|Γᵢ|` over the samples `j < N`, in N·m.
    pub peak_torque: Vec<f64>,
    /// `|Γᵢ|` at rest at the end (`j = N`), in N·m.
    pub holding: Vec<f64>,
    /// The largest `|q̇ᵢ|`, in rad/s.
    pub peak_speed: Vec<f64>,
    /// The sample closest to (or farthest past) a stop: `(excess, angle)` in rad, the
    /// excess `max(lo − q, q − hi)` (negative inside); `(−∞, NaN)` without stops.
    pub stop: Vec<(f64, f64)>,
}

/// The [`PlannedLimits`] of `c`'s plan from the start of `s` (module doc).
pub fn planned_limits(s: &ChainRun, c: &ChainController) -> PlannedLimits {
    let n = s.arm.chain.n();
    let samples = c.plan().samples();
    let mut f = PlannedLimits {
        peak_torque: vec![0.0; n],
        holding: vec![0.0; n],
        peak_speed: vec![0.0; n],
        stop: vec![(f64::NEG_INFINITY, f64::NAN); n],
    };
    let states = c.internal_motion().states_along(c.plan(), &s.arm.start_q);
    for (j, (q, qd)) in states.iter().enumerate() {
        let gamma = c.planned_torque(j, q, qd);
        for i in 0..n {
            f.peak_speed[i] = f.peak_speed[i].max(qd[i].abs());
            if let Some([lo, hi]) = s.arm.joint_limits[i] {
                let excess = (lo - q[i]).max(q[i] - hi);
                if excess > f.stop[i].0 {
                    f.stop[i] = (excess, q[i]);
                }
            }
            let Some(g) = gamma else { continue };
            if j < samples {
                f.peak_torque[i] = f.peak_torque[i].max(g[i].abs());
            } else {
                f.holding[i] = g[i].abs();
            }
        }
    }
    f
}

/// The first limit of `s` that a plan with the figures `f` breaks, with the margins of
/// the module doc, as a block reason (joint 1 first): a predicted angle within
/// `JOINT_MARGIN/2` of a stop, the holding torque at the end, a joint speed, a torque.
pub fn chain_plan_breach(s: &ChainRun, f: &PlannedLimits) -> Option<BlockReason> {
    let a = &s.arm;
    let n = a.chain.n();
    let k = 1.0 - CHAIN_LIMIT_MARGIN;
    let joint = (0..n).find_map(|i| {
        let limits = a.joint_limits[i]?;
        let (excess, angle) = f.stop[i];
        (excess > -0.5 * JOINT_MARGIN).then_some(BlockReason::JointLimit {
            joint: i,
            angle,
            limits,
            in_plan: true,
        })
    });
    let torque = |peaks: &[f64], in_plan: bool| {
        (0..n).find_map(|i| {
            let limit = a.torque_limits[i]?;
            (peaks[i] > k * limit).then_some(BlockReason::TorqueLimit {
                joint: i,
                holding: peaks[i],
                limit,
                in_plan,
            })
        })
    };
    let fast = || {
        (0..n).find_map(|i| {
            let limit =
                a.velocity_limits[i].map_or(TRACKING_SPEED_MAX, |l| l.min(TRACKING_SPEED_MAX));
            let bound = a.velocity_limits[i]
                .map_or(TRACKING_SPEED_MAX, |l| (k * l).min(TRACKING_SPEED_MAX));
            (f.peak_speed[i] > bound).then_some(BlockReason::SpeedLimit {
                joint: i,
                speed: f.peak_speed[i],
                limit,
            })
        })
    };
    joint
        .or_else(|| torque(&f.holding, false))
        .or_else(fast)
        .or_else(|| torque(&f.peak_torque, true))
}

/// True when `c`'s predicted arm keeps `JOINT_MARGIN/2` inside every stop of `s`
/// (always without stops, computing nothing).
pub fn within_stops(s: &ChainRun, c: &ChainController) -> bool {
    if s.arm.joint_limits.iter().all(Option::is_none) {
        return true;
    }
    let f = planned_limits(s, c);
    f.stop
        .iter()
        .all(|(excess, _)| *excess <= -0.5 * JOINT_MARGIN)
}

/// The run of `s` over `samples` samples ([`chain_scaled`]) when its plan is found and
/// keeps every limit with the margins ([`chain_plan_breach`]).
pub fn chain_feasible(s: &ChainRun, samples: usize) -> Result<Option<ChainPrepared>, EpisodeError> {
    let scaled = chain_scaled(s, samples);
    let (c, planning) = planned_controller(&scaled)?;
    if planning.kind == ChainPlanKind::NotFound {
        return Ok(None);
    }
    let kept = chain_plan_breach(&scaled, &planned_limits(&scaled, &c)).is_none();
    Ok(kept.then_some((scaled, c, planning)))
}

/// The least duration of `s`, whose plan over `T` breaks a torque or speed limit: the
/// shortest [`chain_feasible`] horizon, bracketed by doubling up to
/// [`CHAIN_STRETCH_CAP`]`·T` and bisected to 1 ms (module doc), and the run over it.
pub fn chain_least_duration(
    s: &ChainRun,
) -> Result<(LeastDuration, Option<ChainPrepared>), EpisodeError> {
    let n = s.samples;
    let cap = (CHAIN_STRETCH_CAP * n).min(MAX_SAMPLES);
    let step = resolution_samples(s.arm.dt);
    let (mut found, plan) = search(n, doubling_tries(n, cap), (step, false), None, |k, _| {
        chain_feasible(s, k)
    })?;
    found.seconds = plan.as_ref().map(|p| p.0.duration);
    Ok((found, plan))
}

/// The plan an n-link run follows ([`planned_controller`]), judged against the limits
/// of `s` (module doc): the run as planned, blocked by a limit, or (`stretch`) over its
/// least duration. Without limits, the plan as [`planned_controller`] gives it.
pub fn prepare_chain(s: &ChainRun) -> Result<(ChainPrepared, ChainLimitUse), EpisodeError> {
    let (c, planning) = planned_controller(s)?;
    let mut used = ChainLimitUse::default();
    if !s.arm.has_limits() || planning.kind == ChainPlanKind::NotFound {
        return Ok(((s.clone(), c, planning), used));
    }
    let f = planned_limits(s, &c);
    used.plan_peak_torque = f.peak_torque.clone();
    let Some(reason) = chain_plan_breach(s, &f) else {
        return Ok(((s.clone(), c, planning), used));
    };
    if !matches!(breach_of(&reason), Some(Breach::Plan { .. })) {
        used.blocked = Some(reason);
        return Ok(((s.clone(), c, planning), used));
    }
    let (least, plan) = chain_least_duration(s)?;
    used.stretch.least_duration = least.seconds;
    used.stretch.plans = least.plans;
    match plan {
        Some(p) if s.stretch => {
            let (p, plans) = super::chain_tracked::tracked_stretch(s, p)?;
            used.stretch.plans += plans;
            used.stretch.stretched_to = Some(p.0.duration);
            used.plan_peak_torque = planned_limits(&p.0, &p.1).peak_torque;
            Ok((p, used))
        }
        _ => {
            used.blocked = Some(reason);
            Ok(((s.clone(), c, planning), used))
        }
    }
}

/// Completes an n-link episode with what its limits did: `used`, the rows that met a
/// limit per joint, and `blocked` when a limit blocked it (unless it diverged).
pub fn conclude(e: &mut ChainEpisode, used: ChainLimitUse) {
    let a = &e.scenario.arm;
    let steps = (0..a.chain.n())
        .map(|i| {
            let limits = (a.joint_limits[i], a.velocity_limits[i]);
            joint_steps(&e.rows, limits, |r: &ChainRow| {
                [r.q[i], r.qd[i], r.tau[i], r.tau_applied[i]]
            })
        })
        .collect();
    if used.blocked.is_some() && e.outcome != Outcome::Diverged {
        e.outcome = Outcome::Blocked;
    }
    e.limits = ChainLimitUse { steps, ..used };
}
