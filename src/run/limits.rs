//! The hard limits of a run's arm (`robot.links[i]`: torque, joint and speed limits):
//! the blocks said before moving (a torque limit below the holding torque at the
//! target, a target outside the joint stops), the plan's torque along its samples, and
//! the per-link counts of the rows that met a limit.

use super::outcome::{BlockReason, Blocked, Row};
use crate::model::arm::{ElbowBranch, Robot};
use crate::plan::planner::Planner;
use crate::plan::regime::planned_torque;
use crate::scenario::Scenario;
use nalgebra::Vector2;

/// Per link, the rows of a run that met one of its joint's limits (counts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LimitSteps {
    /// Rows whose commanded torque the motor saturated (applied torque ≠ command).
    pub saturated: usize,
    /// Rows with the joint past one of its stops (`q < lo` or `q > hi`).
    pub joint_limit: usize,
    /// Rows with the joint faster than its speed limit (`|q̇| > limit`).
    pub speed_limit: usize,
}

/// Counts, per link, the rows of `rows` that met a limit of `scenario`.
pub fn limit_steps(scenario: &Scenario, rows: &[Row]) -> [LimitSteps; 2] {
    std::array::from_fn(|i| {
        let limits = (scenario.joint_limits[i], scenario.velocity_limits[i]);
        joint_steps(rows, limits, |r| {
            [r.q[i], r.qd[i], r.tau[i], r.tau_applied[i]]
        })
    })
}

/// The [`LimitSteps`] of one joint over `rows` (two links or n), its stops and speed
/// limit `(stops, speed)` (`None`: none), `pick` giving a row's joint angle (rad), rate
/// (rad/s), commanded and applied torque (N·m).
pub(super) fn joint_steps<R>(
    rows: &[R],
    (stops, speed): (Option<[f64; 2]>, Option<f64>),
    pick: impl Fn(&R) -> [f64; 4],
) -> LimitSteps {
    let count = |f: &dyn Fn([f64; 4]) -> bool| rows.iter().filter(|r| f(pick(r))).count();
    LimitSteps {
        saturated: count(&|[_, _, tau, applied]| applied != tau),
        joint_limit: stops.map_or(0, |[lo, hi]| count(&|[q, ..]| q < lo || q > hi)),
        speed_limit: speed.map_or(0, |l| count(&|[_, qd, ..]| qd.abs() > l)),
    }
}

/// The block a scenario's limits make before moving, if any: the target's inverse
/// kinematics (on the start's elbow branch, the controller's estimated arm) outside a
/// joint's stops (`joint limit`), or, under gravity, the torque that holds the arm at
/// rest there, `g(q_T)` (eq. 1), above a joint's torque limit (`torque limit`): every
/// horizon is then infeasible. The comparison has no margin (`|g_i| > limit`); the
/// margin the plan keeps inside the limits is the planner's. The arm is held at rest
/// at its start instead.
pub fn blocked_limits(scenario: &Scenario) -> Option<Blocked> {
    let estimate = scenario.estimate();
    let branch = ElbowBranch::of(&scenario.start_q);
    let qt = estimate.inverse_kinematics(&scenario.target, branch, scenario.start_q[0])?;
    let joint = (0..2).find_map(|i| {
        let [lo, hi] = scenario.joint_limits[i]?;
        (qt[i] < lo || qt[i] > hi).then_some(BlockReason::JointLimit {
            joint: i,
            angle: qt[i],
            limits: [lo, hi],
            in_plan: false,
        })
    });
    let holding = estimate.gravity(&qt, scenario.gravity);
    let torque = || {
        (0..2).find_map(|i| {
            let limit = scenario.torque_limits[i]?;
            (holding[i].abs() > limit).then_some(BlockReason::TorqueLimit {
                joint: i,
                holding: holding[i],
                limit,
                in_plan: false,
            })
        })
    };
    let reason = joint.or_else(torque)?;
    Some(Blocked {
        reason,
        obstacle: 0,
        obstacles: Vec::new(),
        clearance_at_target: f64::NAN,
        stop: scenario.start_position(),
    })
}

/// A planned joint speed above this (rad/s) makes a plan's tracking hopeless: twice the
/// regime's default bound ([`crate::plan::regime::JOINT_SPEED_MAX`]), beyond what the
/// feedback terms can follow within a sample. Such a plan is not run (a `speed limit`
/// block, [`plan_breach`]), whether or not a speed limit is set.
pub const TRACKING_SPEED_MAX: f64 = 2.0 * crate::plan::regime::JOINT_SPEED_MAX;

