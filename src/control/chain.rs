//! Operational space control of an n-link chain with both redundancies (Sec. II,
//! eqs. 5–8): the trajectory-redundancy plan's `ν` drives the end effector through the
//! range torque, and a secondary joint task spends the null space of `J`.
//!
//! ```text
//! ν    = ν_T(j) + K_p (x_ff(j) − x) + K_d (ẋ_ff(j) − ẋ)               (eqs. 28–31)
//! Γ    = Jᵀ (Λ̂ ν + μ̂ + p̂) + (I − J̄ J)ᵀ τ                             (eqs. 3, 4, 7)
//! τ    = M̂ (k_N (q* − q) − d_N q̇)        posture  (pull toward q*, damped)
//! τ    = Σ g Λ_d k_N (d_a − d)₊ − M̂ d_N q̇   clearance (a spring on each close pair's distance)
//! τ    = M̂ (−d_N q̇)                      none
//! ```
//!
//! With `J̄ = M⁻¹JᵀΛ`, `M⁻¹ Nᵀ M = N` (`N = I − J̄J`), so the null-space torque gives the
//! joints `q̈ = N (k_N (q* − q) − d_N q̇)`: the posture error and the internal velocity
//! `N q̇ = q̇ − J̄ẋ` are pulled back at the rates `k_N` (1/s²) and `d_N` (1/s) and the
//! tip sees none of it (`J M⁻¹ Nᵀ = 0`). The damping acts in every mode, so the
//! null-space motion never drifts.
//!
//! **Clearance.** The paper's joint obstacle avoidance: every link–obstacle pair closer
//! than the activation distance `d_a` ([`crate::geometry::chain`]) gets a spring of rate
//! `k_N` on its own distance `d`, applied through the dynamically consistent inverse of
//! the distance Jacobian `g = ∂d/∂q = −J_pᵀn` (`Λ_d = (gᵀM̂⁻¹g)⁻¹`, eqs. 5–6 with `d` as
//! the task coordinate; [`JointTaskSettings::clearance_pull`]), so the pair's distance
//! is pushed at no more than `k_N (d_a − d)` and the damping `d_N` keeps it critically
//! damped. Without obstacles ([`ChainController::with_obstacles`] not called) the pull
//! is zero and `clearance` is the damping alone, as `none` is.
//!
//! **Over a sample.** As for the two-link arm, each torque is held over the sample, so
//! it is computed at the predicted mid-sample state `q + h/2 q̇ + h²/8 q̈ₚ`,
//! `q̇ + h/2 q̈ₚ`, with `q̈ₚ = M̂⁻¹(Γ₀ − b̂ − ĝ)` the acceleration of the torque `Γ₀` at the
//! measured state.
//!
//! **The plan** ([`ChainPlan`]) is the least-norm plan of the task (eq. 21,
//! `ν = ν_R*`, `ν_N = 0`) when its predicted arm keeps the margin, else the one the
//! n-link planner ([`crate::plan::chain::ChainPlanner`]) learns on the whole-arm
//! clearance of the arm predicted by this controller's own internal motion
//! ([`ChainController::internal_motion`]); the run layer chooses
//! (its `planned_controller`).
//!
//! The controller allocates nothing per step (fixed-size [`JointVector`]s); the plan is
//! computed once, before motion.

use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointVector, OperationalSpace};
use crate::plan::chain::InternalMotion;
pub use crate::plan::chain::{
    ChainPlan, JointTask, JointTaskSettings, DEFAULT_CLEARANCE_ACTIVATION, DEFAULT_NULL_DAMPING,
    DEFAULT_POSTURE_GAIN,
};
use nalgebra::{Point2, Vector2};

/// What the chain controller commands at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainCommand {
    /// Joint torques `Γ = Γ_R + Γ_N`, in N·m.
    pub torque: JointVector,
    /// The null-space part `Γ_N` (eq. 7), in N·m.
    pub null_torque: JointVector,
    /// Task-space command `ν`, in m/s².
    pub acceleration: Vector2<f64>,
    /// Planned position `x_ff(j)`, in m.
    pub planned_position: Point2<f64>,
    /// Planned velocity `ẋ_ff(j)`, in m/s.
    pub planned_velocity: Vector2<f64>,
}

/// The n-link controller: the plan, the estimated chain, the feedback gains and the
/// joint task.
#[derive(Clone, Debug)]
pub struct ChainController {
    plan: ChainPlan,
    estimate: Chain,
    gravity: f64,
    /// Position gain `K_p` (1/s²) and velocity gain `K_d` (1/s).
    gains: (f64, f64),
    joint_task: JointTaskSettings,
    sample_time: f64,
    /// The obstacles the clearance task avoids, when any.
    clearance: Option<ChainClearance>,
}

