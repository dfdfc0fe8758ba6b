//! The safety filter of an n-link chain (issue 19, n = 3 to 6), acting on the joint
//! torques: the two-link filter's barrier (B1)–(B5) and sampled-data braking condition
//! (S1)–(S2) of the [module doc](super), written in joint space for every link–obstacle
//! pair of [`ChainClearance`], and the least change of the commanded torque that meets
//! them.
//!
//! # The half-spaces, in the joint accelerations
//!
//! For a pair with exact signed distance `d(q)` and gradient `∇d = ∂d/∂q = −J_pᵀ n`
//! (m/rad, [`ChainClearance::gradient`]), (B2) reads `d̈ = ∇d·q̈ + q̇ᵀ∇²d q̇` with no
//! task-space map in between, so (B1) is one half-space in `q̈`:
//!
//! ```text
//! ∇d·q̈ ≥ −q̇ᵀ∇²d q̇ − k₁ ḋ − k₀ (d − d_s),    ḋ = ∇d·q̇                           (C1)
//! q̇ᵀ∇²d q̇ ≈ [∇d(q + εq̇) − ∇d(q − εq̇)]·q̇ / (2ε),    ε = h                       (C2)
//! ```
//!
//! ((B4)'s central difference of the exact gradient: the witness point's own
//! velocity-product acceleration, the normal turning and the witness point sliding, all
//! at once), for every pair that (B5) activates ([`SafetySettings::is_active`]: `d ≤ d_a`
//! or closing fast). Every pair, active or not, also gets the sampled-data condition
//! over the held sample, integrated in joint space:
//!
//! ```text
//! q_f = q + h q̇,   d⁺ ≈ d(q_f) + ½h² ∇d(q_f)·q̈,   ḋ⁺ ≈ ∇d(q_f)·(q̇ + h q̈)           (C3)
//! d⁺ − d_s + k·min(0, ḋ⁺) ≥ min(0, d − d_s),   k = (‖q̇‖∞ + h q̈̄) / (2β q̈̄)           (C4)
//! ```
//!
//! ((S1)–(S2), the stop after the sample running every joint down at `β q̈̄`,
//! [`stop_half_time`]); it is `∇d(q_f)·q̈ ≥ u_min` ([`least_push`]), one more
//! half-space. When the filter acts, `|q̈ᵢ| ≤ q̈̄` for every joint bounds what it puts
//! out (the two-link bound, `2n` half-spaces; [`SafetySettings::joint_accel_max`]).
//!
//! # In the torque: the controller's model, and the metric of `M̂`
//!
//! The controller's estimated model gives the joint accelerations of a torque at the
//! measured state, `q̈ = M̂⁻¹(Γ − b̂ − ĝ)` (eq. 1), so each half-space in `q̈` is one in
//! `Γ`. Of all torques that meet them, the filter takes the least change of the commanded
//! acceleration `q̈_c = M̂⁻¹(Γ_c − b̂ − ĝ)` in the metric of `M̂`,
//!
//! ```text
//! min (q̈ − q̈_c)ᵀ M̂ (q̈ − q̈_c) = δΓᵀ M̂⁻¹ δΓ,    δΓ = M̂ (q̈ − q̈_c),                 (C5)
//! ```
//!
//! the change of the least kinetic-energy rate (Gauss's principle of least constraint
//! for the filter's own push): a push along a light joint costs less than along a heavy
//! one, and the chain's redundancy is used where it is cheaper than stopping the tip.
//! With `M̂ = LLᵀ` (Cholesky) and `y = Lᵀ(q̈ − q̈_c)`, (C5) is the shortest `y` with
//!
//! ```text
//! (L⁻¹aᵢ)ᵀ y ≥ bᵢ − aᵢ·q̈_c   for every half-space aᵢ·q̈ ≥ bᵢ,     Γ = Γ_c + L y        (C6)
//! ```
//!
//! a least-distance problem of at most 6 unknowns and `2n + 2·(pairs)` half-spaces,
//! solved exactly by a dual active-set method ([`least_distance`]). As for two links
//! the filter meets everything if it can; else the bound and (C4) alone (the hard part);
//! else **least-worst**: the bound held, every (C4) relaxed by the same `s` (m/s² of
//! clearance acceleration), the least `s` that can be met found by bisection (to 2⁻²⁴
//! of the violation of the bound-clipped command) and, at that `s`, the least change
//! (C5); the sample is counted infeasible (`filter_infeasible_steps`). This minimises
//! the worst pair's violation only: the others get what the least change leaves them.
//!
//! **It never acts on motion that is clear.** When `q̈_c` meets every barrier (C1), (C4)
//! (to round-off, as the two-link `meets`), the commanded torque is returned as it is,
//! bit for bit; without obstacles nothing is computed at all.
//!
//! **Torque limits.** With the motors' limits
//! ([`ChainSafetyFilter::with_torque_limits`]) the filter chooses within them: every
//! solve above also holds, for each limited joint,
//!
//! ```text
//! −limitᵢ ≤ Γ_c,i + (L y)ᵢ ≤ limitᵢ                                                  (C7)
//! ```
//!
//! (two half-spaces in `y`, beside the acceleration bound), so a sample whose braking
//! cannot keep the margin within the limits falls to the least-worst answer and is
//! counted infeasible. A command that meets every barrier is returned as it is (the
//! motor then saturates it, in the engine).
//!
//! The filter allocates nothing per step: its pair and half-space lists are sized for
//! every pair when it is built.
//!
//! # Moving obstacles
//!
//! An obstacle that moves ([`ChainSafetyFilter::set_obstacle`]: where it is, its
//! measured velocity `w`, its predicted acceleration `α` and the bound `ā` on what the
//! prediction leaves out, the two-link [`ObstacleKinematics`]) enters as it does the
//! two-link filter's (B6)–(B8) and (S4), in joint space: `ḋ = ∇d·q̇ + n·w` in (C1) and
//! in the activation (the relative closing speed), (C2)'s difference taken along the
//! joint *and* the obstacle motion (`q ± εq̇` with the obstacle at `c ± εw`, the drifted
//! pose's `+½h²α` included), `+ n·α − ā` in (C1)'s right side, and (C3)–(C4) with the
//! obstacle at `c + hw + ½h²α` and `½h²ā` off the gap. An obstacle that does not exist
//! has no pairs. A still obstacle takes the static path, bit for bit.
//!
//! When the bound, (C4) and every (C1) cannot all be met among moving obstacles, (C1)
//! is not dropped (a ball closing faster than the arm can brake has no other barrier
//! until it is within the stop's reach): the bound and (C4) held, every (C1) relaxed by
//! the least common `s` that can be met (bisection, as the least-worst); and when even
//! the bound and (C4) cannot be met, the least-worst relaxes every (C1) and (C4) by the
//! same `s`, so the worst barrier of either kind is made as good as it can be. Two balls
//! closing on one link from both sides (`trajred fuzz --links 3 --moving --seed 1`,
//! scene 129) are then evaded without contact.

