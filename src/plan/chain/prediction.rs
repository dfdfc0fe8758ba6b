//! The predicted internal motion of an n-link arm along an end-effector plan
//! ([`InternalMotion`]): the configurations the controller ([`crate::control::chain`])
//! will give the arm while its end effector follows the plan, which `x` alone no longer
//! fixes when `n > 2`.
//!
//! ```text
//! q(j+1) = q(j) + h q̇(j),   q̇(j) = J̄ ẋ_ff(j) + N q̇_N(j),   q̇_N = a(q) / d_N
//! ```
//!
//! `J̄ = M̂⁻¹JᵀΛ̂` is the dynamically consistent inverse of the estimated chain and
//! `N = I − J̄J` its null-space projector (eqs. 5–8): the range torque `JᵀΛ̂ν` gives the
//! joints `J̄ν` and so moves them along `J̄ẋ`, and the null-space torque gives
//! `q̈ = N (a − d_N q̇)`, whose damping `d_N` settles the internal velocity at `N a/d_N`,
//! `a` the joint task's pull ([`JointTaskSettings::pull`]: `k_N (q* − q)` for a
//! posture, `−(k_N/d_a) ∇C` for clearance, zero for none). This is the controller's own
//! null-space task run as a kinematic model (the rollout of the controller with its
//! internal velocity at its damped equilibrium), rather than the pseudoinverse's
//! least-norm motion `J⁺ẋ`, which the controller does not produce (its range torque
//! moves the joints along `J̄ẋ`, the least kinetic energy one).

use super::joint_task::JointTaskSettings;
use super::plan::ChainPlan;
use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointVector, MAX_LINKS};
use nalgebra::{SMatrix, Vector2};

/// The dynamically consistent inverse `J̄` of a chain at a pose (m⁻¹ rad, entries past
/// `n` zero).
pub type TaskInverse = SMatrix<f64, MAX_LINKS, 2>;

/// The internal motion model of one controller: its estimated chain, joint task,
/// obstacles and sample time.
#[derive(Clone, Copy, Debug)]
pub struct InternalMotion<'a> {
    /// The controller's estimated chain.
    pub chain: &'a Chain,
    /// The controller's joint task.
    pub task: &'a JointTaskSettings,
    /// The obstacles the clearance task avoids, when any.
    pub clearance: Option<&'a ChainClearance>,
    /// The sample time `h`, in s.
    pub sample_time: f64,
}

impl InternalMotion<'_> {
    /// The predicted joint velocity `q̇ = J̄ v + N q̇_N` (rad/s) at `q` for the
    /// end-effector velocity `v` (m/s), and `J̄` there; `None` at a singular pose.
    pub fn velocity(
        &self,
        q: &JointVector,
        v: &Vector2<f64>,
    ) -> Option<(JointVector, TaskInverse)> {
        let os = self
            .chain
            .operational_space(q, &JointVector::zeros(), 0.0)?;
        let mut qd = os.inverse * v;
        let t = self.task;
        if t.kd > 0.0 {
            qd += os.projector * (t.pull(self.clearance, q) / t.kd);
        }
        Some((qd, os.inverse))
    }

    /// The configurations `q(j)`, `j = 0..=N`, along `plan` from `q0` (module doc).
    /// Stops early, returning what it has, at a singular pose.
    pub fn along(&self, plan: &ChainPlan, q0: &JointVector) -> Vec<JointVector> {
        let n = plan.samples();
        let mut out = Vec::with_capacity(n + 1);
        let mut q = *q0;
        out.push(q);
        for j in 0..n {
            let Some((qd, _)) = self.velocity(&q, &plan.state(j).1) else {
                break;
            };
            q += self.sample_time * qd;
            out.push(q);
        }
        out
    }
}
