//! Analytic against engine dynamics: how closely Rapier integrates the arm model of
//! [`crate::model::arm`] (eq. 1), how the gap shrinks with the step, and what a wrong model
//! does to the task. The `trajred dynamics` report, its JSON and the tests all call the
//! functions here, so their numbers come from the same code.
//!
//! # What one engine step computes
//!
//! Read from Rapier's `multibody.rs` (`update_mass_matrix`, `update_acceleration`) and
//! confirmed here to round-off (see [`Accelerations::in_motion_residual`]): one substep
//! of `h` (Rapier's scheme; sections 1 and 2 and `--state` probe it with one substep per
//! step) is
//!
//! ```text
//! (M(q) + h·C_R(q, q̇)) q̈_e = Γ − b(q, q̇) − g(q)     linearly implicit Coriolis term
//! q̇⁺ = q̇ + h q̈_e,   q⁺ = q + h q̇⁺                    symplectic (semi-implicit) Euler
//! C_R = ∂b/∂q̇ + m2 c2 (l1 − c1) sin q2 · q̇2 · [[1, 0], [1, 0]]
//! ```
//!
//! `C_R` is Rapier's assembled Coriolis matrix ([`rapier_coriolis_matrix`]), identified
//! from the engine and checked against this formula ([`ModelTerms::coriolis_matrix`]).
//! It is the Jacobian `∂b/∂q̇` of the textbook bias plus one term proportional to the
//! elbow rate `q̇2` and to the offset `l1 − c1` from link 1's centre of mass to the
//! elbow. That matches a detail of the code: where `update_mass_matrix` linearizes the
//! `shift02` (parent centre of mass to joint) term it crosses the offset with the
//! *child* link's angular velocity, while `update_acceleration` uses the *parent*'s; the
//! two agree only when `q̇2 = 0`. Either matrix gives a consistent first-order scheme;
//! the extra term only changes the O(h) error. From rest (`q̇ = 0`) `C_R = 0` and the
//! step's `q̈_e` is exactly `M⁻¹(Γ − g)`; in motion it differs from the textbook `q̈` by
//! `−h (M + hC_R)⁻¹ C_R q̈ = O(h·|q̇|)` relative. Rapier's energy guard (PR #992) would
//! fall back to the plain mass matrix when a step injects more than 1 % of the kinetic
//! energy; at these step sizes it never trips (the residual above would show it).
//!
//! # One control sample: `k` substeps
//!
//! The engine runs [`DynamicsSettings::substeps`] substeps of `δ = h/k` per control
//! sample of `h`, the torque held over the sample ([`Engine::with_substeps`]). That is
//! the scheme above applied `k` times at `δ` ([`substepped_scheme_step`]); section 2
//! checks it to round-off ([`Accelerations::sample_residual`]) and measures the mean
//! acceleration over a sample against the exact one, with `k` substeps and with one
//! ([`Accelerations::sample_error`]). The trajectories and the energy of section 3 run
//! `k` substeps per `dt` of the ladder (what a scenario's engine does), beside the
//! one-substep errors ([`Convergence::errors_one_substep`]): the first-order error
//! shrinks by `k`.
//!
//! [`Engine::with_substeps`]: crate::sim::engine::Engine::with_substeps
//!
//! # Recovering the model terms from the engine
//!
//! Whatever matrix and force the engine uses, its step is affine in the applied torque:
//! `q̈_e = N⁻¹ (Γ − f)`. Four steps from the same state, with `Γ = 0`, `k e1`, `k e2` and
//! `k (e1 + e2)` ([`DynamicsSettings::probe_torque`]), identify both exactly, for any
//! `h` ([`engine_step_model`]): `N⁻¹ = [q̈(k e1) − q̈(0), q̈(k e2) − q̈(0)] / k` and
//! `f = −N q̈(0)`; the fourth step checks the affinity (it would fail if the energy guard
//! switched matrices between the steps). No small-`h` limit is needed, so the only
//! error left is the round-off of reading `q̈` back as `(q̇⁺ − q̇)/h`, ~`ε |q̇| / h`.
//!
//! * `M(q)`: [`Engine::mass_matrix`](crate::sim::engine::Engine::mass_matrix), Rapier's own assembled matrix.
//! * `b(q, q̇)`: `f` at `(q, q̇)` with gravity off.
//! * `g(q)`: `f` at `(q, 0)` under gravity.
//! * `C_R(q, q̇)`: `(N − M_e)/h` at `(q, q̇)`, against [`rapier_coriolis_matrix`].
//!
//! The naive recovery from a single torque-free step, `−M_e q̈_e = b + h C_R q̈_e`, is
//! reported too ([`ModelTerms::bias_single_step`]): it is off by the scheme's O(h |q̇|)
//! term, which is why the affine identification is used.
//!
//! # Trajectories and order
//!
//! Each profile is integrated by the engine at every `dt` of the ladder and by classic
//! RK4 of the analytic model with the same zero-order-hold torque samples (so the only
//! difference left is the integrator), with a step of at most
//! [`DynamicsSettings::reference_step`]. The reference's own error is estimated by a
//! second run at half that step. The observed order is the least-squares slope of
//! `log |Δq(T)|` against `log dt`.
//!
//! # Energy in free motion
//!
//! Gravity off, no torque, `E = ½ q̇ᵀ M(q) q̇`. Two measures of the engine's energy are
//! reported: at the engine's state `(q_n, q̇_n)`, and the half-substep-consistent
//! `E(q_n − δ/2·q̇_n, q̇_n)` with `δ = h/k`, where `q̇_n` is exactly the chord velocity
//! of the last substep (symplectic Euler's velocity lives half a step before its
//! position; with one substep this is `E((q_{n−1} + q_n)/2, q̇_n)`). With one substep
//! both show the same O(h) rise early on (about 1e-3 relative at 1 ms, halving with
//! `dt`), so it is not a staggering artefact; `k` substeps divide it by `k`
//! (7.4e-5 at 1 ms with 16). The scheme is not symplectic
//! for this arm: `M` depends on `q`, and semi-implicit Euler in the velocities is not
//! symplectic Euler in the canonical momenta, so there is no conserved modified energy.
//! Its per-step energy error is O(h²), of either sign, and adds up to an O(h)
//! excursion. Written out with the exact `∂b/∂q̇` the scheme rises as much; with no
//! implicit term the energy grows steadily; with Rapier's `C_R` it then dissipates,
//! O(h) per second. So no measure of the engine's energy stays within 1e-9 of its start
//! at these steps, and the report gives the true numbers.
//!
//! # Model mismatch
//!
//! Each scenario is run by [`episode::run`] with the controller's estimated masses and
//! inertias scaled by each factor (`mass_scale = inertia_scale = s`, replacing the
//! file's), the engine's arm unchanged.
//!
//! [`episode::run`]: crate::run::run