use super::ldp::{least_distance, tolerance, HalfSpace};
use super::{least_push, stop_half_time, ObstacleKinematics, SafetySettings};
use crate::geometry::chain::ChainClearance;
use crate::geometry::clearance::GeometryError;
use crate::geometry::obstacle::Obstacle;
use crate::model::chain::{Chain, JointMatrix, JointVector, MAX_LINKS};
use nalgebra::Vector2;

/// Distance range asked of the clearance queries, in m: every pair counts.
const FAR: f64 = 1.0e3;

/// Bisection steps of the least-worst relaxation (module doc, (C6)).
const RELAX_STEPS: usize = 24;

/// What the n-link filter did at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChainFilterReport {
    /// The torque was changed.
    pub active: bool,
    /// `‖Γ − Γ_c‖`, in N·m.
    pub change: f64,
    /// Half-spaces of the barriers considered ((C1) of active pairs and (C4) of all).
    pub constraints: usize,
    /// No torque met every half-space; the least-worst one was taken.
    pub infeasible: bool,
}

/// One pair's clearance and gradient at the poses the filter looks at.
#[derive(Clone, Copy, Debug, Default)]
struct PairState {
    /// `d` (m) and `∇d` (m/rad) at `q`, at `q_f = q + hq̇` (which is also (C2)'s
    /// `q + εq̇`, `ε = h`) and at `q − εq̇`, with the unit normal `n` there.
    at: [Option<(f64, JointVector, Vector2<f64>)>; 3],
}

