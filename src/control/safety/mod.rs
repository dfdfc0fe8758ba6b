//! The safety filter: a second-order (exponential) control barrier on every
//! link–obstacle clearance, between the learned command `ν` and the torque.
//!
//! # The barrier
//!
//! For a link–obstacle pair with exact signed clearance `d(q)` (parry, see
//! [`crate::geometry::clearance`]) the barrier function is `h = d − d_s`, with `d_s` the safety
//! distance. `h` has relative degree two in the task-space command, so the filter asks
//! for the exponential barrier condition
//!
//! ```text
//! ḧ + k₁ ḣ + k₀ h ≥ 0,     k₁ = p₁ + p₂,  k₀ = p₁ p₂,  p₁, p₂ > 0 real.        (B1)
//! ```
//!
//! If it holds at all times and `ḣ(0) + p₁ h(0) ≥ 0`, `h(0) ≥ 0`, then
//! `h₁ = ḣ + p₁ h ≥ 0` (since `ḣ₁ + p₂ h₁ ≥ 0`) and so `h ≥ 0`: the clearance never goes
//! below `d_s`. Real poles are required (`k₁² ≥ 4 k₀`), or `h` could ring below zero.
//!
//! # The clearance's acceleration, in the command
//!
//! With `∇d = ∂d/∂q = −nᵀ J_p(q)` ([`ArmClearance::gradient`]), along the motion
//!
//! ```text
//! ḋ = ∇d · q̇,
//! d̈ = ∇d · q̈ + q̇ᵀ ∇²d q̇.                                                      (B2)
//! ```
//!
//! Operational space control (eqs. 2–4) with the controller's model makes the tip
//! acceleration `ν`, i.e. `q̈ = J⁻¹ (ν − J̇ q̇)` with `J` the end-effector Jacobian and
//! `J̇q̇` its velocity-product term ([`Robot::jacobian_dot_qdot`]). So (B2) is affine in
//! `ν`:
//!
//! ```text
//! d̈ = aᵀ ν + c,    a = J⁻ᵀ ∇d,    c = q̇ᵀ ∇²d q̇ − aᵀ J̇ q̇.                     (B3)
//! ```
//!
//! The quadratic term `q̇ᵀ∇²d q̇` is the rate of change of `∇d · q̇` along `q + t q̇`.
//! Written out it is `−nᵀ J̇_p q̇` — the velocity-product acceleration of the witness
//! point as a point fixed to its link (for link 1, `−q̇₁² (p − base)`; for link 2,
//! `−q̇₁² (elbow − base) − (q̇₁ + q̇₂)² (p − elbow)`) — plus the terms that come from
//! the normal turning and the witness points sliding over curved surfaces. The latter
//! are not small: a link's round end cap sliding past a flat face has `d̈ = −nᵀ c̈` for
//! the cap's centre `c`, which differs from the witness point's own term by
//! `(q̇₁ + q̇₂)² r`, and a link passing a ball gains `|v_t|²/ρ` from the tangential
//! speed. Rather than a case for every shape pair, the filter takes the whole term as a
//! central difference of the exact gradient along the motion,
//!
//! ```text
//! q̇ᵀ ∇²d q̇ ≈ [∇d(q + ε q̇) − ∇d(q − ε q̇)] · q̇ / (2ε),    ε = h (one sample),   (B4)
//! ```
//!
//! which is exact to `O(ε²)` wherever `d` is twice differentiable (tests compare it
//! with second differences of `d` itself and with the engine).
//!
//! # Activation
//!
//! A pair is *active* (constrained) when it is within the activation distance `d_a`,
//! or closing fast enough that it soon would need the barrier:
//!
//! ```text
//! d ≤ d_a   or   h ≤ h_a + max(0, −ḋ)/p₁,    h_a = d_a − d_s.                     (B5)
//! ```
//!
//! At the moment a pair becomes active, `ḣ + p₁ h ≥ p₁ h_a > 0` whatever its closing
//! speed, which is the invariance condition above: a pair is never taken on too late.
//! (With a fixed activation distance alone, a link closing at 2.3 m/s — a plan that
//! swings the arm through an obstacle — is taken on 6 mm above `d_s`, too late to stop
//! it with any finite acceleration the sampling can resolve.) Pairs are looked for
//! within `d_a + v̄/p₁`, with `v̄` a bound on the speed of any point of the arm.
//!
//! # The filter
//!
//! Every active pair gives one half-plane of (B1) with (B3) in the command:
//!
//! ```text
//! aᵢᵀ ν ≥ bᵢ,    bᵢ = −cᵢ − k₁ ḋᵢ − k₀ (dᵢ − d_s),
//! ```
//!
//! and the filter returns the least change of the learned command that meets them all,
//! `ν = argmin ‖ν − ν_cmd‖²` ([`project`]). The minimiser of a distance to a point
//! over a convex polygon is the point itself, its projection on one edge line or a
//! vertex (two edge lines), so the problem in ℝ² is solved exactly by checking the
//! unconstrained point, every single-constraint projection and every pair intersection
//! and keeping the feasible one closest to `ν_cmd`. If no `ν` meets every half-plane
//! (two obstacles pinching the arm from opposite sides), the filter takes the
//! candidate with the smallest worst violation and says so.
//!
//! **It never acts on motion that is clear.** A half-plane that `ν_cmd` already meets
//! changes nothing, and pairs that are neither within `d_a` nor closing fast are not
//! constrained at all, so the command passes through bit for bit unless the arm is
//! about to break (B1). For motion clear by the planner's 1 cm margin, (B1) asks for
//! `ḧ ≥ k₁ v − k₀ h`, below zero for closing speeds `v` under `k₀ h / k₁ = 0.4 m/s` at
//! `h = 8 mm` (the tip's peak speed in the built-in scenarios is about 0.6 m/s, mostly
//! along the path, not towards an obstacle).
//!
//! # The step actually taken: a sampled-data barrier
//!
//! (B1) is a continuous-time condition on the task-space double integrator; the arm
//! is sampled (the command is held for `h`) and its joints map to the tip nonlinearly.
//! At high joint speed the two differ by more than the margin (fuzz scene 542 of seed
//! 101: elbow at 35 rad/s, the filter changed `ν` by 28,000 m/s², 34.7 kN·m, and link
//! 2 went 6 mm into the ball). So every pair also gets a condition on the sample that
//! is integrated, in joint space, with the controller's model `q̈ = J⁻¹(ν − J̇q̇)`:
//!
//! ```text
//! q_f = q + h q̇,  d⁺ ≈ d(q_f) + ½h² ∇d(q_f)·q̈,  ḋ⁺ ≈ ∇d(q_f)·(q̇ + h q̈)          (S1)
//! d⁺ − d_s + k · min(0, ḋ⁺) ≥ min(0, d − d_s),  k = ‖q̇⁺‖∞ / (2 β q̈̄)             (S2)
//! ```
//!
//! (S2) asks that after the sample the arm can still **stop**: every joint run down
//! along `−q̇⁺` at `β q̈̄` ([`BRAKING_SHARE`] `β` of the bound) loses `k·|ḋ⁺|` of every
//! clearance, the same stop for every pair, so the pairs never count on the same
//! joint in opposite directions (with a per-pair braking budget, scene 542 was pinched
//! between links 1 and 2). Its closing term grows with the closing speed and with the
//! fastest joint (`‖q̇⁺‖∞ ≤ ‖q̇‖∞ + h q̈̄`), which is the activation growing with speed;
//! every pair is checked. An arm already inside `d_s` is asked not to get closer; the
//! way back out is (B1)'s. The left side is increasing and piecewise linear in
//! `u = ∇d(q_f)·q̈`, so (S2) is `u ≥ u_min` ([`least_push`]), one half-plane in `ν`
//! (S3). A moving obstacle enters with its predicted displacement over the sample,
//! `h w + ½h²α`, less the margin `½h²ā` (S4), and with nothing after the sample:
//!
//! ```text
//! d⁺ = d(q_f, c + h w + ½h²α) − ½h²ā,    the stop's term k·min(0, ∇d(q_f)·q̇⁺) only.   (S4)
//! ```
//!
//! **Why not the obstacle's closing over the stop.** The stop is a certificate against
//! what the *arm* does: a stopped arm is safe from a still obstacle. It is none
//! against one that keeps coming — after the stop the obstacle closes on, so counting
//! its closing `2k·n·w` over the stop's `2k` (2–10 ms for joints at 0–4 rad/s) proved
//! nothing and asked the arm to make up, *within one sample*, a gap the obstacle would
//! close only later (a half-plane `u ≥ −2H/h²` once `H < 2k|n·w|`, hundreds of m/s²).
//! That is what it did: `trajred compare --quick` (b) missed 1 of 3 and the filter's
//! energy in (a) rose from 7.5k to 35.5k m²/s³; the stress run's `orbit` missed by
//! 1.03 mm with 175 N·m instead of reaching with 22.8 N·m. The obstacle's closing after
//! the sample is (B8)'s, whose activation (B5) grows with the *relative* closing speed,
//! so the pair is taken on at `h ≤ h_a + |ḣ|/p₁` and decelerated at the barrier's own
//! rate, not in one sample.
//!
//! **The bound.** When the filter acts its command keeps `|q̈₁|, |q̈₂| ≤ q̈̄`
//! ([`SafetySettings::joint_accel_max`], default [`DEFAULT_JOINT_ACCEL_MAX`] =
//! 1000 rad/s², about 2.5 kN·m on the default arm), four more half-planes in `ν`, and
//! the controller turns it into `Γ = M q̈ + b + g` at the mid-sample state (the joint
//! accelerations the barrier was written for; operational space control at the
//! mid-sample pose gives others near a singularity). The filter projects `ν_cmd` on
//! (B1) ∩ (S3) ∩ bound; if that is empty, on (S3) ∩ bound; if that is empty too it
//! brakes at the bound's corner that opens the tightest pair most and reports the
//! sample infeasible (`filter_infeasible_steps`).
//!
//! # Moving obstacles: a time-varying barrier
//!
//! When obstacle `k` moves, its clearance is `d(q, c)` with `c(t)` the obstacle's
//! centre (translation only). Moving the obstacle along the unit normal `n` (from the
//! link towards the obstacle) opens the gap one for one, so `∂d/∂c = nᵀ`, and along the
//! motion, with the obstacle's velocity `w = ċ` and acceleration `α = c̈`,
//!
//! ```text
//! ḣ = ∇d · q̇ + n · w,                                                          (B6)
//! ḧ = aᵀν − aᵀJ̇q̇ + D² + n · α,
//! D² = d/dτ [∇d(q + τq̇, c + τw) · q̇ + n(q + τq̇, c + τw) · w] at τ = 0
//!    ≈ [(∇d⁺·q̇ + n⁺·w) − (∇d⁻·q̇ + n⁻·w)] / (2ε),                               (B7)
//! ```
//!
//! `⁺`/`⁻` at `(q ± εq̇, c ± εw)`: the quadratic term of (B4) differenced along the joint
//! *and* the obstacle motion, which adds the cross term `2q̇ᵀ∂²d/∂q∂c w` and
//! `wᵀ∂²d/∂c² w` (the normal turning as the obstacle slides past) to `q̇ᵀ∇²d q̇`. The
//! shifted pair is the pair of the arm shifted by `∓εw` (translation invariance,
//! [`ArmClearance::pair_shifted`]).
//!
//! The controller knows `w` by measurement and `α` only as the prediction has it
//! ([`crate::geometry::motion::Prediction`]: the true one when `known`, 0 otherwise).
//! The rest, `n · (α − α_pred) ≥ −ā`, is the **margin**: with a bound `ā` on the
//! acceleration the prediction leaves out (for `frozen` and `constant_velocity`, the
//! motion model's peak acceleration, `A(2π/T)²` for a sinusoid, 0 for a constant
//! velocity; 0 for `known`), the filter asks (B1) of the worst case:
//!
//! ```text
//! aᵀν ≥ b,   b = −(D² − aᵀJ̇q̇ + n·α_pred − ā) − k₁ ḣ − k₀ h.                        (B8)
//! ```
//!
//! Then the true `ḧ` is at least what (B1) needs, and the invariance argument above
//! holds as for a still obstacle. **Activation** (B5) takes the relative closing speed
//! `−ḣ` of (B6), so an arm at rest is protected from an obstacle approaching it (its
//! `∇d · q̇` is zero; `n · w` is not), and the pairs are looked for within
//! `d_a + (v̄ + max |w|)/p₁`. What (B8) does not cover: an obstacle that *appears* (or
//! jumps, a velocity step at a waypoint) already inside `h ≤ h_a + |ḣ|/p₁`: no bounded
//! command can undo a closing speed the sampling never saw coming; such runs count
//! their contacts (`tests/moving.rs`). A still obstacle (`w = α = 0`, `ā = 0`) takes
//! exactly the static path, bit for bit.
//!
//! # Default gains
//!
//! A double pole `p₁ = p₂ = 300 1/s` (`k₁ = 600 1/s`, `k₀ = 9·10⁴ 1/s²`; at samples
//! longer than 1 ms, `p = 0.3/h`): `p·h = 0.3` at
//! the 1 kHz sampling (the check allows up to `0.5/h`; the engine runs 16 substeps per
//! sample, so the arm follows the held command closely) and fifteen times faster than
//! the default tracking loop (`√K_p = 20 rad/s`; the paper's `K = 50` pair has poles at
//! 1 and 49 1/s), so the barrier wins when it acts.
//!
//! **Why so fast: a plan that keeps its margin must pass.** Along a planned pass with
//! clearance `d = d_min + ½ a t²` near its closest point (`a = d̈ > 0`, `h₀ = d_min − d_s`),
//! (B1) reads `a + k₁ a t + k₀ (h₀ + ½ a t²) ≥ 0`, least at `t = −k₁/k₀`, where it is
//! `a (1 − k₁²/2k₀) + k₀ h₀ ≥ 0`. For a double pole (`k₁² = 4k₀`, the best ratio for a
//! given `k₀`) that is `d̈ ≤ k₀ h₀ = p² h₀`. A plan at the 1 cm margin has `h₀ = 8 mm`:
//! at 100 1/s, (B1) rejects passes curving faster than 80 m/s², at 300 1/s than
//! 720 m/s². A link passing a corner at distance `r` with speed `v` has `d̈ ≈ v²/r`: at
//! 1 cm that is 0.9 m/s against 2.7 m/s. Fast motions of random scenes (`trajred fuzz`:
//! 0.3 s for 50 cm, past cuboid and polygon corners) reach 2–3 m/s, and with 100 1/s the
//! filter braked plans that kept their margin (in 16 and 8 runs of `trajred fuzz
//! --count 500` with seeds 1 and 2), so that 8 and 3 of them ended 1–5 mm short or
//! missed a via point. At 300 1/s it acted in none, and none missed.
//!
//! **What it costs.** `k₀` multiplies the *measured* clearance: sensor noise of
//! σ = 10⁻⁴ rad (about 0.3 mm at the tip) becomes `k₀ · 0.3 mm` = 27 m/s² of command
//! noise while a pair is constrained (3 m/s² at 100 1/s). With plans that keep their
//! margin (the global route and the least-effort objective) the filter rarely holds an
//! arm, and the sweeps in every stress mode (nominal, noise σ_q = 10⁻⁴ rad and
//! σ_q̇ = 10⁻³ rad/s, masses and inertias × 0.8, the paper's schedule) gave the same
//! counts with either pole and no contact.
//!
//! `d_s = 2 mm`, below which the sampling, sensor noise and model error still leave a
//! margin to contact; `d_a = 8 mm`, below the planner's 1 cm margin, so a plan that
//! keeps its margin is left alone.
//!
//! The filter allocates nothing per step: its constraint list is sized for every pair
//! when it is built.

