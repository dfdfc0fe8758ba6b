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
//! * `M(q)`: [`Engine::mass_matrix`], Rapier's own assembled matrix.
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

use crate::model::arm::Robot;
use crate::rng::SplitMix64;
use crate::run::{self as episode, EpisodeError, Outcome};
use crate::scenario::Scenario;
use crate::sim::engine::{Engine, EngineError, DEFAULT_SUBSTEPS, MAX_SUBSTEPS};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

/// Standard gravity used when the scenario has none (m/s²): a passive swing needs some.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Settings of the dynamics report, with their defaults; checked by
/// [`DynamicsSettings::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicsSettings {
    /// Seed of the SplitMix64 generator that draws the states (any value).
    pub seed: u64,
    /// Number of random states for the model terms and accelerations (count, ≥ 1).
    pub states: usize,
    /// Joint velocities are drawn uniformly in `±max_speed`, in rad/s (≥ 0).
    pub max_speed: f64,
    /// Joint torques are drawn uniformly in `±max_torque[j]`, in N·m (≥ 0).
    pub max_torque: Vector2<f64>,
    /// Gravity along −y for `g(q)`, the accelerations and the passive swing, in m/s² (> 0).
    pub gravity: f64,
    /// Engine step of the model-term probes and the accelerations, in s (> 0; the
    /// scenario's `dt`).
    pub dt: f64,
    /// Engine substeps per control sample for the per-sample checks of section 2 and
    /// the trajectories and energy of section 3 (count, 1 to `MAX_SUBSTEPS`; the
    /// scenario's `[engine] substeps_per_sample`).
    pub substeps: usize,
    /// Torque `k` of the probe steps that identify the engine's step
    /// ([`engine_step_model`]), in N·m (> 0; typical 0.1 to 10).
    pub probe_torque: f64,
    /// The `dt` ladder for the trajectories and the energy, in s (each > 0, at least 2,
    /// strictly decreasing).
    pub ladder: Vec<f64>,
    /// Length of each trajectory, in s (> 0; a whole multiple of every ladder `dt`).
    pub horizon: f64,
    /// Start joint angles of the trajectories (at rest), in rad.
    pub start_q: Vector2<f64>,
    /// Largest RK4 step of the reference, in s (> 0).
    pub reference_step: f64,
    /// Length of the free motion for the energy, in s (> 0).
    pub energy_duration: f64,
    /// Start joint angles of the free motion, in rad.
    pub energy_q: Vector2<f64>,
    /// Start joint velocities of the free motion, in rad/s (not both zero).
    pub energy_qd: Vector2<f64>,
    /// Scales of the controller's estimated masses and inertias (each > 0; 1 is the
    /// exact model, kept as the baseline).
    pub mismatch_scales: Vec<f64>,
}

impl Default for DynamicsSettings {
    /// 200 states with speeds up to 10 rad/s and torques up to (2, 1) N·m, g = 9.81
    /// m/s², `dt` = 1 ms, [`DEFAULT_SUBSTEPS`] substeps per sample, probe torques of 10 N·m, the ladder
    /// 2, 1, 0.5, 0.25, 0.125 ms over 1 s from `(π/4, π/2)` with an RK4 step of at most
    /// 10 µs, 10 s of free motion from `q = (0.3, 1.1)` rad, `q̇ = (2, −3)` rad/s, and
    /// the scales 0.8, 0.9, 1, 1.1, 1.2.
    fn default() -> Self {
        Self {
            seed: 0x5EED_D1A6,
            states: 200,
            max_speed: 10.0,
            max_torque: Vector2::new(2.0, 1.0),
            gravity: STANDARD_GRAVITY,
            dt: 1e-3,
            substeps: DEFAULT_SUBSTEPS,
            probe_torque: 10.0,
            ladder: vec![2e-3, 1e-3, 0.5e-3, 0.25e-3, 0.125e-3],
            horizon: 1.0,
            start_q: Vector2::new(FRAC_PI_4, FRAC_PI_2),
            reference_step: 1e-5,
            energy_duration: 10.0,
            energy_q: Vector2::new(0.3, 1.1),
            energy_qd: Vector2::new(2.0, -3.0),
            mismatch_scales: vec![0.8, 0.9, 1.0, 1.1, 1.2],
        }
    }
}

impl DynamicsSettings {
    /// The defaults for a scenario: its `dt`, substeps and start angles, and its gravity when it
    /// has some (else [`STANDARD_GRAVITY`]), unless `gravity` (m/s²) overrides it.
    pub fn for_scenario(scenario: &Scenario, gravity: Option<f64>) -> Self {
        let g = gravity.unwrap_or(if scenario.gravity > 0.0 {
            scenario.gravity
        } else {
            STANDARD_GRAVITY
        });
        Self {
            gravity: g,
            dt: scenario.dt,
            substeps: scenario.engine_substeps,
            start_q: scenario.start_q,
            ..Self::default()
        }
    }

