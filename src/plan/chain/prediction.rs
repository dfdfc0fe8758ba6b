//! The predicted internal motion of an n-link arm along an end-effector plan
//! ([`InternalMotion`]): the configurations the n-link controller (the control
//! layer's `chain` module) will give the arm while its end effector follows the plan,
//! which `x` alone no longer fixes when `n > 2`.
//!
//! It is the controller's closed loop rolled out under its own model, with the end
//! effector on the plan: the controller's torque
//! `Γ = Jᵀ(Λ̂ν + μ̂ + p̂) + Nᵀ M̂ (a − d_N q̇)` gives the joints
//! `q̈ = J̄ (ν − J̇q̇) + N (a − d_N q̇ − M̂⁻¹(b̂ + ĝ))` (eqs. 5–8: `J̄ = M̂⁻¹JᵀΛ̂` the
//! dynamically consistent inverse, `N = I − J̄J`, `a` the joint task's pull,
//! [`JointTaskSettings::pull`]: `k_N (q* − q)` for a posture, a spring on each close
//! pair's distance for clearance, zero for none; `μ̂`, `p̂` cancel Coriolis and gravity for the tip only,
//! so their null-space part moves the internal coordinates), and with the tip on the
//! plan `q̇ = J̄ẋ_ff + N q̇` holds at every sample, so, sample by sample (`h` the
//! sample time),
//!
//! ```text
//! q(j+1) = q(j) + h q̇(j)
//! u(j)   = q̇(j) + h (a(q(j)) − d_N q̇(j) − M̂⁻¹(b̂ + ĝ)(q(j), q̇(j)))
//! q̇(j+1) = J̄(q(j+1)) ẋ_ff(j+1) + N(q(j+1)) u(j)        q̇(0) = 0 (at rest)
//! ```
//!
//! the range part of the joint velocity following the plan and its internal part
//! carried over (with the drift `Ṅq̇` of the turning null space), pulled by the task,
//! by the Coriolis and gravity terms the range torque leaves, and damped at `d_N`. An earlier prediction took the internal velocity at its damped
//! equilibrium, `q̇ = J̄ẋ + N a/d_N`: it leaves out the lag `1/d_N` and the drift, and
//! the arm of `fuzz --links 4` ran up to 65 mm closer to the balls than it predicted
//! (8 contacts in 200 scenes); this one is the motion the controller produces.

use super::joint_task::JointTaskSettings;
use super::plan::ChainPlan;
use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointMatrix, JointVector, MAX_LINKS};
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
    /// The controller's gravity, in m/s² along −y.
    pub gravity: f64,
}

impl InternalMotion<'_> {
    /// The joint acceleration whose null-space part the controller leaves the arm,
    /// `a(q) − d_N q̇ − M̂⁻¹(b̂(q, q̇) + ĝ(q))` (rad/s², module doc).
    pub fn acceleration(&self, q: &JointVector, qd: &JointVector) -> JointVector {
        let free = self
            .chain
            .forward_dynamics(q, qd, &JointVector::zeros(), self.gravity);
        self.task.pull(self.chain, self.clearance, q) - self.task.kd * qd + free
    }

    /// Sets the time (s) the clearance task sees the obstacles at, when they move
    /// ([`ChainClearance::set_time`]): sample `j`'s is `j·h`.
    pub fn at_time(&self, t: f64) {
        if let Some(c) = self.clearance {
            c.set_time(t);
        }
    }

    /// The velocity before projection `u = q̇ + h q̈_N` (rad/s) from the velocity `qd`
    /// and the acceleration `acc` ([`InternalMotion::acceleration`]) there.
    pub fn carried(&self, qd: &JointVector, acc: &JointVector) -> JointVector {
        qd + self.sample_time * acc
    }

    /// `q̇ = J̄(q) v + N(q) u` (rad/s) at the pose `q` for the end-effector velocity `v`
    /// (m/s) and the carried velocity `u`, with `J̄` and `N` there; `None` at a
    /// singular pose.
    pub fn velocity(
        &self,
        q: &JointVector,
        v: &Vector2<f64>,
        u: &JointVector,
    ) -> Option<(JointVector, TaskInverse, JointMatrix)> {
        let os = self
            .chain
            .operational_space(q, &JointVector::zeros(), 0.0)?;
        Some((os.inverse * v + os.projector * u, os.inverse, os.projector))
    }

    /// The configurations `q(j)`, `j = 0..=N`, along `plan` from `q0` at rest (module
    /// doc). Stops early, returning what it has, at a singular pose.
    pub fn along(&self, plan: &ChainPlan, q0: &JointVector) -> Vec<JointVector> {
        self.states_along(plan, q0)
            .into_iter()
            .map(|(q, _)| q)
            .collect()
    }

    /// The predicted states `(q(j), q̇(j))` (rad, rad/s), `j = 0..=N`, along `plan` from
    /// `q0` at rest ([`InternalMotion::along`] with the joint velocities).
    pub fn states_along(
        &self,
        plan: &ChainPlan,
        q0: &JointVector,
    ) -> Vec<(JointVector, JointVector)> {
        let n = plan.samples();
        let mut out = Vec::with_capacity(n + 1);
        let (mut q, mut qd) = (*q0, JointVector::zeros());
        out.push((q, qd));
        for j in 0..n {
            self.at_time(j as f64 * self.sample_time);
            let u = self.carried(&qd, &self.acceleration(&q, &qd));
            q += self.sample_time * qd;
            let Some((next, _, _)) = self.velocity(&q, &plan.state(j + 1).1, &u) else {
                break;
            };
            qd = next;
            out.push((q, qd));
        }
        out
    }
}