use crate::geometry::clearance::{ArmClearance, PairClearance};
use crate::model::arm::Robot;
use nalgebra::{Matrix2, Vector2};

mod chain;
mod ldp;
mod qp;
mod step;
pub use chain::{ChainFilterReport, ChainSafetyFilter};
pub use ldp::{least_distance, HalfSpace};
pub use qp::{project, Constraint, Projection};
pub use step::{least_push, stop_half_time, JointMap, BRAKING_SHARE};

/// The command bound's half-planes at the head of the constraint list.
const BOUND: usize = 4;

/// Distance range asked of parry for the differenced gradients of (B4), in m: any pair
/// near enough to be constrained is well within it.
const FAR: f64 = 1.0e3;

/// Settings of the safety filter. Checked by the scenario parser
/// ([`SafetySettings::check`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetySettings {
    /// Whether the filter acts at all.
    pub enabled: bool,
    /// Safety distance `d_s` that every clearance is kept above, in m.
    pub distance: f64,
    /// Activation distance `d_a`: only pairs at most this close are constrained, in m.
    pub activation: f64,
    /// Velocity gain `k₁` of (B1), in 1/s.
    pub k1: f64,
    /// Position gain `k₀` of (B1), in 1/s².
    pub k0: f64,
    /// Bound `q̈̄` on each joint's acceleration under the command the filter puts out
    /// when it acts, `|q̈₁|, |q̈₂| ≤ q̈̄` with `q̈ = J⁻¹(ν − J̇q̇)` of the controller's
    /// model, in rad/s² (scenario key `safety_joint_accel_max_radps2`); the
    /// sampled-data barrier counts on the clearance deceleration [`BRAKING_SHARE`]` ·
    /// q̈̄ ‖∇d‖₁` after the next sample (module doc, *The step actually taken*).
    pub joint_accel_max: f64,
}