    /// Checks every setting; the error names the setting and what is allowed.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let bad =
            |name: &'static str, message: String| Err(DynamicsError::Setting { name, message });
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if self.states == 0 {
            return bad("states", "must be at least 1".into());
        }
        if !non_negative(self.max_speed) {
            return bad(
                "max_speed",
                format!("{} rad/s must be finite and ≥ 0", self.max_speed),
            );
        }
        if !(non_negative(self.max_torque[0]) && non_negative(self.max_torque[1])) {
            return bad("max_torque", "both must be finite and ≥ 0 N·m".into());
        }
        if !positive(self.gravity) {
            return bad(
                "gravity",
                format!(
                    "{} m/s² must be finite and > 0 (the passive swing needs gravity)",
                    self.gravity
                ),
            );
        }
        if !positive(self.dt) {
            return bad("dt", format!("{} s must be finite and > 0", self.dt));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return bad(
                "substeps",
                format!("{} must be from 1 to {MAX_SUBSTEPS}", self.substeps),
            );
        }
        if !positive(self.probe_torque) {
            return bad(
                "probe_torque",
                format!("{} N·m must be finite and > 0", self.probe_torque),
            );
        }
        if self.ladder.len() < 2
            || !self.ladder.iter().all(|&d| positive(d))
            || self.ladder.windows(2).any(|w| w[1] >= w[0])
        {
            return bad(
                "ladder",
                "needs at least two finite positive steps, strictly decreasing".into(),
            );
        }
        if !positive(self.horizon) {
            return bad(
                "horizon",
                format!("{} s must be finite and > 0", self.horizon),
            );
        }
        for &d in &self.ladder {
            let n = self.horizon / d;
            if (n - n.round()).abs() > 1e-6 * n {
                return bad(
                    "horizon",
                    format!("{} s is not a whole multiple of dt = {d} s", self.horizon),
                );
            }
        }
        if !(self.start_q.iter().all(|x| x.is_finite())
            && self.energy_q.iter().all(|x| x.is_finite())
            && self.energy_qd.iter().all(|x| x.is_finite()))
        {
            return bad("start", "joint angles and velocities must be finite".into());
        }
        if self.energy_qd == Vector2::zeros() {
            return bad(
                "energy_qd",
                "must not be zero (free motion needs energy)".into(),
            );
        }
        if !positive(self.reference_step) {
            return bad(
                "reference_step",
                format!("{} s must be > 0", self.reference_step),
            );
        }
        if !positive(self.energy_duration) {
            return bad(
                "energy_duration",
                format!("{} s must be > 0", self.energy_duration),
            );
        }
        if !self.mismatch_scales.iter().all(|&s| positive(s)) {
            return bad("mismatch_scales", "each must be finite and > 0".into());
        }
        Ok(())
    }
}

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

/// One drawn state: joint angles (rad), velocities (rad/s) and torques (N·m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Joint angles, in rad.
    pub q: Vector2<f64>,
    /// Joint velocities, in rad/s.
    pub qd: Vector2<f64>,
    /// Joint torques, in N·m.
    pub tau: Vector2<f64>,
}

/// The seeded states of a report: angles uniform over the whole circle `[−π, π)`,
/// velocities uniform in `±max_speed`, torques uniform in `±max_torque`.
pub fn states(settings: &DynamicsSettings) -> Vec<State> {
    let mut rng = SplitMix64::new(settings.seed);
    let (v, t) = (settings.max_speed, settings.max_torque);
    (0..settings.states)
        .map(|_| State {
            q: Vector2::new(rng.uniform(-PI, PI), rng.uniform(-PI, PI)),
            qd: Vector2::new(rng.uniform(-v, v), rng.uniform(-v, v)),
            tau: Vector2::new(rng.uniform(-t[0], t[0]), rng.uniform(-t[1], t[1])),
        })
        .collect()
}

/// `‖error‖ / ‖reference‖`, 0 for an exact zero and ∞ for a non-zero error on a zero
/// reference.
fn relative(error: f64, reference: f64) -> f64 {
    if error == 0.0 {
        0.0
    } else if reference > 0.0 {
        error / reference
    } else {
        f64::INFINITY
    }
}