/// An obstacle as the filter takes it at one sample (module doc, *Moving obstacles*).
#[derive(Clone, Copy, Debug, Default)]
struct Placed {
    /// Its displacement from its reference centre, in m; `None` when it does not exist.
    offset: Option<Vector2<f64>>,
    /// Its motion as the filter assumes it.
    kinematics: ObstacleKinematics,
}

/// The poses of [`PairState::at`].
const NOW: usize = 0;
const DRIFTED: usize = 1;
const BEHIND: usize = 2;

/// The safety filter of an n-link chain (module doc): its settings, the controller's
/// estimated chain and gravity, the clearance queries and its working memory.
#[derive(Clone, Debug)]
pub struct ChainSafetyFilter {
    settings: SafetySettings,
    estimate: Chain,
    gravity: f64,
    /// The control sample `h` (and the difference step `ε` of (C2)), in s.
    h: f64,
    clearance: ChainClearance,
    /// Per pair (index `obstacle · n + link`).
    pairs: Vec<PairState>,
    /// (C4) of every pair, in `q̈`.
    sampled: Vec<HalfSpace>,
    /// (C1) of every active pair, in `q̈`.
    smooth: Vec<HalfSpace>,
    /// The half-spaces of (C6) in `y`, as handed to [`least_distance`].
    qp: Vec<HalfSpace>,
    /// Per obstacle, where it is and how it moves; empty while every obstacle stands
    /// still ([`ChainSafetyFilter::with_moving_obstacles`]).
    placed: Vec<Placed>,
    /// Per joint, the motor's torque limit, in N·m (`None`: none; module doc (C7)).
    torque_limits: [Option<f64>; MAX_LINKS],
    /// The commanded torque of the sample being filtered, in N·m.
    command: JointVector,
}

impl ChainSafetyFilter {
    /// A filter with `settings` for the controller's estimated chain `estimate` under
    /// its estimated gravity `gravity` (m/s², along −y) against `obstacles`, for
    /// torques held over `h` s. Errors: an obstacle without exact clearance geometry.
    pub fn new(
        settings: SafetySettings,
        estimate: &Chain,
        gravity: f64,
        h: f64,
        obstacles: &[Obstacle],
    ) -> Result<Self, GeometryError> {
        let pairs = estimate.n() * obstacles.len();
        Ok(ChainSafetyFilter {
            settings,
            estimate: *estimate,
            gravity,
            h,
            clearance: ChainClearance::new(estimate, obstacles)?,
            pairs: vec![PairState::default(); pairs],
            sampled: Vec::with_capacity(pairs),
            smooth: Vec::with_capacity(pairs),
            qp: Vec::with_capacity(4 * estimate.n() + 2 * pairs),
            placed: Vec::new(),
            torque_limits: [None; MAX_LINKS],
            command: JointVector::zeros(),
        })
    }

    /// The same filter choosing within the motors' torque limits `limits` (N·m per
    /// joint, `None`: none): (C7) of the module doc.
    pub fn with_torque_limits(mut self, limits: &[Option<f64>]) -> Self {
        for (slot, l) in self.torque_limits.iter_mut().zip(limits) {
            *slot = *l;
        }
        self
    }

    /// Sizes the per-obstacle motion (all still, at their reference poses) once at
    /// set-up, so that [`ChainSafetyFilter::set_obstacle`] allocates nothing.
    pub fn with_moving_obstacles(mut self) -> Self {
        let still = Placed {
            offset: Some(Vector2::zeros()),
            kinematics: ObstacleKinematics::default(),
        };
        self.placed = vec![still; self.clearance.obstacle_count()];
        self
    }

    /// Obstacle `k` from now on: displaced by `offset` (m) from its reference centre
    /// (`None`: it does not exist), moving as `kinematics` says (module doc). Ignored
    /// unless [`ChainSafetyFilter::with_moving_obstacles`] sized it. Allocates nothing.
    pub fn set_obstacle(
        &mut self,
        k: usize,
        offset: Option<Vector2<f64>>,
        kinematics: ObstacleKinematics,
    ) {
        if let Some(p) = self.placed.get_mut(k) {
            *p = Placed { offset, kinematics };
        }
    }