/// The default joint-acceleration bound `q̈̄` of the filter's command, in rad/s²
/// (module doc, *The step actually taken*).
pub const DEFAULT_JOINT_ACCEL_MAX: f64 = 1000.0;

/// The default barrier's double pole, in 1/s, at samples of 1 ms or shorter; see the
/// module doc ("Default gains").
pub const DEFAULT_POLE: f64 = 300.0;

/// The largest `p·h` a default barrier pole takes (`DEFAULT_POLE` at `h` = 1 ms): at
/// longer samples the default pole is `0.3/h`, inside the check's `0.5/h`.
pub const DEFAULT_POLE_PER_SAMPLE: f64 = 0.3;

impl SafetySettings {
    /// The defaults for a control sample of `dt` seconds: a double pole at
    /// `min(DEFAULT_POLE, DEFAULT_POLE_PER_SAMPLE/dt)` (300 1/s at 1 ms, 150 1/s at
    /// 2 ms), so the defaults pass [`SafetySettings::check`] at every sample time.
    ///
    /// ```
    /// use trajred::control::safety::SafetySettings;
    /// let s = SafetySettings::for_sample(0.002);
    /// assert_eq!((s.k1, s.k0), (300.0, 22500.0));
    /// assert!(s.check(0.002).is_ok());
    /// assert_eq!(SafetySettings::for_sample(0.001), SafetySettings::default());
    /// ```
    pub fn for_sample(dt: f64) -> Self {
        let p = DEFAULT_POLE.min(DEFAULT_POLE_PER_SAMPLE / dt);
        Self {
            k1: 2.0 * p,
            k0: p * p,
            ..Self::default()
        }
    }
}

