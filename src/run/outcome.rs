//! What a run gives: its [`Episode`] (the rows, the outcome and the figures judged from
//! them), the outcome types, and why a run could not be set up ([`EpisodeError`]).

use crate::geometry::clearance::GeometryError;
use crate::model::task::TaskError;
use crate::plan::planner::PlanError;
use crate::scenario::Scenario;
use crate::sim::engine::EngineError;
use nalgebra::{Point2, Vector2};

/// Filter bursts in the hold closer than this, in s, are one evasion
/// ([`Episode::evasions`]).
pub const EVASION_GAP_S: f64 = 0.05;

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
    /// The state broke down: a joint angle, speed or torque was not finite, and the run
    /// stopped there (its last row is the last finite state; exit status 1).
    Diverged,
}

impl Outcome {
    /// The word used in the console table and `summary.json`.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Blocked => "blocked",
            Outcome::Stopped => "stopped",
            Outcome::Missed => "missed",
            Outcome::Diverged => "diverged",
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
    /// Torque commanded for the step that starts here (the controller's, with the
    /// scenario's torque disturbance), in N·m.
    pub tau: Vector2<f64>,
    /// Torque the motors applied over that step: [`Row::tau`] saturated at the torque
    /// limits (equal to it without limits), in N·m.
    pub tau_applied: Vector2<f64>,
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
        /// Per joint, its stops close the way too (`joint_limits_rad`).
        joint_limits: [bool; 2],
    },
    /// Under gravity, holding the arm at rest at the target needs more torque of a
    /// joint than its limit: every horizon is infeasible; or (`in_plan`) no plan the
    /// planner found keeps the limit (the effort plan infeasible, and its fallback,
    /// the clear plan, above the limit: [`crate::run::prepare`]).
    TorqueLimit {
        /// The joint (0 at the base).
        joint: usize,
        /// The joint's holding torque `g_i(q_T)` (eq. 1), or (`in_plan`) the fallback
        /// plan's largest `|Γ_i|`, in N·m.
        holding: f64,
        /// Its torque limit, in N·m.
        limit: f64,
        /// The plan broke the limit (not the holding torque).
        in_plan: bool,
    },
    /// The target's inverse kinematics (on the start's elbow branch) puts a joint
    /// outside its stops, or (`in_plan`) the fallback plan does.
    JointLimit {
        /// The joint (0 at the base).
        joint: usize,
        /// The joint's angle at the target, or the plan's farthest outside, in rad.
        angle: f64,
        /// Its stops `[lo, hi]`, in rad.
        limits: [f64; 2],
        /// The plan broke the stops (not the target's pose).
        in_plan: bool,
    },
    /// The fallback plan turns a joint faster than its speed limit, or faster than
    /// the regime's tracking bound ([`crate::run::TRACKING_SPEED_MAX`]: the plan's
    /// tracking is hopeless, and it is not run).
    SpeedLimit {
        /// The joint (0 at the base).
        joint: usize,
        /// The plan's largest `|q̇_i|`, in rad/s.
        speed: f64,
        /// The bound it breaks, in rad/s.
        limit: f64,
    },
}

impl BlockReason {
    /// The words used in `summary.json`: `target in obstacle`, `via in obstacle`,
    /// `no route`, `torque limit`, `joint limit` or `speed limit`.
    pub fn name(&self) -> &'static str {
        match self {
            BlockReason::TargetInObstacle => "target in obstacle",
            BlockReason::ViaInObstacle { .. } => "via in obstacle",
            BlockReason::NoRoute { .. } => "no route",
            BlockReason::TorqueLimit { .. } => "torque limit",
            BlockReason::JointLimit { .. } => "joint limit",
            BlockReason::SpeedLimit { .. } => "speed limit",
        }
    }

    /// The joint (0 at the base) of a limit block; `None` for the others.
    pub fn joint(&self) -> Option<usize> {
        match self {
            BlockReason::TorqueLimit { joint, .. }
            | BlockReason::JointLimit { joint, .. }
            | BlockReason::SpeedLimit { joint, .. } => Some(*joint),
            _ => None,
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
                joint_limits,
            } => format!(
                "no route at the {:.0} mm margin {}: obstacle(s) {list}{}{} close the way; \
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
                },
                stops_text(joint_limits)
            ),
            reason => describe_limit(reason),
        }
    }
}