/// Rapier's implicit Coriolis matrix `C_R(q, q̇)` (N·m·s/rad): `∂b/∂q̇` plus
/// `m2 c2 (l1 − c1) sin q2 · q̇2 · [[1, 0], [1, 0]]` (see the [module docs](self)).
///
/// ```
/// use nalgebra::{Matrix2, Vector2};
/// use trajred::{model::arm::Robot, report::dynamics::rapier_coriolis_matrix};
/// let robot = Robot::default();
/// let q = Vector2::new(0.3, 1.1);
/// // Zero at rest; with the elbow still (q̇2 = 0) it is ∂b/∂q̇ = m2 l1 c2 sin q2 ·
/// // [[0, −2 q̇1], [2 q̇1, 0]].
/// assert_eq!(rapier_coriolis_matrix(&robot, &q, &Vector2::zeros()), Matrix2::zeros());
/// let c = rapier_coriolis_matrix(&robot, &q, &Vector2::new(1.0, 0.0));
/// let h = 0.34 * 1.93 * 0.19 * q[1].sin();
/// assert!((c - Matrix2::new(0.0, -2.0 * h, 2.0 * h, 0.0)).norm() < 1e-15);
/// ```
pub fn rapier_coriolis_matrix(robot: &Robot, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
    let [a, b] = robot.links;
    let s2 = q[1].sin();
    let hq = b.mass * a.length * b.com * s2;
    let jacobian = hq * Matrix2::new(-2.0 * qd[1], -2.0 * (qd[0] + qd[1]), 2.0 * qd[0], 0.0);
    let extra = b.mass * b.com * (a.length - a.com) * s2 * qd[1];
    jacobian + extra * Matrix2::new(1.0, 0.0, 1.0, 0.0)
}

/// The acceleration one engine step of `h` (s) takes from `(q, q̇)` under torques `tau`
/// (N·m) and gravity `g` (m/s²): `(M + h C_R)⁻¹ (Γ − b − g)`, in rad/s². NaN if the
/// matrix is singular (never for a physical arm at these steps).
pub fn scheme_acceleration(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
    g: f64,
    h: f64,
) -> Vector2<f64> {
    let lhs = robot.mass_matrix(q) + h * rapier_coriolis_matrix(robot, q, qd);
    let rhs = tau - robot.bias(q, qd) - robot.gravity(q, g);
    lhs.lu()
        .solve(&rhs)
        .unwrap_or_else(|| Vector2::from_element(f64::NAN))
}

/// One step of the engine's scheme, written out on the analytic model: returns
/// `(q⁺, q̇⁺)` with `q̇⁺ = q̇ + h q̈_e` and `q⁺ = q + h q̇⁺` (rad, rad/s).
pub fn scheme_step(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
    g: f64,
    h: f64,
) -> (Vector2<f64>, Vector2<f64>) {
    let qd_next = qd + h * scheme_acceleration(robot, q, qd, tau, g, h);
    (q + h * qd_next, qd_next)
}

/// `k` steps of the engine's scheme of `h/k` each ([`scheme_step`]), the torque held:
/// what one control sample of `h` with `k` substeps computes, written out on the
/// analytic model. Returns `(q⁺, q̇⁺)` (rad, rad/s).
pub fn substepped_scheme_step(
    robot: &Robot,
    state: &State,
    g: f64,
    h: f64,
    substeps: usize,
) -> (Vector2<f64>, Vector2<f64>) {
    let d = h / substeps.max(1) as f64;
    let (mut q, mut qd) = (state.q, state.qd);
    for _ in 0..substeps.max(1) {
        (q, qd) = scheme_step(robot, &q, &qd, &state.tau, g, d);
    }
    (q, qd)
}

/// The engine's `q̈` (rad/s²) of one step of `h` (s) with one substep (Rapier's
/// scheme) from `(q, q̇)` under `tau` (N·m) and gravity `g` (m/s²), on a fresh engine.
pub fn engine_acceleration(
    robot: &Robot,
    state: &State,
    g: f64,
    h: f64,
) -> Result<Vector2<f64>, EngineError> {
    let mut engine = Engine::new(robot, &[], state.q, h, g)?.with_substeps(1)?;
    engine.set_state(&state.q, &state.qd);
    engine.step(&state.tau);
    Ok(engine.last_acceleration())
}

/// What the engine's step does at one state: `q̈_e = N⁻¹ (Γ − f)`.
///
/// ```
/// use nalgebra::Vector2;
/// use trajred::{model::arm::Robot, report::dynamics};
/// let robot = Robot::default();
/// let (q, qd) = (Vector2::new(0.3, 1.1), Vector2::new(2.0, -3.0));
/// let step = dynamics::engine_step_model(&robot, &q, &qd, 0.0, 1e-3, 10.0).unwrap();
/// // The step's torque-free force is the bias b(q, q̇) of eq. (1)…
/// let b = robot.bias(&q, &qd);
/// assert!((step.force - b).norm() <= 1e-9 * b.norm());
/// // …and its matrix is M + h·C_R.
/// let n = robot.mass_matrix(&q) + 1e-3 * dynamics::rapier_coriolis_matrix(&robot, &q, &qd);
/// assert!((step.matrix - n).norm() <= 1e-9 * n.norm());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepModel {
    /// The matrix `N` the step solves with, in kg·m² (Rapier's `M + h C_R`).
    pub matrix: Matrix2<f64>,
    /// The torque-free force `f` of the step, in N·m (`b + g`).
    pub force: Vector2<f64>,
    /// `‖Δq̈(k(e1 + e2)) − Δq̈(k e1) − Δq̈(k e2)‖ / ‖Δq̈(k(e1 + e2))‖`: 0 (to round-off)
    /// when the step is affine in the torque.
    pub affinity_residual: f64,
}