impl Default for SafetySettings {
    /// On; `d_s` = 2 mm, `d_a` = 8 mm, a double pole at [`DEFAULT_POLE`] = 300 1/s
    /// (`k₁` = 600 1/s, `k₀` = 9·10⁴ 1/s²), for samples of 1 ms or shorter
    /// ([`SafetySettings::for_sample`] gives the defaults at longer ones). See the
    /// module doc for why.
    fn default() -> Self {
        Self {
            enabled: true,
            distance: 0.002,
            activation: 0.008,
            k1: 2.0 * DEFAULT_POLE,
            k0: DEFAULT_POLE * DEFAULT_POLE,
            joint_accel_max: DEFAULT_JOINT_ACCEL_MAX,
        }
    }
}

/// Why a set of safety settings cannot be used: the setting's name (as in scenario
/// files) and what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct SafetyError {
    /// The offending setting, as a `[controller]` key.
    pub key: &'static str,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl SafetySettings {
    /// True when a pair at clearance `d` (m) closing at `−ḋ` (m/s) is constrained by
    /// (B1) (module doc, *Activation*, (B5)): `d ≤ d_a`, or `h ≤ h_a + max(0, −ḋ)/p₁`.
    pub fn is_active(&self, d: f64, d_dot: f64) -> bool {
        let (p1, _) = self.poles();
        d <= self.activation
            || d - self.distance <= self.activation - self.distance + (-d_dot).max(0.0) / p1
    }

    /// The barrier's poles `(p₁, p₂)`, in 1/s (`p₁ ≤ p₂`; NaN when complex).
    pub fn poles(&self) -> (f64, f64) {
        let disc = (self.k1 * self.k1 - 4.0 * self.k0).sqrt();
        (0.5 * (self.k1 - disc), 0.5 * (self.k1 + disc))
    }

    /// Checks the settings for a control sample `dt` (s): `0 < d_s < d_a`, `k₁, k₀, ν̄ > 0`,
    /// real poles (`k₁² ≥ 4k₀`) and a fastest pole `p₂ ≤ 0.5/dt` (a barrier faster than
    /// that is not resolved by the sampling).
    ///
    /// ```
    /// use trajred::control::safety::SafetySettings;
    /// assert!(SafetySettings::default().check(0.001).is_ok());
    /// let ringing = SafetySettings { k1: 10.0, k0: 1.0e4, ..SafetySettings::default() };
    /// assert_eq!(ringing.check(0.001).unwrap_err().key, "safety_k0_per_s2");
    /// ```
    pub fn check(&self, dt: f64) -> Result<(), SafetyError> {
        let err = |key, message: String| Err(SafetyError { key, message });
        let finite_pos = |x: f64| x.is_finite() && x > 0.0;
        if !finite_pos(self.distance) {
            return err(
                "safety_distance_m",
                format!("{} must be > 0", self.distance),
            );
        }
        if !(self.activation.is_finite() && self.activation > self.distance) {
            return err(
                "safety_activation_m",
                format!(
                    "{} must be > safety_distance_m = {}",
                    self.activation, self.distance
                ),
            );
        }
        if !finite_pos(self.k1) {
            return err("safety_k1_per_s", format!("{} must be > 0", self.k1));
        }
        if !finite_pos(self.k0) {
            return err("safety_k0_per_s2", format!("{} must be > 0", self.k0));
        }
        if !finite_pos(self.joint_accel_max) {
            return err(
                "safety_joint_accel_max_radps2",
                format!("{} must be > 0", self.joint_accel_max),
            );
        }
        if self.k1 * self.k1 < 4.0 * self.k0 {
            return err(
                "safety_k0_per_s2",
                format!(
                    "{} gives complex barrier poles; needs k1² ≥ 4·k0, i.e. at most {} for safety_k1_per_s = {}",
                    self.k0,
                    self.k1 * self.k1 / 4.0,
                    self.k1
                ),
            );
        }
        let (_, fast) = self.poles();
        if fast * dt > 0.5 {
            return err(
                "safety_k1_per_s",
                format!(
                    "the barrier's fastest pole {fast:.1} 1/s is too fast for dt_s = {dt} s; \
                     at most 0.5/dt_s = {} 1/s",
                    0.5 / dt
                ),
            );
        }
        Ok(())
    }
}