impl ChainController {
    /// A controller following `plan` with the estimated chain `estimate` under the
    /// estimated gravity `gravity` (m/s², along −y), feedback gains `(K_p, K_d)` (1/s²,
    /// 1/s), the joint task `joint_task`, torques held over `sample_time` (s).
    pub fn new(
        plan: ChainPlan,
        estimate: Chain,
        gravity: f64,
        gains: (f64, f64),
        joint_task: JointTaskSettings,
        sample_time: f64,
    ) -> Self {
        ChainController {
            plan,
            estimate,
            gravity,
            gains,
            joint_task,
            sample_time,
            clearance: None,
        }
    }

    /// The same controller with the clearance queries `clearance` of the estimated
    /// chain against the scene's obstacles, for the clearance joint task.
    pub fn with_obstacles(mut self, clearance: ChainClearance) -> Self {
        self.clearance = Some(clearance);
        self
    }

    /// The plan followed.
    pub fn plan(&self) -> &ChainPlan {
        &self.plan
    }

    /// The estimated chain.
    pub fn estimate(&self) -> &Chain {
        &self.estimate
    }

    /// The joint task.
    pub fn joint_task(&self) -> &JointTaskSettings {
        &self.joint_task
    }

    /// The command at sample `j` (from `N` on: hold the plan's end by feedback) for the
    /// measured joint state `(q, q̇)`. `None` where operational space control is not
    /// defined (a kinematic singularity of the estimate). Allocates nothing.
    pub fn step(&self, j: usize, q: &JointVector, qd: &JointVector) -> Option<ChainCommand> {
        if let Some(c) = &self.clearance {
            c.set_time(j as f64 * self.sample_time);
        }
        let (x_ff, v_ff) = self.plan.state(j);
        let c = &self.estimate;
        let x = c.tip(q);
        let v = c.jacobian(q) * qd;
        let (kp, kd) = self.gains;
        let nu = self.plan.input(j) + kp * (x_ff - x) + kd * (v_ff - v);
        let (torque, null_torque) = self.torque_over_sample(q, qd, &nu)?;
        Some(ChainCommand {
            torque,
            null_torque,
            acceleration: nu,
            planned_position: x_ff,
            planned_velocity: v_ff,
        })
    }

    /// The torque this controller applies at sample `j` at the state `(q, q̇)` with the
    /// tip on its plan (no feedback, `ν = ν_T(j)`), in N·m: `Γ = M̂ q̈ + b̂ + ĝ` (eq. 1)
    /// with `q̈ = J̄(ν − J̇q̇) + N(a − d_N q̇ − M̂⁻¹(b̂ + ĝ))` (eqs. 5–8), held over the
    /// sample as [`ChainController::step`] holds it. `None` at a singular pose.
    pub fn planned_torque(
        &self,
        j: usize,
        q: &JointVector,
        qd: &JointVector,
    ) -> Option<JointVector> {
        self.torque_over_sample(q, qd, &self.plan.input(j))
            .map(|(tau, _)| tau)
    }

    /// `Γ = Γ_R + Γ_N` (eq. 7) and `Γ_N` of the command `ν` at `(q, q̇)`, both in N·m.
    fn torque_at(
        &self,
        q: &JointVector,
        qd: &JointVector,
        nu: &Vector2<f64>,
    ) -> Option<(JointVector, JointVector, OperationalSpace)> {
        let os = self.estimate.operational_space(q, qd, self.gravity)?;
        let tau = self
            .joint_task
            .torque(&self.estimate, self.clearance.as_ref(), q, qd);
        let null = os.null_space_torque(&tau);
        Some((os.range_torque(nu) + null, null, os))
    }

    /// The torque held over the sample: [`ChainController::torque_at`] at the predicted
    /// mid-sample state (module documentation).
    fn torque_over_sample(
        &self,
        q: &JointVector,
        qd: &JointVector,
        nu: &Vector2<f64>,
    ) -> Option<(JointVector, JointVector)> {
        let h = self.sample_time;
        let (gamma0, _, _) = self.torque_at(q, qd, nu)?;
        let qdd = self.estimate.forward_dynamics(q, qd, &gamma0, self.gravity);
        let q_mid = q + 0.5 * h * qd + 0.125 * h * h * qdd;
        let qd_mid = qd + 0.5 * h * qdd;
        let (gamma, null, _) = self.torque_at(&q_mid, &qd_mid, nu)?;
        Some((gamma, null))
    }

    /// The predicted internal motion along the plan (used to plan and to check the
    /// plan before motion): the configurations `q(j)`, `j = 0..=N`, of the chain
    /// following the plan exactly, `q̇ = J̄ ẋ_ff + N q̇_N` with the joint task's
    /// null-space velocity ([`InternalMotion`]). Stops early, returning what it has, at a
    /// singular pose.
    pub fn predicted_motion(&self, q0: &JointVector) -> Vec<JointVector> {
        self.internal_motion().along(&self.plan, q0)
    }

    /// The model of the internal motion this controller gives ([`InternalMotion`]).
    pub fn internal_motion(&self) -> InternalMotion<'_> {
        InternalMotion {
            chain: &self.estimate,
            task: &self.joint_task,
            clearance: self.clearance.as_ref(),
            sample_time: self.sample_time,
            gravity: self.gravity,
        }
    }
}