/// Identifies the engine's step of `h` (s) at `(q, q̇)` under gravity `g` (m/s²) from
/// four steps with torques `0`, `k e1`, `k e2`, `k (e1 + e2)` (`k = probe_torque`, N·m),
/// each on a fresh engine (see the [module docs](self)).
pub fn engine_step_model(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    g: f64,
    h: f64,
    probe_torque: f64,
) -> Result<StepModel, EngineError> {
    let k = probe_torque;
    let step = |tau: Vector2<f64>| {
        let state = State {
            q: *q,
            qd: *qd,
            tau,
        };
        engine_acceleration(robot, &state, g, h)
    };
    let a0 = step(Vector2::zeros())?;
    let d1 = step(Vector2::new(k, 0.0))? - a0;
    let d2 = step(Vector2::new(0.0, k))? - a0;
    let d12 = step(Vector2::new(k, k))? - a0;
    let inverse = Matrix2::from_columns(&[d1, d2]) / k;
    let matrix = inverse
        .try_inverse()
        .unwrap_or_else(|| Matrix2::from_element(f64::NAN));
    Ok(StepModel {
        matrix,
        force: -matrix * a0,
        affinity_residual: relative((d12 - d1 - d2).norm(), d12.norm()),
    })
}

/// The largest relative error of one model term over the states, and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TermError {
    /// Largest `‖engine − analytic‖ / ‖analytic‖` (Frobenius norm for `M`).
    pub max_relative: f64,
    /// The state where it occurred.
    pub worst: State,
}

impl TermError {
    fn new() -> Self {
        Self {
            max_relative: 0.0,
            worst: State {
                q: Vector2::zeros(),
                qd: Vector2::zeros(),
                tau: Vector2::zeros(),
            },
        }
    }

    fn add(&mut self, rel: f64, state: &State) {
        // A NaN is kept as the worst.
        if rel.is_nan() || rel > self.max_relative {
            self.max_relative = rel;
            self.worst = *state;
        }
    }
}

/// Section 1: the analytic `M`, `b`, `g` against the terms recovered from the engine.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelTerms {
    /// Number of states compared.
    pub states: usize,
    /// Gravity used for `g(q)`, in m/s².
    pub gravity: f64,
    /// The step of the probe steps, in s.
    pub dt: f64,
    /// Mass matrix `M(q)` (Frobenius norm).
    pub mass_matrix: TermError,
    /// Bias `b(q, q̇)`, identified from the step ([`engine_step_model`]).
    pub bias: TermError,
    /// Gravity torques `g(q)`, identified from the step at rest.
    pub gravity_torque: TermError,
    /// Rapier's implicit Coriolis matrix `(N − M_e)/h` against
    /// [`rapier_coriolis_matrix`] (Frobenius norm).
    pub coriolis_matrix: TermError,
    /// Bias read naively from a single torque-free step, `−M_e q̈_e`: off by the scheme's
    /// `h C_R q̈_e` term, O(h |q̇|).
    pub bias_single_step: TermError,
    /// Largest [`StepModel::affinity_residual`] over all probes.
    pub affinity_residual: f64,
}

/// Section 1: compares the model terms at the seeded states.
pub fn model_terms(
    robot: &Robot,
    settings: &DynamicsSettings,
) -> Result<ModelTerms, DynamicsError> {
    settings.validate()?;
    let (g, h, k) = (settings.gravity, settings.dt, settings.probe_torque);
    let mut out = ModelTerms {
        states: settings.states,
        gravity: g,
        dt: h,
        mass_matrix: TermError::new(),
        bias: TermError::new(),
        gravity_torque: TermError::new(),
        coriolis_matrix: TermError::new(),
        bias_single_step: TermError::new(),
        affinity_residual: 0.0,
    };
    let mut engine = Engine::new(robot, &[], Vector2::zeros(), h, 0.0)?.with_substeps(1)?;
    for drawn in states(settings) {
        // The terms take no torque (the probes bring their own).
        let s = State {
            tau: Vector2::zeros(),
            ..drawn
        };
        engine.set_state(&s.q, &s.qd);
        let m_engine = engine.mass_matrix();
        let m = robot.mass_matrix(&s.q);
        out.mass_matrix
            .add(relative((m_engine - m).norm(), m.norm()), &s);

        let moving = engine_step_model(robot, &s.q, &s.qd, 0.0, h, k)?;
        let b = robot.bias(&s.q, &s.qd);
        out.bias
            .add(relative((moving.force - b).norm(), b.norm()), &s);
        let c = rapier_coriolis_matrix(robot, &s.q, &s.qd);
        let c_engine = (moving.matrix - m_engine) / h;
        out.coriolis_matrix
            .add(relative((c_engine - c).norm(), c.norm()), &s);

        let b_single = -m_engine * engine_acceleration(robot, &s, 0.0, h)?;
        out.bias_single_step
            .add(relative((b_single - b).norm(), b.norm()), &s);

        let rest = engine_step_model(robot, &s.q, &Vector2::zeros(), g, h, k)?;
        let g_ref = robot.gravity(&s.q, g);
        out.gravity_torque
            .add(relative((rest.force - g_ref).norm(), g_ref.norm()), &s);
        out.affinity_residual = out
            .affinity_residual
            .max(moving.affinity_residual)
            .max(rest.affinity_residual);
    }
    Ok(out)
}