/// What the filter did at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilterReport {
    /// The command was changed.
    pub active: bool,
    /// `‖ν − ν_cmd‖`, in m/s².
    pub change: f64,
    /// Pairs within the activation distance (constraints considered).
    pub constraints: usize,
    /// No command met every constraint (the least-violating one was taken).
    pub infeasible: bool,
    /// The pair `(link, obstacle)` of the tightest constraint when active.
    pub pair: Option<(usize, usize)>,
}

/// The safety filter's working memory (one per controller).
#[derive(Clone, Debug)]
pub struct SafetyFilter {
    settings: SafetySettings,
    /// Difference step `ε` of (B4), in s.
    epsilon: f64,
    /// The bound's four half-planes, the sampled-data barriers, then (B1)'s.
    constraints: Vec<Constraint>,
    /// The sampled-data barriers in `constraints`.
    sampled: usize,
    /// The controller's model of `q̈` at the last call.
    map: JointMap,
    /// (B1)'s half-planes while they are gathered.
    smooth: Vec<Constraint>,
    /// Per obstacle, its motion as the filter assumes it (B6); empty while every
    /// obstacle stands still.
    motion: Vec<ObstacleKinematics>,
    /// The largest obstacle speed in `motion`, in m/s.
    fastest: f64,
}

