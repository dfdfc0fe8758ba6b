//! Operational space control of an n-link chain with both redundancies (Sec. II,
//! eqs. 5–8): the trajectory-redundancy plan's `ν` drives the end effector through the
//! range torque, and a secondary joint task spends the null space of `J`.
//!
//! ```text
//! ν    = ν_T(j) + K_p (x_ff(j) − x) + K_d (ẋ_ff(j) − ẋ)               (eqs. 28–31)
//! Γ    = Jᵀ (Λ̂ ν + μ̂ + p̂) + (I − J̄ J)ᵀ τ                             (eqs. 3, 4, 7)
//! τ    = M̂ (k_N (q* − q) − d_N q̇)        posture  (pull toward q*, damped)
//! τ    = M̂ (−(k_N/d_a) ∇C − d_N q̇)        clearance (push away from obstacles, damped)
//! τ    = M̂ (−d_N q̇)                      none
//! ```
//!
//! With `J̄ = M⁻¹JᵀΛ`, `M⁻¹ Nᵀ M = N` (`N = I − J̄J`), so the null-space torque gives the
//! joints `q̈ = N (k_N (q* − q) − d_N q̇)`: the posture error and the internal velocity
//! `N q̇ = q̇ − J̄ẋ` are pulled back at the rates `k_N` (1/s²) and `d_N` (1/s) and the
//! tip sees none of it (`J M⁻¹ Nᵀ = 0`). The damping acts in every mode, so the
//! null-space motion never drifts.
//!
//! **Clearance.** The paper's joint obstacle avoidance takes `τ` as the gradient of the
//! whole-arm clearance cost in joint space: `C = Σ ½ (d_a − d)₊²` over every
//! link–obstacle pair closer than the activation distance `d_a`
//! ([`crate::geometry::chain`]), descended at the rate `k_N/d_a` (so a link touching an
//! obstacle, `d = 0`, is pushed with `k_N` per m/rad of `∂d/∂q`). Without obstacles
//! ([`ChainController::with_obstacles`] not called) the gradient is zero and
//! `clearance` is the damping alone, as `none` is.
//!
//! **Over a sample.** As for the two-link arm, each torque is held over the sample, so
//! it is computed at the predicted mid-sample state `q + h/2 q̇ + h²/8 q̈ₚ`,
//! `q̇ + h/2 q̈ₚ`, with `q̈ₚ = M̂⁻¹(Γ₀ − b̂ − ĝ)` the acceleration of the torque `Γ₀` at the
//! measured state.
//!
//! **The plan.** For `n > 2` the plan is the least-norm plan of the task (eq. 21,
//! `ν = ν_R*`, `ν_N = 0`): with no obstacle its cost and gradient are zero, so the
//! learning iterations (eq. 24) would leave the null-space input at zero, which is the
//! plan the two-link planner's `clear` objective gives a free scene.
//!
//! The controller allocates nothing per step (fixed-size [`JointVector`]s); the plan is
//! computed once, before motion.

use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointVector, OperationalSpace};
use crate::model::lifted::LiftedModel;
use crate::model::redundancy::Decomposition;
use crate::model::task::Task;
use crate::plan::planner::PlanError;
use nalgebra::{Point2, Vector2};

/// The secondary joint task carried by the null-space torque `Γ_N` (eq. 7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointTask {
    /// The gradient of the whole-arm clearance cost in joint space (the paper's joint
    /// obstacle avoidance), plus damping; zero gradient without obstacles.
    Clearance,
    /// A pull toward the posture `q*` (`posture_q_rad`), plus damping.
    Posture,
    /// Damping of the internal motion only.
    None,
}

impl JointTask {
    /// The word in scenario files and outputs.
    pub fn name(&self) -> &'static str {
        match self {
            JointTask::Clearance => "clearance",
            JointTask::Posture => "posture",
            JointTask::None => "none",
        }
    }

    /// The task named `word` (`clearance`, `posture` or `none`).
    pub fn from_name(word: &str) -> Option<Self> {
        match word {
            "clearance" => Some(JointTask::Clearance),
            "posture" => Some(JointTask::Posture),
            "none" => Some(JointTask::None),
            _ => None,
        }
    }
}

/// Default posture gain `k_N` of the joint task, in 1/s² (10 rad/s).
pub const DEFAULT_POSTURE_GAIN: f64 = 100.0;

/// Default damping `d_N` of the internal motion, in 1/s (critical for
/// [`DEFAULT_POSTURE_GAIN`]).
pub const DEFAULT_NULL_DAMPING: f64 = 20.0;

/// Default activation distance `d_a` of the clearance joint task, in m: pairs closer
/// than this are pushed apart.
pub const DEFAULT_CLEARANCE_ACTIVATION: f64 = 0.1;

/// The joint task's settings (`[controller] joint_task`, `posture_q_rad`,
/// `joint_task_kp_per_s2`, `joint_task_kd_per_s`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTaskSettings {
    /// Which task.
    pub task: JointTask,
    /// The posture `q*`, in rad (used by [`JointTask::Posture`]).
    pub posture: JointVector,
    /// Posture gain `k_N`, in 1/s² (default [`DEFAULT_POSTURE_GAIN`]).
    pub kp: f64,
    /// Damping `d_N` of the internal motion, in 1/s, in every mode (default
    /// [`DEFAULT_NULL_DAMPING`]).
    pub kd: f64,
    /// Activation distance `d_a` of [`JointTask::Clearance`], in m (default
    /// [`DEFAULT_CLEARANCE_ACTIVATION`]).
    pub activation: f64,
}