/// Section 2: the engine's `q̈` after one step against the analytic `M⁻¹(Γ − b − g)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Accelerations {
    /// Number of states.
    pub states: usize,
    /// The step, in s.
    pub dt: f64,
    /// Gravity, in m/s².
    pub gravity: f64,
    /// From rest (`q̇ = 0`): largest `‖q̈_e − q̈‖ / ‖q̈‖`. Expected: round-off.
    pub from_rest: TermError,
    /// In motion: largest `‖q̈_e − q̈‖ / ‖q̈‖` against the textbook `q̈`.
    pub in_motion: TermError,
    /// In motion: the same discrepancy as the scheme predicts it, from
    /// [`scheme_acceleration`]: the expected size.
    pub in_motion_expected: f64,
    /// In motion: largest `‖q̈_e − q̈_scheme‖ / ‖q̈‖`, engine against the scheme's formula.
    pub in_motion_residual: TermError,
    /// In motion: largest discrepancy divided by `dt·max|q̇_j|` (rad), the constant `c` in
    /// "relative error ≈ c·h·|q̇|".
    pub per_step_turn: f64,
    /// Substeps `k` of the per-sample checks below (count).
    pub substeps: usize,
    /// One control sample of `dt` with `k` substeps: largest relative difference of its
    /// mean acceleration `(q̇⁺ − q̇)/dt` from that of [`substepped_scheme_step`], relative
    /// to the exact mean. Expected: round-off.
    pub sample_residual: TermError,
    /// One control sample with `k` substeps: largest relative error of its mean
    /// acceleration against the exact mean (RK4, 64 steps per sample, torque held).
    pub sample_error: TermError,
    /// The same with one substep per sample: the error `k` substeps divide.
    pub sample_error_one_substep: TermError,
}

/// The exact `(q̇⁺ − q̇)/h` of a sample of `h` under a held torque: RK4 of eq. (1) with
/// `sub` steps, in rad/s².
fn exact_mean_acceleration(robot: &Robot, s: &State, g: f64, h: f64, sub: usize) -> Vector2<f64> {
    let (_, qd) = robot.rk4_hold(&s.q, &s.qd, &s.tau, g, h, sub);
    (qd - s.qd) / h
}

/// Section 2, per control sample: the `k`-substep step against the written-out scheme
/// and both against the exact mean acceleration.
fn sample_checks(
    robot: &Robot,
    settings: &DynamicsSettings,
    out: &mut Accelerations,
) -> Result<(), DynamicsError> {
    let (g, h, k) = (settings.gravity, settings.dt, settings.substeps);
    let mut one = Engine::new(robot, &[], Vector2::zeros(), h, g)?.with_substeps(1)?;
    let mut many = Engine::new(robot, &[], Vector2::zeros(), h, g)?.with_substeps(k)?;
    for s in states(settings) {
        let exact = exact_mean_acceleration(robot, &s, g, h, 64);
        let scale = exact.norm();
        let mean = |engine: &mut Engine| {
            engine.set_state(&s.q, &s.qd);
            engine.step(&s.tau);
            engine.last_acceleration()
        };
        let (a1, ak) = (mean(&mut one), mean(&mut many));
        let scheme = (substepped_scheme_step(robot, &s, g, h, k).1 - s.qd) / h;
        out.sample_residual
            .add(relative((ak - scheme).norm(), scale), &s);
        out.sample_error
            .add(relative((ak - exact).norm(), scale), &s);
        out.sample_error_one_substep
            .add(relative((a1 - exact).norm(), scale), &s);
    }
    Ok(())
}