/// An obstacle's motion as the filter uses it (module doc, (B6)–(B8)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleKinematics {
    /// Measured velocity `w` of its centre, in m/s.
    pub velocity: Vector2<f64>,
    /// Predicted acceleration `α`, in m/s².
    pub acceleration: Vector2<f64>,
    /// Bound `ā` on the acceleration the prediction leaves out, in m/s².
    pub unpredicted: f64,
}

impl ObstacleKinematics {
    fn is_still(&self) -> bool {
        self.velocity == Vector2::zeros()
            && self.acceleration == Vector2::zeros()
            && self.unpredicted == 0.0
    }
}

impl SafetyFilter {
    /// A filter for `pairs` link–obstacle pairs (two per obstacle), with the quadratic
    /// term of (B4) differenced over `epsilon` (s; the control sample `h`).
    pub fn new(settings: SafetySettings, pairs: usize, epsilon: f64) -> Self {
        Self {
            settings,
            epsilon,
            constraints: Vec::with_capacity(BOUND + 2 * pairs),
            sampled: 0,
            map: JointMap {
                j: Matrix2::identity(),
                j_inv: Matrix2::identity(),
                jdqd: Vector2::zeros(),
            },
            smooth: Vec::with_capacity(pairs),
            motion: Vec::new(),
            fastest: 0.0,
        }
    }

    /// Sizes the per-obstacle motion for `obstacles` obstacles (all still), once at
    /// set-up, so that [`SafetyFilter::set_motion`] allocates nothing.
    pub fn with_moving_obstacles(mut self, obstacles: usize) -> Self {
        self.motion = vec![ObstacleKinematics::default(); obstacles];
        self
    }

    /// Sets obstacle `k`'s motion as the filter should assume it from now on (ignored
    /// unless [`SafetyFilter::with_moving_obstacles`] sized it). Allocates nothing.
    pub fn set_motion(&mut self, k: usize, m: ObstacleKinematics) {
        if let Some(slot) = self.motion.get_mut(k) {
            *slot = m;
        }
        self.fastest = self
            .motion
            .iter()
            .map(|m| m.velocity.norm())
            .fold(0.0, f64::max);
    }