/// The words a no-route block adds for the joints whose stops close the way
/// (` and the stops of joint 1`, …; empty for none).
fn stops_text(joint_limits: &[bool; 2]) -> String {
    let joints: Vec<String> = (0..2)
        .filter(|&k| joint_limits[k])
        .map(|k| (k + 1).to_string())
        .collect();
    match joints.len() {
        0 => String::new(),
        1 => format!(" and the stops of joint {}", joints[0]),
        _ => format!(" and the stops of joints {}", joints.join(" and ")),
    }
}

/// [`Blocked::describe`] of a limit block.
fn describe_limit(reason: &BlockReason) -> String {
    match reason {
        BlockReason::TorqueLimit {
            joint,
            holding,
            limit,
            in_plan: true,
        } => format!(
            "torque limit of joint {}: no plan found keeps its {limit} N·m limit (the \
             fallback plan needs {:.3} N·m); held at rest at the start",
            joint + 1,
            holding.abs()
        ),
        BlockReason::TorqueLimit {
            joint,
            holding,
            limit,
            ..
        } => format!(
            "torque limit of joint {}: holding the arm at rest at the target needs \
             {:.3} N·m, above its {limit} N·m limit, so no horizon is feasible; held \
             at rest at the start",
            joint + 1,
            holding.abs()
        ),
        BlockReason::JointLimit {
            joint,
            angle,
            limits: [lo, hi],
            in_plan: true,
        } => format!(
            "joint limit of joint {}: no plan found keeps its stops [{lo}, {hi}] rad (the \
             fallback plan reaches {angle:.4} rad); held at rest at the start",
            joint + 1
        ),
        BlockReason::SpeedLimit {
            joint,
            speed,
            limit,
        } => format!(
            "speed limit of joint {}: no plan found keeps it within {limit} rad/s (the \
             fallback plan needs {speed:.2} rad/s); held at rest at the start",
            joint + 1
        ),
        BlockReason::JointLimit {
            joint,
            angle,
            limits: [lo, hi],
            ..
        } => format!(
            "joint limit of joint {}: the arm at the target needs {angle:.4} rad, \
             outside its stops [{lo}, {hi}] rad; held at rest at the start",
            joint + 1
        ),
        _ => String::new(),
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
    /// New motions: those the hold gave an arm that was short of its goal when a motion
    /// ended, and the rest of the first motion re-planned when a block judged from the
    /// prediction cleared (count).
    pub replans: usize,
    /// Evasions in the hold: bursts of samples after `T` in which the safety filter
    /// changed the command, apart by more than [`EVASION_GAP_S`] (count).
    pub evasions: usize,
    /// Per via point, in time order: the arm's errors at its time.
    pub vias: Vec<ViaResult>,
    /// What the global route did.
    pub route: RouteUse,
    /// The time at which the state broke down (s), when it did ([`Outcome::Diverged`]).
    pub diverged_at: Option<f64>,
    /// Per link, the rows that met one of its joint's limits.
    pub limit_steps: [super::limits::LimitSteps; 2],
    /// Per joint, the largest |Γ| along the plan when motion started, at its samples
    /// (see [`super::limits::plan_peak_torque`]), in N·m.
    pub plan_peak_torque: [f64; 2],
    /// What the stretch to the least duration did (`stretch = true`;
    /// the run layer's `duration` module).
    pub stretch: super::duration::StretchUse,
}

/// A run that could not be set up: the error of the layer that refused (each already
/// caught by scenario validation, except the engine's).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The engine could not be built.
    #[error("engine: {0}")]
    Engine(#[from] EngineError),
    /// An obstacle has no exact clearance geometry.
    #[error("{0}")]
    Geometry(#[from] GeometryError),
    /// The task (target and via points) has no trajectory redundancy.
    #[error("{0}")]
    Task(#[from] TaskError),
    /// The planner cannot be built for the task.
    #[error("{0}")]
    Plan(#[from] PlanError),
}