/// Section 2: compares accelerations at the seeded states, from rest and in motion.
pub fn accelerations(
    robot: &Robot,
    settings: &DynamicsSettings,
) -> Result<Accelerations, DynamicsError> {
    settings.validate()?;
    let (g, h) = (settings.gravity, settings.dt);
    let mut out = Accelerations {
        states: settings.states,
        dt: h,
        gravity: g,
        from_rest: TermError::new(),
        in_motion: TermError::new(),
        in_motion_expected: 0.0,
        in_motion_residual: TermError::new(),
        per_step_turn: 0.0,
        substeps: settings.substeps,
        sample_residual: TermError::new(),
        sample_error: TermError::new(),
        sample_error_one_substep: TermError::new(),
    };
    let mut engine = Engine::new(robot, &[], Vector2::zeros(), h, g)?.with_substeps(1)?;
    let mut step = |s: &State| {
        engine.set_state(&s.q, &s.qd);
        engine.step(&s.tau);
        engine.last_acceleration()
    };
    for s in states(settings) {
        let rest = State {
            qd: Vector2::zeros(),
            ..s
        };
        let reference = robot.forward_dynamics(&rest.q, &rest.qd, &rest.tau, g);
        let a = step(&rest);
        out.from_rest
            .add(relative((a - reference).norm(), reference.norm()), &rest);

        let reference = robot.forward_dynamics(&s.q, &s.qd, &s.tau, g);
        let predicted = scheme_acceleration(robot, &s.q, &s.qd, &s.tau, g, h);
        let a = step(&s);
        let scale = reference.norm();
        let rel = relative((a - reference).norm(), scale);
        out.in_motion.add(rel, &s);
        out.in_motion_expected = out
            .in_motion_expected
            .max(relative((predicted - reference).norm(), scale));
        out.in_motion_residual
            .add(relative((a - predicted).norm(), scale), &s);
        let turn = h * s.qd.amax();
        if turn > 0.0 {
            out.per_step_turn = out.per_step_turn.max(rel / turn);
        }
    }
    sample_checks(robot, settings, &mut out)?;
    Ok(out)
}

/// A trajectory of section 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// `Γ(t) = (0.3 sin 2πt, 0.1 cos 3t)` N·m, gravity off.
    Torque,
    /// No torque, gravity on: a passive swing from rest.
    Swing,
}

impl Profile {
    /// Both profiles, in report order.
    pub const ALL: [Profile; 2] = [Profile::Torque, Profile::Swing];

    /// Short name used in the report and the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Profile::Torque => "torque",
            Profile::Swing => "swing",
        }
    }

    /// One line on what the profile is.
    pub fn description(&self) -> &'static str {
        match self {
            Profile::Torque => "torque profile (0.3 sin 2πt, 0.1 cos 3t) N·m, gravity off",
            Profile::Swing => "passive swing from rest under gravity, no torque",
        }
    }

    /// The torque at time `t` (s), in N·m.
    pub fn torque(&self, t: f64) -> Vector2<f64> {
        match self {
            Profile::Torque => Vector2::new(0.3 * (TAU * t).sin(), 0.1 * (3.0 * t).cos()),
            Profile::Swing => Vector2::zeros(),
        }
    }

    /// The gravity of the profile under the settings, in m/s².
    pub fn gravity(&self, settings: &DynamicsSettings) -> f64 {
        match self {
            Profile::Torque => 0.0,
            Profile::Swing => settings.gravity,
        }
    }
}

/// Section 3: one profile integrated over the `dt` ladder against RK4.
#[derive(Clone, Debug, PartialEq)]
pub struct Convergence {
    /// The profile.
    pub profile: Profile,
    /// Its gravity, in m/s².
    pub gravity: f64,
    /// Length of the trajectory, in s.
    pub horizon: f64,
    /// The control samples, in s.
    pub dts: Vec<f64>,
    /// Engine substeps per sample (count).
    pub substeps: usize,
    /// `‖q_engine(T) − q_rk4(T)‖` at each sample with `substeps` substeps, in rad.
    pub errors: Vec<f64>,
    /// The same with one substep per sample (Rapier's plain scheme at `dt`), in rad.
    pub errors_one_substep: Vec<f64>,
    /// The reference's own error at each step (RK4 against RK4 at half its step), in rad.
    pub reference_errors: Vec<f64>,
    /// `log(e_i / e_{i+1}) / log(dt_i / dt_{i+1})` for neighbouring steps (of `errors`).
    pub pairwise_orders: Vec<f64>,
    /// Least-squares slope of `log e` against `log dt` over the ladder (of `errors`).
    pub order: f64,
    /// `‖q_rk4(T) − q(0)‖` at the finest step: how far the arm moved, in rad.
    pub moved: f64,
}

/// RK4 of the analytic model from rest at `q0` over `steps` control samples of `dt`
/// (s), the torque `torque(t)` (N·m) sampled at each sample's start and held over it
/// (the zero-order hold the engine sees), `sub` RK4 steps per sample
/// ([`Robot::rk4_hold`]); `q(T)` in rad.
pub fn rk4_zoh(
    robot: &Robot,
    torque: impl Fn(f64) -> Vector2<f64>,
    q0: Vector2<f64>,
    g: f64,
    dt: f64,
    steps: usize,
    sub: usize,
) -> Vector2<f64> {
    let (mut q, mut qd) = (q0, Vector2::zeros());
    for k in 0..steps {
        let tau = torque(k as f64 * dt);
        (q, qd) = robot.rk4_hold(&q, &qd, &tau, g, dt, sub);
    }
    q
}

