//! The secondary joint task of an n-link arm ([`JointTask`], [`JointTaskSettings`]):
//! what the null-space torque `Γ_N = (I − J̄J)ᵀ τ` (eq. 7) carries, and the joint
//! acceleration it asks for ([`JointTaskSettings::pull`]). It lives in the plan layer
//! because the plan's predicted internal motion ([`super::InternalMotion`]) follows
//! the same task the n-link controller (the control layer's `chain` module) runs.

use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointVector};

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