/// Calls `f(j, q, q̇, Γ)` at every sample `j = 0..=N` of the plan of `planner`: `q` the
/// inverse kinematics of the planned position on the start's elbow branch (for the
/// controller's estimated model `estimate`), `q̇ = J⁻¹ẋ`, and for `j < N`
/// `Γ = M(q) q̈ + b(q, q̇) + g(q)` (eq. 1) with `q̈ = J⁻¹(ν − J̇q̇)` under `gravity`
/// (m/s²): the torque an operational-space controller computes from the sampled planned
/// state and holds over the sample. A sample out of reach or at a singularity is skipped.
fn for_each_planned(
    planner: &Planner,
    estimate: &Robot,
    gravity: f64,
    mut f: impl FnMut(usize, Vector2<f64>, Vector2<f64>, Option<Vector2<f64>>),
) {
    let q0 = planner.cost().planned_q(0);
    let branch = ElbowBranch::of(&q0);
    let samples = planner.model().samples();
    for j in 0..=samples {
        let (x, v) = planner.state(j);
        let Some(q) = estimate.inverse_kinematics(&x, branch, q0[0]) else {
            continue;
        };
        let Some(j_inv) = estimate.jacobian(&q).try_inverse() else {
            continue;
        };
        let qd: Vector2<f64> = j_inv * v;
        let gamma = (j < samples)
            .then(|| planned_torque(estimate, &q, &qd, &planner.input(j), gravity))
            .flatten()
            .map(|t| t.0);
        f(j, q, qd, gamma);
    }
}

/// Per joint, the largest |Γ| (N·m) along the plan of `planner`, at its samples
/// `j = 0..N−1` (`for_each_planned`).
pub fn plan_peak_torque(planner: &Planner, estimate: &Robot, gravity: f64) -> [f64; 2] {
    let mut peak = [0.0_f64; 2];
    for_each_planned(planner, estimate, gravity, |_, _, _, gamma| {
        if let Some(g) = gamma {
            for i in 0..2 {
                peak[i] = peak[i].max(g[i].abs());
            }
        }
    });
    peak
}

/// The first limit of `scenario` that the plan of `planner` breaks, without margin
/// (the plan keeps its margins inside them; [`crate::plan::regime`]), as a block
/// reason: a joint outside its stops, a joint faster than its speed limit or than
/// [`TRACKING_SPEED_MAX`], a torque above its limit (in that order, joint 1 first).
/// `None` when the plan keeps them all.
pub fn plan_breach(planner: &Planner, scenario: &Scenario) -> Option<BlockReason> {
    let (mut angle, mut speed, mut torque) = ([None; 2], [0.0_f64; 2], [0.0_f64; 2]);
    let mut outside = [0.0_f64; 2];
    for_each_planned(
        planner,
        &scenario.estimate(),
        scenario.gravity,
        |_, q, qd, gamma| {
            for i in 0..2 {
                if let Some([lo, hi]) = scenario.joint_limits[i] {
                    let excess = (lo - q[i]).max(q[i] - hi);
                    if excess > outside[i] {
                        outside[i] = excess;
                        angle[i] = Some(q[i]);
                    }
                }
                speed[i] = speed[i].max(qd[i].abs());
                torque[i] = torque[i].max(gamma.map_or(0.0, |g| g[i].abs()));
            }
        },
    );
    let joint = (0..2).find_map(|i| {
        Some(BlockReason::JointLimit {
            joint: i,
            angle: angle[i]?,
            limits: scenario.joint_limits[i]?,
            in_plan: true,
        })
    });
    let fast = || {
        (0..2).find_map(|i| {
            let limit = scenario.velocity_limits[i]
                .map_or(TRACKING_SPEED_MAX, |l| l.min(TRACKING_SPEED_MAX));
            (speed[i] > limit).then_some(BlockReason::SpeedLimit {
                joint: i,
                speed: speed[i],
                limit,
            })
        })
    };
    let strong = || {
        (0..2).find_map(|i| {
            let limit = scenario.torque_limits[i]?;
            (torque[i] > limit).then_some(BlockReason::TorqueLimit {
                joint: i,
                holding: torque[i],
                limit,
                in_plan: true,
            })
        })
    };
    joint.or_else(fast).or_else(strong)
}