/// Least-squares slope of `log y` against `log x`.
fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Section 3: integrates `profile` over the ladder in the engine and by RK4.
pub fn convergence(
    robot: &Robot,
    profile: Profile,
    settings: &DynamicsSettings,
) -> Result<Convergence, DynamicsError> {
    settings.validate()?;
    let g = profile.gravity(settings);
    let q0 = settings.start_q;
    let mut out = Convergence {
        profile,
        gravity: g,
        horizon: settings.horizon,
        dts: settings.ladder.clone(),
        substeps: settings.substeps,
        errors: Vec::new(),
        errors_one_substep: Vec::new(),
        reference_errors: Vec::new(),
        pairwise_orders: Vec::new(),
        order: f64::NAN,
        moved: f64::NAN,
    };
    for &dt in &settings.ladder {
        let steps = (settings.horizon / dt).round() as usize;
        let mut engine = Engine::new(robot, &[], q0, dt, g)?.with_substeps(settings.substeps)?;
        let mut plain = Engine::new(robot, &[], q0, dt, g)?.with_substeps(1)?;
        for k in 0..steps {
            engine.step(&profile.torque(k as f64 * dt));
            plain.step(&profile.torque(k as f64 * dt));
        }
        let sub = (dt / settings.reference_step).ceil().max(1.0) as usize;
        let torque = |t| profile.torque(t);
        let reference = rk4_zoh(robot, torque, q0, g, dt, steps, sub);
        let finer = rk4_zoh(robot, torque, q0, g, dt, steps, 2 * sub);
        out.errors.push((engine.q() - reference).norm());
        out.errors_one_substep.push((plain.q() - reference).norm());
        out.reference_errors.push((reference - finer).norm());
        out.moved = (reference - q0).norm();
    }
    out.pairwise_orders = (1..out.dts.len())
        .map(|i| (out.errors[i - 1] / out.errors[i]).ln() / (out.dts[i - 1] / out.dts[i]).ln())
        .collect();
    out.order = log_log_slope(&out.dts, &out.errors);
    Ok(out)
}

/// Section 3, energy: one `dt` of the free motion, [`DynamicsSettings::substeps`]
/// substeps per sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyRow {
    /// The control sample, in s.
    pub dt: f64,
    /// Largest `(E(q_n, q̇_n) − E0)/E0` over the run (relative; > 0 is a gain).
    pub peak_gain: f64,
    /// When it occurred, in s.
    pub peak_time: f64,
    /// Largest relative gain of the half-substep-consistent measure
    /// `E(q_n − δ/2·q̇_n, q̇_n)`, `δ = dt/k` (with one substep `E((q_{n−1} + q_n)/2, q̇_n)`).
    pub peak_gain_midpoint: f64,
    /// Largest relative gain after the first second.
    pub peak_gain_after_1s: f64,
    /// `(E(T) − E0)/E0` at the end (relative; < 0 is a loss).
    pub final_change: f64,
}

/// Section 3, energy: free motion (gravity off, no torque) over the ladder.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyDrift {
    /// Start joint angles, in rad.
    pub q0: Vector2<f64>,
    /// Start joint velocities, in rad/s.
    pub qd0: Vector2<f64>,
    /// Start energy `½ q̇ᵀMq̇`, in J.
    pub e0: f64,
    /// Length of the run, in s.
    pub duration: f64,
    /// Engine substeps per sample (count).
    pub substeps: usize,
    /// One row per `dt` of the ladder.
    pub rows: Vec<EnergyRow>,
}

/// Section 3, energy: runs the free motion at each `dt` of the ladder.
pub fn energy_drift(
    robot: &Robot,
    settings: &DynamicsSettings,
) -> Result<EnergyDrift, DynamicsError> {
    settings.validate()?;
    let (q0, qd0) = (settings.energy_q, settings.energy_qd);
    let energy = |q: &Vector2<f64>, qd: &Vector2<f64>| robot.energy(q, qd, 0.0);
    let e0 = energy(&q0, &qd0);
    let mut rows = Vec::new();
    for &dt in &settings.ladder {
        let steps = (settings.energy_duration / dt).round().max(1.0) as usize;
        let mut engine = Engine::new(robot, &[], q0, dt, 0.0)?.with_substeps(settings.substeps)?;
        engine.set_state(&q0, &qd0);
        let mut row = EnergyRow {
            dt,
            peak_gain: f64::NEG_INFINITY,
            peak_time: 0.0,
            peak_gain_midpoint: f64::NEG_INFINITY,
            peak_gain_after_1s: f64::NEG_INFINITY,
            final_change: 0.0,
        };
        // The last substep's chord: q_n − q_(n−1/k) = δ·q̇_n with δ = dt/k.
        let delta = dt / settings.substeps as f64;
        for n in 1..=steps {
            engine.step(&Vector2::zeros());
            let (q, qd) = (engine.q(), engine.qd());
            let t = n as f64 * dt;
            let gain = (energy(&q, &qd) - e0) / e0;
            if gain > row.peak_gain {
                row.peak_gain = gain;
                row.peak_time = t;
            }
            let mid = (energy(&(q - 0.5 * delta * qd), &qd) - e0) / e0;
            row.peak_gain_midpoint = row.peak_gain_midpoint.max(mid);
            if t > 1.0 {
                row.peak_gain_after_1s = row.peak_gain_after_1s.max(gain);
            }
            row.final_change = gain;
        }
        rows.push(row);
    }
    Ok(EnergyDrift {
        q0,
        qd0,
        e0,
        duration: settings.energy_duration,
        substeps: settings.substeps,
        rows,
    })
}