mod accelerations;
mod chain_state;
mod convergence;
mod energy;
mod mismatch;
mod probe;
mod reference;
mod scheme;
mod settings;
mod state_query;
mod states;
mod terms;

pub use accelerations::{accelerations, Accelerations};
pub use chain_state::{chain_state, ChainState};
pub use convergence::{convergence, Convergence, Profile};
pub use energy::{energy_drift, EnergyDrift, EnergyRow};
pub use mismatch::{mismatch, missed_by, MismatchRow};
pub use probe::{engine_acceleration, engine_step_model, StepModel};
pub use reference::rk4_zoh;
pub use scheme::{
    rapier_coriolis_matrix, scheme_acceleration, scheme_step, substepped_scheme_step,
};
pub use settings::{DynamicsSettings, STANDARD_GRAVITY};
pub use state_query::{single_state, SingleState};
pub use states::{states, State, TermError};
pub use terms::{model_terms, ModelTerms};

use crate::model::arm::Robot;
use crate::run::EpisodeError;
use crate::scenario::Scenario;
use crate::sim::engine::EngineError;

/// Why the dynamics report could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A setting (the named one) is out of range; the message says what is allowed.
    #[error("{name}: {message}")]
    Setting {
        /// Name of the setting.
        name: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The engine could not be built for the arm.
    #[error("engine: {0}")]
    Engine(EngineError),
    /// A scenario of the mismatch study could not be run.
    #[error("{scenario}: {error}")]
    Episode {
        /// The scenario's name.
        scenario: String,
        /// Why.
        error: EpisodeError,
    },
}

impl From<EngineError> for DynamicsError {
    fn from(e: EngineError) -> Self {
        DynamicsError::Engine(e)
    }
}

/// The whole report.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The arm compared.
    pub robot: Robot,
    /// The settings used.
    pub settings: DynamicsSettings,
    /// Section 1.
    pub model_terms: ModelTerms,
    /// Section 2.
    pub accelerations: Accelerations,
    /// Section 3, one per [`Profile`].
    pub convergence: Vec<Convergence>,
    /// Section 3, energy.
    pub energy: EnergyDrift,
    /// Section 4.
    pub mismatch: Vec<MismatchRow>,
}

/// Makes the whole report for `robot`, with the mismatch study on `scenarios`.
pub fn report(
    robot: &Robot,
    scenarios: &[Scenario],
    settings: &DynamicsSettings,
) -> Result<Report, DynamicsError> {
    settings.validate()?;
    Ok(Report {
        robot: *robot,
        settings: settings.clone(),
        model_terms: model_terms(robot, settings)?,
        accelerations: accelerations(robot, settings)?,
        convergence: Profile::ALL
            .iter()
            .map(|&p| convergence(robot, p, settings))
            .collect::<Result<_, _>>()?,
        energy: energy_drift(robot, settings)?,
        mismatch: mismatch(scenarios, &settings.mismatch_scales)?,
    })
}