impl JointTaskSettings {
    /// The defaults for a chain starting at `start` (rad): `clearance` (the default when
    /// `n > 2`), the start as posture, the default gains.
    pub fn for_start(start: &JointVector) -> Self {
        JointTaskSettings {
            task: JointTask::Clearance,
            posture: *start,
            kp: DEFAULT_POSTURE_GAIN,
            kd: DEFAULT_NULL_DAMPING,
            activation: DEFAULT_CLEARANCE_ACTIVATION,
        }
    }

    /// The joint torque `τ` (N·m) of the task at `(q, q̇)` under the mass matrix of
    /// `chain`, before its projection into the null space: `M (a − d_N q̇)` with the
    /// task's acceleration `a` ([`JointTaskSettings::pull`]).
    pub fn torque(
        &self,
        chain: &Chain,
        clearance: Option<&ChainClearance>,
        q: &JointVector,
        qd: &JointVector,
    ) -> JointVector {
        chain.mass_matrix(q) * (self.pull(clearance, q) - self.kd * qd)
    }

    /// The task's joint acceleration before damping, in rad/s²: `k_N (q* − q)` for a
    /// posture, `−(k_N/d_a) ∇C` for clearance (zero without obstacles), zero for none.
    pub fn pull(&self, clearance: Option<&ChainClearance>, q: &JointVector) -> JointVector {
        match (self.task, clearance) {
            (JointTask::Posture, _) => self.kp * (self.posture - q),
            (JointTask::Clearance, Some(c)) if self.activation > 0.0 => {
                -(self.kp / self.activation) * c.cost_gradient(q, self.activation).1
            }
            _ => JointVector::zeros(),
        }
    }
}

/// An end-effector plan over `N` samples: the input `ν_T` (m/s²) and the states it
/// gives (eq. 12), kept as the lifted model lays them out.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainPlan {
    z0: [f64; 4],
    nu: Vec<f64>,
    z: Vec<f64>,
}

impl ChainPlan {
    /// The least-norm plan `ν_R*` of `task` (eq. 21) from the start state
    /// `z0 = [x; ẋ]` (m, m/s) on the model `model`. Errors: a task that does not fit
    /// the (planar, two-axis) model, or a singular Gram matrix.
    pub fn least_norm(model: LiftedModel, task: &Task, z0: [f64; 4]) -> Result<Self, PlanError> {
        if model.axes() != 2 || task.axes() != 2 || task.samples() != model.samples() {
            return Err(PlanError::Mismatch);
        }
        let mut d = Decomposition::new(model, task).ok_or(PlanError::Singular)?;
        let nu = d.tracking_input(task, &z0);
        let mut z = vec![0.0; model.output_len()];
        model.forward(&nu, &z0, &mut z);
        Ok(ChainPlan { z0, nu, z })
    }

    /// Number of samples `N`.
    pub fn samples(&self) -> usize {
        self.nu.len() / 2
    }

    /// Feed-forward input `ν_T(j)` (m/s²), zero from `j = N` on.
    pub fn input(&self, j: usize) -> Vector2<f64> {
        if j < self.samples() {
            Vector2::new(self.nu[2 * j], self.nu[2 * j + 1])
        } else {
            Vector2::zeros()
        }
    }

    /// Planned position (m) and velocity (m/s) at sample `j`, held at `z(N)` after it.
    pub fn state(&self, j: usize) -> (Point2<f64>, Vector2<f64>) {
        let j = j.min(self.samples());
        let s: &[f64] = if j == 0 {
            &self.z0
        } else {
            &self.z[(j - 1) * 4..j * 4]
        };
        (Point2::new(s[0], s[1]), Vector2::new(s[2], s[3]))
    }
}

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

    /// The predicted internal motion along the plan (used to check the plan before
    /// motion): the configurations `q(j)`, `j = 0..=N`, of the chain following the plan
    /// exactly, integrated as `q(j+1) = q(j) + h q̇(j)` with
    /// `q̇(j) = J̄ ẋ_ff(j) + N q̇_N(j)` and the joint task's null-space velocity
    /// `q̇_N = a / d_N`, `a` its pull ([`JointTaskSettings::pull`]: the rate at which
    /// the damped pull moves the internal coordinates once the damping dominates),
    /// zero for `none` or without damping.
    /// Stops early, returning what it has, at a singular pose.
    pub fn predicted_motion(&self, q0: &JointVector) -> Vec<JointVector> {
        let n = self.plan.samples();
        let mut out = Vec::with_capacity(n + 1);
        let mut q = *q0;
        out.push(q);
        let zero = JointVector::zeros();
        let t = &self.joint_task;
        for j in 0..n {
            let Some(os) = self.estimate.operational_space(&q, &zero, 0.0) else {
                break;
            };
            let (_, v_ff) = self.plan.state(j);
            let mut qd = os.inverse * v_ff;
            if t.kd > 0.0 {
                qd += os.projector * (t.pull(self.clearance.as_ref(), &q) / t.kd);
            }
            q += self.sample_time * qd;
            out.push(q);
        }
        out
    }
}