    /// Obstacle `k`'s motion as the filter assumes it (still when not set).
    fn kinematics(&self, k: usize) -> ObstacleKinematics {
        self.placed.get(k).map(|p| p.kinematics).unwrap_or_default()
    }

    /// The settings in use.
    pub fn settings(&self) -> &SafetySettings {
        &self.settings
    }

    /// The barrier half-spaces in `q̈` of the last call to [`ChainSafetyFilter::filter`]
    /// ((C4) of every pair, then (C1) of the active ones), as `aᵢ·q̈ ≥ bᵢ`.
    pub fn constraints(&self) -> impl Iterator<Item = &HalfSpace> {
        self.sampled.iter().chain(&self.smooth)
    }

    /// The torque (N·m) to apply instead of the commanded `torque` at the measured
    /// `(q, q̇)` (rad, rad/s), and what was done (module doc): `torque` itself, bit for
    /// bit, when it meets every barrier, when there is no obstacle, or when the filter
    /// is off. Allocates nothing.
    pub fn filter(
        &mut self,
        q: &JointVector,
        qd: &JointVector,
        torque: &JointVector,
    ) -> (JointVector, ChainFilterReport) {
        self.sampled.clear();
        self.smooth.clear();
        let mut report = ChainFilterReport::default();
        if !self.settings.enabled || self.pairs.is_empty() {
            return (*torque, report);
        }
        self.gather(q, qd);
        report.constraints = self.sampled.len() + self.smooth.len();
        let Some(chol) = self.estimate.mass_cholesky(q) else {
            return (*torque, report);
        };
        let bias = self
            .estimate
            .inverse_dynamics(q, qd, &JointVector::zeros(), self.gravity);
        let qdd = chol.solve(&(torque - bias));
        let barriers = self.sampled.iter().chain(&self.smooth);
        let tol = tolerance(&self.sampled).max(tolerance(&self.smooth));
        if barriers.clone().all(|c| c.slack(&qdd) >= -tol) {
            return (*torque, report);
        }
        let l = chol.l();
        self.command = *torque;
        let y = match self.solve(&l, &qdd, true, 0.0) {
            Some(y) => y,
            None => match self.solve(&l, &qdd, false, 0.0) {
                Some(y) if self.placed.is_empty() => y,
                Some(y) => self.least_worst_smooth(&l, &qdd, y),
                None => {
                    report.infeasible = true;
                    self.least_worst(&l, &qdd)
                }
            },
        };
        let gamma = torque + l * y;
        report.active = gamma != *torque;
        report.change = (gamma - torque).norm();
        (gamma, report)
    }

    /// (C6) for the commanded acceleration `qdd` (rad/s²) with `M̂ = L Lᵀ`: the bound,
    /// every (C4) relaxed by `relax` (m/s²) and, when `smooth`, every (C1). `None` when
    /// they cannot all be met.
    fn solve(
        &mut self,
        l: &JointMatrix,
        qdd: &JointVector,
        smooth: bool,
        relax: f64,
    ) -> Option<JointVector> {
        self.solve_relaxed(l, qdd, smooth, (relax, 0.0))
    }

    /// [`ChainSafetyFilter::solve`] with every (C4) relaxed by `relax.0` and every (C1)
    /// by `relax.1` (m/s²).
    fn solve_relaxed(
        &mut self,
        l: &JointMatrix,
        qdd: &JointVector,
        smooth: bool,
        relax: (f64, f64),
    ) -> Option<JointVector> {
        self.qp.clear();
        let bound = self.settings.joint_accel_max;
        for i in 0..self.estimate.n() {
            for sign in [1.0, -1.0] {
                let mut a = JointVector::zeros();
                a[i] = sign;
                push_transformed(&mut self.qp, l, qdd, &HalfSpace { a, b: -bound }, 0.0);
            }
        }
        self.push_torque_box(l);
        for c in &self.sampled {
            push_transformed(&mut self.qp, l, qdd, c, relax.0);
        }
        if smooth {
            for c in &self.smooth {
                push_transformed(&mut self.qp, l, qdd, c, relax.1);
            }
        }
        least_distance(&self.qp)
    }