    /// Obstacle `k`'s motion as the filter assumes it (still when not set).
    fn motion_of(&self, k: usize) -> ObstacleKinematics {
        self.motion.get(k).copied().unwrap_or_default()
    }

    /// The settings in use.
    pub fn settings(&self) -> &SafetySettings {
        &self.settings
    }

    /// The barrier constraints of the last call to [`SafetyFilter::filter`]: the
    /// sampled-data ones (S1)–(S4), then (B1)'s.
    pub fn constraints(&self) -> &[Constraint] {
        &self.constraints[BOUND.min(self.constraints.len())..]
    }

    /// The half-plane of (B1) for one pair at `(q, q̇)` whose gradient `∇d` is `grad`
    /// (m/rad), or `None` where the end-effector Jacobian is singular.
    pub fn constraint(
        &self,
        clearance: &ArmClearance,
        pair: &PairClearance,
        grad: &Vector2<f64>,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Option<Constraint> {
        let robot: &Robot = clearance.robot();
        let s = &self.settings;
        let j_inv = robot.jacobian(q).try_inverse()?;
        let a = j_inv.transpose() * grad;
        let m = self.motion_of(pair.obstacle);
        if !m.is_still() {
            return self.moving_constraint(clearance, pair, grad, q, qd, &m, a);
        }
        let d_dot = grad.dot(qd);
        // (B4): the quadratic term from the gradient at q ± ε q̇.
        let curvature = if qd.norm_squared() > 0.0 {
            let e = self.epsilon;
            let at = |sign: f64| {
                let qe = q + sign * e * qd;
                clearance
                    .pair(pair.link, pair.obstacle, &qe, FAR)
                    .map(|p| clearance.gradient(&p, &qe))
            };
            match (at(1.0), at(-1.0)) {
                (Some(gp), Some(gm)) => (gp - gm).dot(qd) / (2.0 * e),
                _ => 0.0,
            }
        } else {
            0.0
        };
        let c = curvature - a.dot(&robot.jacobian_dot_qdot(q, qd));
        let b = -c - s.k1 * d_dot - s.k0 * (pair.distance - s.distance);
        Some(Constraint {
            a,
            b,
            link: pair.link,
            obstacle: pair.obstacle,
            distance: pair.distance,
        })
    }

    /// [`SafetyFilter::constraint`] for a pair whose obstacle moves (B6)–(B8): `ḣ`
    /// with the obstacle's velocity, `ḧ` with the quadratic term differenced along the
    /// joint *and* obstacle motion, the predicted acceleration and the margin `ā`.
    #[allow(clippy::too_many_arguments)]
    fn moving_constraint(
        &self,
        clearance: &ArmClearance,
        pair: &PairClearance,
        grad: &Vector2<f64>,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        m: &ObstacleKinematics,
        a: Vector2<f64>,
    ) -> Option<Constraint> {
        let robot: &Robot = clearance.robot();
        let s = &self.settings;
        let w = m.velocity;
        let d_dot = grad.dot(qd) + pair.normal.dot(&w);
        let e = self.epsilon;
        // (B7): ∂/∂t of ∇d·q̇ + n·w along (q + t q̇, c + t w), by a central difference.
        let at = |sign: f64| {
            let qe = q + sign * e * qd;
            let shift = sign * e * w;
            clearance
                .pair_shifted(pair.link, pair.obstacle, &qe, FAR, &shift)
                .map(|p| clearance.gradient(&p, &qe).dot(qd) + p.normal.dot(&w))
        };
        let curvature = match (at(1.0), at(-1.0)) {
            (Some(up), Some(down)) => (up - down) / (2.0 * e),
            _ => 0.0,
        };
        let c = curvature - a.dot(&robot.jacobian_dot_qdot(q, qd))
            + pair.normal.dot(&m.acceleration)
            - m.unpredicted;
        let b = -c - s.k1 * d_dot - s.k0 * (pair.distance - s.distance);
        Some(Constraint {
            a,
            b,
            link: pair.link,
            obstacle: pair.obstacle,
            distance: pair.distance,
        })
    }

    /// True when the pair at clearance `d` (m) closing at `−ḋ` (m/s) is constrained
    /// (module doc, *Activation*): `d ≤ d_a`, or `h ≤ h_a + max(0, −ḋ)/p₁`.
    pub fn is_active(&self, d: f64, d_dot: f64) -> bool {
        self.settings.is_active(d, d_dot)
    }

    /// An upper bound on the speed of any point of the arm at `q̇`, in m/s: a point of
    /// link 2 moves at most `|q̇₁| |p − base| + |q̇₂| |p − elbow|`.
    fn speed_bound(robot: &Robot, qd: &Vector2<f64>) -> f64 {
        let r = robot.links[0].radius.max(robot.links[1].radius);
        qd[0].abs() * (robot.reach() + r) + qd[1].abs() * (robot.links[1].length + r)
    }

    /// The least change of `nu_cmd` (m/s²) that meets (B1) and the sampled-data
    /// barrier (S1)–(S4) for every pair in range at the measured `(q, q̇)`, within the
    /// command bound `ν̄` (module doc, *The filter*), and what was done. Returns
    /// `nu_cmd` unchanged (bit for bit) when no pair is in range, when every barrier is
    /// already met, or when the filter is off. Allocates nothing.
    pub fn filter(
        &mut self,
        clearance: &ArmClearance,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        nu_cmd: &Vector2<f64>,
    ) -> (Vector2<f64>, FilterReport) {
        self.constraints.clear();
        self.smooth.clear();
        if !self.settings.enabled {
            return (*nu_cmd, FilterReport::default());
        }
        self.gather(clearance, q, qd);
        let barriers = &self.constraints[BOUND.min(self.constraints.len())..];
        let mut report = FilterReport {
            constraints: barriers.len(),
            ..FilterReport::default()
        };
        if barriers.is_empty() || qp::meets(nu_cmd, barriers) {
            return (*nu_cmd, report);
        }
        // Everything; else the hard part (bound and sampled barrier); else brake.
        let all = project(nu_cmd, &self.constraints);
        let nu = if all.feasible {
            all.nu
        } else {
            let hard = &self.constraints[..BOUND + self.sampled];
            let p = project(nu_cmd, hard);
            if p.feasible {
                p.nu
            } else {
                report.infeasible = true;
                step::brake(
                    &p.nu,
                    &self.map,
                    self.settings.joint_accel_max,
                    &hard[BOUND..],
                )
            }
        };
        report.active = nu != *nu_cmd;
        report.change = (nu - nu_cmd).norm();
        report.pair = self.constraints[BOUND..]
            .iter()
            .min_by(|x, y| x.slack(&nu).total_cmp(&y.slack(&nu)))
            .map(|c| (c.link, c.obstacle));
        (nu, report)
    }

    /// Fills the constraint list for `(q, q̇)`: the bound's four half-planes, then the
    /// sampled-data barrier of every pair (S1)–(S4), then (B1) of every active pair
    /// (B5). Nothing where the end-effector Jacobian is singular. Allocates nothing.
    fn gather(&mut self, clearance: &ArmClearance, q: &Vector2<f64>, qd: &Vector2<f64>) {
        let robot = clearance.robot();
        let j = robot.jacobian(q);
        let Some(j_inv) = j.try_inverse() else {
            return;
        };
        self.map = JointMap {
            j,
            j_inv,
            jdqd: robot.jacobian_dot_qdot(q, qd),
        };
        let mut list = std::mem::take(&mut self.constraints);
        let mut smooth = std::mem::take(&mut self.smooth);
        list.extend_from_slice(&step::bound(&self.map, self.settings.joint_accel_max));
        let (p1, _) = self.settings.poles();
        let speed = Self::speed_bound(robot, qd);
        let range_b1 = self.settings.activation + (speed + self.fastest) / p1;
        // Every pair gets the sampled-data barrier: its braking distance has no useful
        // bound at any speed (a pair's braking scales with its gradient).
        clearance.for_each_pair_within(q, FAR, |p| {
            let grad = clearance.gradient(p, q);
            if let Some(c) = self.step_constraint(clearance, p, q, qd, &self.map) {
                list.push(c);
            }
            if p.distance > range_b1 {
                return;
            }
            // (B8): the relative closing speed, with the obstacle's own velocity.
            let w = self.motion_of(p.obstacle).velocity;
            let d_dot = if w == Vector2::zeros() {
                grad.dot(qd)
            } else {
                grad.dot(qd) + p.normal.dot(&w)
            };
            if self.is_active(p.distance, d_dot) {
                if let Some(c) = self.constraint(clearance, p, &grad, q, qd) {
                    smooth.push(c);
                }
            }
        });
        self.sampled = list.len() - BOUND;
        list.extend_from_slice(&smooth);
        self.constraints = list;
        self.smooth = smooth;
    }
}
