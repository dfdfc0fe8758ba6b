//! The secondary joint task of an n-link arm ([`JointTask`], [`JointTaskSettings`]):
//! what the null-space torque `Γ_N = (I − J̄J)ᵀ τ` (eq. 7) carries, and the joint
//! acceleration it asks for ([`JointTaskSettings::pull`]). It lives in the plan layer
//! because the plan's predicted internal motion ([`super::InternalMotion`]) follows
//! the same task the n-link controller (the control layer's `chain` module) runs.

use super::stops::{stop_pull, Stops};
use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointVector, MAX_LINKS};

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

/// Default gain `k_N` of the joint task, in 1/s² (10 rad/s): the posture's pull and
/// the clearance task's spring on each close pair's distance.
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
    /// Per joint, its stops `[lo, hi]` in rad (`None`: none, the default): in every
    /// mode the pull adds a spring of rate `k_N` pushing a joint back from within
    /// [`super::STOP_AIM_RAD`] of a stop ([`super::stop_pull`]), so the task never
    /// pushes against them.
    pub stops: Stops,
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
            stops: [None; MAX_LINKS],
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
        chain.mass_matrix(q) * (self.pull(chain, clearance, q) - self.kd * qd)
    }

    /// The task's joint acceleration before damping, in rad/s²: `k_N (q* − q)` for a
    /// posture, the distance springs of [`JointTaskSettings::clearance_pull`] for
    /// clearance (zero without obstacles), zero for none.
    pub fn pull(
        &self,
        chain: &Chain,
        clearance: Option<&ChainClearance>,
        q: &JointVector,
    ) -> JointVector {
        let pull = match (self.task, clearance) {
            (JointTask::Posture, _) => self.kp * (self.posture - q),
            (JointTask::Clearance, Some(c)) if self.activation > 0.0 => {
                self.clearance_pull(chain, c, q)
            }
            _ => JointVector::zeros(),
        };
        if self.stops.iter().all(Option::is_none) {
            return pull;
        }
        pull + stop_pull(&self.stops, q, self.kp)
    }

    /// The clearance task's pull, in rad/s²: for every link–obstacle pair closer than
    /// `d_a`, a spring of rate `k_N` on the pair's own distance, through the dynamically
    /// consistent inverse of its distance Jacobian `g = ∂d/∂q = −J_pᵀn` (eqs. 5–6 with
    /// the distance as the task coordinate):
    ///
    /// ```text
    /// a = Σ k_N (d_a − d)₊ · M⁻¹g / (gᵀM⁻¹g) · ‖g‖² / (‖g‖² + ε²),   ε = 5 cm/rad
    /// ```
    ///
    /// so the task torque `M a = Σ g Λ_d k_N (d_a − d)₊` is the operational-space force
    /// of a spring on `d` (`Λ_d = (gᵀM⁻¹g)⁻¹`). Alone, a pair's distance is pushed at
    /// `d̈ = gᵀ N a ≤ k_N (d_a − d)`, since `N M⁻¹ = M⁻¹ − M⁻¹JᵀΛJM⁻¹ ≼ M⁻¹`: critically
    /// damped by `d_N` at the default gains. The last factor fades out pairs that the
    /// joints can hardly move (a witness point near the base), whose `Λ_d` would grow
    /// without bound. The gradient of the cost `C = Σ ½ (d_a − d)₊²` descended at
    /// `k_N/d_a` (this release's first clearance task) was a spring of rate
    /// `k_N ‖g‖²/d_a`, up to 14,000 1/s² for a 2.6 m arm, against the damping's 20 1/s:
    /// the internal motion rang at 20 Hz, asked kN·m, and drifted 45–50 mm from its
    /// prediction (contacts in `fuzz --links 4` and `5`).
    pub fn clearance_pull(
        &self,
        chain: &Chain,
        c: &ChainClearance,
        q: &JointVector,
    ) -> JointVector {
        let Some(m) = chain.mass_cholesky(q) else {
            return JointVector::zeros();
        };
        let mut a = JointVector::zeros();
        c.for_each_pair_within(q, self.activation, |p| {
            let gap = self.activation - p.distance;
            if gap <= 0.0 {
                return;
            }
            let g = c.gradient(p, q);
            let g2 = g.norm_squared();
            let mg = m.solve(&g);
            let gmg = g.dot(&mg);
            if gmg > 0.0 {
                let fade = g2 / (g2 + FADE_GRADIENT * FADE_GRADIENT);
                a += (self.kp * gap * fade / gmg) * mg;
            }
        });
        a
    }
}

/// The gradient norm `ε` below which the clearance task's springs fade out, in m/rad
/// ([`JointTaskSettings::clearance_pull`]).
const FADE_GRADIENT: f64 = 0.05;