    /// (C7): `|Γ_c,i + (L y)_i| ≤ limit_i` for every joint with a torque limit, two
    /// half-spaces in `y` each.
    fn push_torque_box(&mut self, l: &JointMatrix) {
        let torque = self.command;
        for (i, limit) in self.torque_limits.iter().enumerate() {
            let Some(limit) = limit else { continue };
            let row: JointVector = l.row(i).transpose();
            self.qp.push(HalfSpace {
                a: -row,
                b: torque[i] - limit,
            });
            self.qp.push(HalfSpace {
                a: row,
                b: -limit - torque[i],
            });
        }
    }

    /// The least-worst `y` of (C6) when the bound and (C4) cannot all be met (module
    /// doc): every (C4) relaxed by the least `s` that can be met, by bisection between
    /// 0 and the worst violation of the command clipped into the bound.
    fn least_worst(&mut self, l: &JointMatrix, qdd: &JointVector) -> JointVector {
        let bound = self.settings.joint_accel_max;
        let n = self.estimate.n();
        let mut clipped = *qdd;
        for (i, x) in clipped.iter_mut().enumerate() {
            *x = if i < n { x.clamp(-bound, bound) } else { 0.0 };
        }
        let worst = self
            .sampled
            .iter()
            .map(|c| -c.slack(&clipped))
            .fold(0.0, f64::max);
        // The clipped command meets the bound and every (C4) relaxed by `worst`.
        let best = l.transpose() * (clipped - qdd);
        if self.placed.is_empty() {
            return self.bisect(l, qdd, best, worst, |s| (s, None));
        }
        // Among moving obstacles every (C1) is relaxed by the same `s`: a pair closing
        // faster than the arm can brake keeps its barrier (module doc, *Moving
        // obstacles*).
        let worst = self
            .smooth
            .iter()
            .map(|c| -c.slack(&clipped))
            .fold(worst, f64::max);
        self.bisect(l, qdd, best, worst, |s| (s, Some(s)))
    }

    /// Among moving obstacles, when the bound and (C4) can be met but not with every
    /// (C1) (module doc, *Moving obstacles*): (C4) held and every (C1) relaxed by the
    /// least `s` that can be met, from `y0`, the least change meeting (C4) alone.
    fn least_worst_smooth(
        &mut self,
        l: &JointMatrix,
        qdd: &JointVector,
        y0: JointVector,
    ) -> JointVector {
        let at = qdd + l.transpose().solve_upper_triangular(&y0).unwrap_or(y0);
        let worst = self
            .smooth
            .iter()
            .map(|c| -c.slack(&at))
            .fold(0.0, f64::max);
        self.bisect(l, qdd, y0, worst, |s| (0.0, Some(s)))
    }

    /// The `y` of (C6) at the least relaxation `s` in `[0, hi]` that can be met, by
    /// bisection ([`RELAX_STEPS`]); `best` meets `relax(hi)`. `relax(s)` gives the
    /// relaxation of (C4) and of (C1) (`None`: (C1) dropped).
    fn bisect(
        &mut self,
        l: &JointMatrix,
        qdd: &JointVector,
        mut best: JointVector,
        mut hi: f64,
        relax: impl Fn(f64) -> (f64, Option<f64>),
    ) -> JointVector {
        let mut lo = 0.0;
        for _ in 0..RELAX_STEPS {
            let mid = 0.5 * (lo + hi);
            let (sampled, smooth) = relax(mid);
            let met =
                self.solve_relaxed(l, qdd, smooth.is_some(), (sampled, smooth.unwrap_or(0.0)));
            match met {
                Some(y) => (best, hi) = (y, mid),
                None => lo = mid,
            }
        }
        best
    }