/// Section 4: one scenario run with a wrong estimated model.
#[derive(Clone, Debug, PartialEq)]
pub struct MismatchRow {
    /// The scenario's name.
    pub scenario: String,
    /// The scale of the estimated masses and inertias (1 = exact).
    pub scale: f64,
    /// How the run ended.
    pub outcome: Outcome,
    /// Distance from the final position to the target, in m.
    pub final_error: f64,
    /// Distance from the final position to the goal (the stop point when blocked), in m.
    pub goal_error: f64,
    /// Final end-effector speed, in m/s.
    pub final_speed: f64,
    /// Largest distance between the planned and the actual position, in m.
    pub peak_tracking_error: f64,
    /// Smallest arm–obstacle clearance over the run, in m (∞ without obstacles).
    pub min_clearance: f64,
    /// Number of control samples with an engine contact.
    pub contact_steps: usize,
}

/// Section 4: runs every scenario with every scale of the estimated model.
pub fn mismatch(scenarios: &[Scenario], scales: &[f64]) -> Result<Vec<MismatchRow>, DynamicsError> {
    if !scales.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(DynamicsError::Setting {
            name: "mismatch_scales",
            message: "each must be finite and > 0".into(),
        });
    }
    let mut rows = Vec::with_capacity(scenarios.len() * scales.len());
    for s in scenarios {
        for &scale in scales {
            let mut scenario = s.clone();
            scenario.mass_scale = scale;
            scenario.inertia_scale = scale;
            let e = episode::run(&scenario).map_err(|error| DynamicsError::Episode {
                scenario: s.name.clone(),
                error,
            })?;
            rows.push(MismatchRow {
                scenario: s.name.clone(),
                scale,
                outcome: e.outcome,
                final_error: e.final_error,
                goal_error: e.goal_error,
                final_speed: e.final_speed,
                peak_tracking_error: e.peak_tracking_error,
                min_clearance: e.min_clearance,
                contact_steps: e.contact_steps,
            });
        }
    }
    Ok(rows)
}

/// A single state on request (`trajred dynamics --state … --torque …`), SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct SingleState {
    /// The arm.
    pub robot: Robot,
    /// The state and torques.
    pub state: State,
    /// Gravity along −y, in m/s².
    pub gravity: f64,
    /// The engine step, in s (one substep).
    pub dt: f64,
    /// Analytic `M(q)`, in kg·m².
    pub mass_matrix: Matrix2<f64>,
    /// Analytic `b(q, q̇)`, in N·m.
    pub bias: Vector2<f64>,
    /// Analytic `g(q)`, in N·m.
    pub gravity_torque: Vector2<f64>,
    /// Analytic `q̈ = M⁻¹(Γ − b − g)`, in rad/s².
    pub qdd_analytic: Vector2<f64>,
    /// The engine's `q̈` of one step of `dt`, in rad/s².
    pub qdd_engine: Vector2<f64>,
    /// The scheme's prediction of `qdd_engine`, `(M + dt·C_R)⁻¹(Γ − b − g)`, in rad/s².
    pub qdd_scheme: Vector2<f64>,
}

/// Evaluates one state: the analytic terms and both accelerations.
pub fn single_state(
    robot: &Robot,
    state: &State,
    gravity: f64,
    dt: f64,
) -> Result<SingleState, DynamicsError> {
    let (q, qd, tau) = (&state.q, &state.qd, &state.tau);
    if !(q
        .iter()
        .chain(qd.iter())
        .chain(tau.iter())
        .all(|x| x.is_finite()))
    {
        return Err(DynamicsError::Setting {
            name: "state",
            message: "angles, velocities and torques must be finite".into(),
        });
    }
    Ok(SingleState {
        robot: *robot,
        state: *state,
        gravity,
        dt,
        mass_matrix: robot.mass_matrix(q),
        bias: robot.bias(q, qd),
        gravity_torque: robot.gravity(q, gravity),
        qdd_analytic: robot.forward_dynamics(q, qd, tau, gravity),
        qdd_engine: engine_acceleration(robot, state, gravity, dt)?,
        qdd_scheme: scheme_acceleration(robot, q, qd, tau, gravity, dt),
    })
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
