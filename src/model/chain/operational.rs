//! The chain's operational space (eqs. 2–4) and the decomposition of the joint torque
//! into a range and a null-space part (eq. 7, Sec. II): for a kinematically redundant
//! chain (`n > 2` joints for the `m = 2` task coordinates)
//!
//! ```text
//! Λ  = (J M⁻¹ Jᵀ)⁻¹                     task-space inertia (eq. 2; the paper's garbled
//!                                       "(J M)⁻¹ Jᵀ" read as in ERRATA)
//! μ  = Λ (J M⁻¹ b − J̇ q̇),  p = Λ J M⁻¹ g   (eq. 2)
//! J̄  = M⁻¹ Jᵀ Λ                         dynamically consistent inverse (after eq. 7)
//! N  = I − J̄ J                          null-space projector (eq. 7)
//! Γ  = Γ_R + Γ_N,  Γ_R = Jᵀ F,  F = Λ ν + μ + p  (eqs. 3, 4),  Γ_N = Nᵀ τ   (eq. 7)
//! ```
//!
//! With `J̄ᵀ = Λ J M⁻¹`, `J M⁻¹ Nᵀ = J M⁻¹ − (J M⁻¹ Jᵀ) Λ J M⁻¹ = 0`: the null-space
//! torque gives the tip no acceleration, whatever `τ` (the secondary task's gradient). For `n = 2`, `J` is
//! square, `N = 0` and `Γ = Γ_R` is the two-link arm's operational space torque.

use super::{Chain, JointMatrix, JointVector, TaskJacobian, MAX_LINKS};
use nalgebra::{Matrix2, SMatrix, Vector2};

/// The operational-space terms of a chain at one state (eqs. 2–4, 7), all of fixed
/// size (inactive joint entries zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperationalSpace {
    /// The tip Jacobian `J(q)`, in m/rad.
    pub jacobian: TaskJacobian,
    /// The task-space inertia `Λ = (J M⁻¹ Jᵀ)⁻¹` (eq. 2), in kg.
    pub lambda: Matrix2<f64>,
    /// The task-space Coriolis and centrifugal force `μ = Λ (J M⁻¹ b − J̇ q̇)` (eq. 2),
    /// in N.
    pub mu: Vector2<f64>,
    /// The task-space gravity force `p = Λ J M⁻¹ g` (eq. 2), in N.
    pub p: Vector2<f64>,
    /// The dynamically consistent inverse `J̄ = M⁻¹ Jᵀ Λ` (after eq. 7), in rad/m.
    pub inverse: SMatrix<f64, MAX_LINKS, 2>,
    /// The null-space projector `N = I − J̄ J` (eq. 7; dimensionless; zero outside the
    /// active block, and all zero for `n = 2`).
    pub projector: JointMatrix,
}

impl OperationalSpace {
    /// The range torque `Γ_R = Jᵀ (Λ ν + μ + p)` (eqs. 3, 4) that gives the tip the
    /// acceleration `ν` (m/s²), in N·m.
    pub fn range_torque(&self, nu: &Vector2<f64>) -> JointVector {
        self.jacobian.transpose() * (self.lambda * nu + self.mu + self.p)
    }

    /// The null-space torque `Γ_N = (I − J̄ J)ᵀ τ` (eq. 7) of a joint torque `τ`
    /// (N·m, the secondary task's gradient), in N·m: no tip acceleration.
    pub fn null_space_torque(&self, tau: &JointVector) -> JointVector {
        self.projector.transpose() * tau
    }

    /// `Γ = Γ_R + Γ_N` (eq. 7), in N·m.
    pub fn torque(&self, nu: &Vector2<f64>, tau: &JointVector) -> JointVector {
        self.range_torque(nu) + self.null_space_torque(tau)
    }
}

impl Chain {
    /// The operational-space terms at `(q, q̇)` under gravity `g` (m/s², along −y), or
    /// `None` at a kinematic singularity (`J M⁻¹ Jᵀ` singular) or for a mass matrix
    /// that is not positive definite.
    pub fn operational_space(
        &self,
        q: &JointVector,
        qd: &JointVector,
        g: f64,
    ) -> Option<OperationalSpace> {
        let chol = self.mass_cholesky(q)?;
        let jacobian = self.jacobian(q);
        let m_inv_jt = chol.solve(&jacobian.transpose());
        let lambda = (jacobian * m_inv_jt).try_inverse()?;
        let m_inv_b = chol.solve(&self.bias(q, qd));
        let m_inv_g = chol.solve(&self.gravity(q, g));
        let mu = lambda * (jacobian * m_inv_b - self.jacobian_dot_qdot(q, qd));
        let p = lambda * (jacobian * m_inv_g);
        let inverse = m_inv_jt * lambda;
        let mut projector = -inverse * jacobian;
        for k in 0..self.n {
            projector[(k, k)] += 1.0;
        }
        Some(OperationalSpace {
            jacobian,
            lambda,
            mu,
            p,
            inverse,
            projector,
        })
    }

    /// Operational space control with both parts (eq. 7): the torque
    /// `Γ = Jᵀ (Λ ν + μ + p) + (I − J̄ J)ᵀ τ` that gives the tip the acceleration `ν`
    /// (m/s²) and spends `τ` (N·m) on the internal motion, under this (estimated)
    /// model, in N·m. `None` where [`Chain::operational_space`] is. Allocates nothing.
    pub fn operational_space_torque(
        &self,
        q: &JointVector,
        qd: &JointVector,
        nu: &Vector2<f64>,
        tau: &JointVector,
        g: f64,
    ) -> Option<JointVector> {
        Some(self.operational_space(q, qd, g)?.torque(nu, tau))
    }
}