    /// Fills [`ChainSafetyFilter::sampled`] ((C3)–(C4) of every pair) and `smooth`
    /// ((C1)–(C2) of every pair (B5) activates) at `(q, q̇)`. Allocates nothing.
    fn gather(&mut self, q: &JointVector, qd: &JointVector) {
        for p in self.pairs.iter_mut() {
            *p = PairState::default();
        }
        let h = self.h;
        self.sweep(q, NOW, 0.0);
        self.sweep(&(q + h * qd), DRIFTED, h);
        let s = self.settings;
        let k = stop_half_time(qd.amax(), s.joint_accel_max, h);
        let mut any_active = false;
        let n = self.estimate.n();
        for (index, p) in self.pairs.iter().enumerate() {
            let (Some((d, g, normal)), Some((d_f, g_f, _))) = (p.at[NOW], p.at[DRIFTED]) else {
                continue;
            };
            let m = self.kinematics(index / n);
            // (C4): inside the safety distance, only asked not to get closer; (S4)'s
            // margin for the acceleration the prediction leaves out.
            let mut gap = d_f - s.distance - (d - s.distance).min(0.0);
            if m.unpredicted != 0.0 {
                gap -= 0.5 * h * h * m.unpredicted;
            }
            let b = least_push(gap, g_f.dot(qd), h, k);
            self.sampled.push(HalfSpace { a: g_f, b });
            any_active |= s.is_active(d, closing(&g, qd, &normal, &m));
        }
        if !any_active {
            return;
        }
        let still = Vector2::zeros();
        let moving =
            qd.norm_squared() > 0.0 || self.placed.iter().any(|p| p.kinematics.velocity != still);
        if moving {
            self.sweep(&(q - h * qd), BEHIND, -h);
        }
        for (index, p) in self.pairs.iter().enumerate() {
            let Some((d, g, normal)) = p.at[NOW] else {
                continue;
            };
            let m = self.kinematics(index / n);
            let d_dot = closing(&g, qd, &normal, &m);
            if !s.is_active(d, d_dot) {
                continue;
            }
            // (C2): the curvature term from the gradient at q ± ε q̇ (and the obstacle
            // at c ± εw).
            let curvature = match (p.at[DRIFTED], p.at[BEHIND]) {
                (Some((_, up, _)), Some((_, down, _))) if moving && m.velocity == still => {
                    (up - down).dot(qd) / (2.0 * h)
                }
                (Some((_, up, n_up)), Some((_, down, n_down))) if moving => {
                    (closing(&up, qd, &n_up, &m) - closing(&down, qd, &n_down, &m)) / (2.0 * h)
                }
                _ => 0.0,
            };
            let mut b = -curvature - s.k1 * d_dot - s.k0 * (d - s.distance);
            if m != ObstacleKinematics::default() {
                b -= normal.dot(&m.acceleration) - m.unpredicted;
            }
            self.smooth.push(HalfSpace { a: g, b });
        }
    }

    /// Every pair's clearance and gradient at `q`, into slot `slot` of its state, each
    /// obstacle where it is assumed `tau` s from now (`c + τw + ½τ²α`).
    fn sweep(&mut self, q: &JointVector, slot: usize, tau: f64) {
        let n = self.estimate.n();
        let (clearance, pairs, placed) = (&self.clearance, &mut self.pairs, &self.placed);
        let offset = |k: usize| match placed.get(k) {
            None => Some(Vector2::zeros()),
            Some(p) => p.offset.map(|o| {
                let m = &p.kinematics;
                if m.velocity == Vector2::zeros() && m.acceleration == Vector2::zeros() {
                    o
                } else {
                    o + tau * m.velocity + 0.5 * tau * tau * m.acceleration
                }
            }),
        };
        clearance.for_each_pair_within_moved(q, FAR, offset, |p| {
            if let Some(state) = pairs.get_mut(p.obstacle * n + p.link) {
                state.at[slot] = Some((p.distance, clearance.gradient(p, q), p.normal));
            }
        });
    }
}

/// A pair's clearance rate `ḋ = ∇d·q̇ + n·w` (m/s), with the obstacle's velocity `w`
/// when it moves (module doc; exactly `∇d·q̇` for a still obstacle).
fn closing(
    g: &JointVector,
    qd: &JointVector,
    normal: &Vector2<f64>,
    m: &ObstacleKinematics,
) -> f64 {
    if m.velocity == Vector2::zeros() {
        g.dot(qd)
    } else {
        g.dot(qd) + normal.dot(&m.velocity)
    }
}

/// Pushes the half-space `c` in `q̈` (relaxed by `relax`) as (C6) has it in `y`:
/// `(L⁻¹a)ᵀy ≥ b − relax − a·q̈_c`.
fn push_transformed(
    list: &mut Vec<HalfSpace>,
    l: &JointMatrix,
    qdd: &JointVector,
    c: &HalfSpace,
    relax: f64,
) {
    let a = l
        .solve_lower_triangular(&c.a)
        .unwrap_or_else(JointVector::zeros);
    list.push(HalfSpace {
        a,
        b: c.b - relax - c.a.dot(qdd),
    });
}
