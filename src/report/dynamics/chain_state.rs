//! One state of an n-link chain on request (`trajred dynamics --scenario FILE --state
//! q1..qn,dq1..dqn --torque t1..tn` for an arm of more than two links): the analytic
//! terms of [`crate::model::chain`] and the engine's acceleration there.

use super::DynamicsError;
use crate::model::chain::{Chain, JointMatrix, JointVector};
use crate::sim::engine::ChainEngine;

/// A single state of a chain, SI units; joint vectors and matrices hold the chain's `n`
/// entries first (zeros after).
#[derive(Clone, Debug, PartialEq)]
pub struct ChainState {
    /// The arm.
    pub chain: Chain,
    /// Joint angles, in rad.
    pub q: JointVector,
    /// Joint velocities, in rad/s.
    pub qd: JointVector,
    /// Joint torques, in N·m.
    pub tau: JointVector,
    /// Gravity along −y, in m/s².
    pub gravity: f64,
    /// The engine step, in s (one substep).
    pub dt: f64,
    /// Analytic `M(q)` (composite rigid body), in kg·m².
    pub mass_matrix: JointMatrix,
    /// Analytic `b(q, q̇)` (Newton–Euler), in N·m.
    pub bias: JointVector,
    /// Analytic `g(q)` (Newton–Euler), in N·m.
    pub gravity_torque: JointVector,
    /// Analytic `q̈ = M⁻¹(Γ − b − g)` (Cholesky), in rad/s².
    pub qdd_analytic: JointVector,
    /// The engine's `q̈` of one step of `dt` with one substep, in rad/s² (first order in
    /// `dt·|q̇|` from the analytic one, exact from rest).
    pub qdd_engine: JointVector,
}

/// Evaluates one state of `chain`: `q`, `q̇`, `Γ` as slices of `n` entries (rad, rad/s,
/// N·m), under gravity `gravity` (m/s²), the engine stepping `dt` (s).
pub fn chain_state(
    chain: &Chain,
    (q, qd, tau): (&[f64], &[f64], &[f64]),
    gravity: f64,
    dt: f64,
) -> Result<ChainState, DynamicsError> {
    let n = chain.n();
    if q.len() != n || qd.len() != n || tau.len() != n {
        return Err(DynamicsError::Setting {
            name: "state",
            message: format!(
                "the arm has {n} links: --state needs {} numbers q1..q{n},dq1..dq{n} and \
                 --torque {n} numbers t1..t{n}",
                2 * n
            ),
        });
    }
    if !q.iter().chain(qd).chain(tau).all(|x| x.is_finite()) {
        return Err(DynamicsError::Setting {
            name: "state",
            message: "angles, velocities and torques must be finite".into(),
        });
    }
    let (q, qd, tau) = (
        Chain::joint_vector(q),
        Chain::joint_vector(qd),
        Chain::joint_vector(tau),
    );
    let mut engine = ChainEngine::new(chain, &q, dt, gravity)?.with_substeps(1)?;
    engine.set_state(&q, &qd);
    engine.step(&tau);
    Ok(ChainState {
        chain: *chain,
        q,
        qd,
        tau,
        gravity,
        dt,
        mass_matrix: chain.mass_matrix(&q),
        bias: chain.bias(&q, &qd),
        gravity_torque: chain.gravity(&q, gravity),
        qdd_analytic: chain.forward_dynamics(&q, &qd, &tau, gravity),
        qdd_engine: engine.last_acceleration(),
    })
}
