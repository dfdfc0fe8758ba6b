//! The effort objective of the [`Planner`] (see [`crate::plan::planner`]'s module doc,
//! which states the problem): the augmented Lagrangian in `ν_N` and its multiplier
//! schedule, one L-BFGS step ([`crate::plan::lbfgs`]) with a backtracking (Armijo) line
//! search per iteration, the KKT test ([`Kkt`]), and the hand-off to and from the
//! active-set SQP steps that finish a plan ([`crate::plan::active_set`]).

use super::Planner;
use crate::plan::active_set::{Member, WorkingSet, WORKING_SET_CAPACITY};
use crate::plan::cost::{CostKind, Objective, RegimeSlots};
use crate::plan::lbfgs::{dot, Lbfgs};
use crate::plan::regime::{Regime, RegimeSettings};
use nalgebra::{Point2, Vector2};
mod warm;

/// Curvature pairs the effort objective's L-BFGS keeps (count), allocated once.
pub const LBFGS_MEMORY: usize = 16;

/// An effort plan has converged when no constraint is violated by more than this, in m.
pub const FEASIBILITY_TOLERANCE: f64 = 5e-6;

/// … and the Lagrangian's gradient `‖∇_ν L‖₂` is at most this fraction of the
/// objective's own `2h‖ν‖₂` (see [`Kkt::stationarity`]).
pub const STATIONARITY_TOLERANCE: f64 = 1e-3;

/// … and `Σ λ|c|` is at most this fraction of the effort, in m²/s³ per m²/s³.
pub const COMPLEMENTARITY_TOLERANCE: f64 = 1e-4;

/// Penalty weight `ρ` of the augmented Lagrangian relative to the objective: the
/// penalty's largest curvature in `ν_N`, `ρ σ̄²(PGΞ) L_c`, starts at this multiple of
/// the objective's `2h`.
pub const PENALTY_RATIO: f64 = 1.0e5;

/// The first inner tolerance `η` of the augmented Lagrangian (dimensionless, relative
/// to the objective's gradient scale `2h‖ν‖₂`): the multipliers are first updated once
/// `‖∇Φ‖₂ ≤ η · 2h‖ν‖₂`.
pub const INNER_TOLERANCE_START: f64 = 1e-2;

/// Each multiplier update multiplies `η` by this (dimensionless) …
pub const INNER_TOLERANCE_DECREASE: f64 = 0.1;

/// … down to this floor (dimensionless): half the [`STATIONARITY_TOLERANCE`], so that
/// an inner problem solved to `η` is stationary enough for the KKT test.
pub const INNER_TOLERANCE_FLOOR: f64 = 0.5 * STATIONARITY_TOLERANCE;

/// At a multiplier update, `ρ` grows by this factor (dimensionless; and the L-BFGS
/// memory's `γ₀` shrinks by it, its pairs forgotten) …
pub const PENALTY_GROWTH: f64 = 10.0;

/// … when the largest violation is above this fraction of the one at the previous
/// update (dimensionless): it fell by less than a factor of four.
pub const VIOLATION_DECREASE: f64 = 0.25;

/// Line-search trials per effort iteration (halving the step each time) unless
/// [`Planner::limit_line_search`] sets fewer.
pub const LINE_SEARCH_TRIALS: usize = 30;

/// The Armijo condition's sufficient-decrease fraction (dimensionless): a step `t·d`
/// is accepted when `Φ(ν_N + t d) ≤ Φ + ARMIJO · t ∇Φᵀd`.
pub const ARMIJO: f64 = 1e-4;

/// Each rejected trial of the line search, and of an SQP step, multiplies the step by
/// this (dimensionless: halving).
pub const BACKTRACK: f64 = 0.5;

/// Augmented-Lagrangian evaluations (line-search and SQP trials, count) an effort plan
/// may spend on one problem ([`Planner::evaluations`]) before it stops where it is,
/// judged by its KKT residuals ([`Planner::budget_exhausted`]). Deterministic (never wall
/// time): the built-ins converge in a few hundred; 1000 keep a run's planning near 0.5 s.
pub const EVALUATION_BUDGET: usize = 1_000;

/// SQP steps are taken once the augmented Lagrangian's plan violates no constraint by
/// more than this (m) and some constraint is active: near enough for the linearised
/// constraints to pick the right working set.
pub const SQP_ENTRY: f64 = 1e-3;

/// A working-set constraint keeps its gradient while its link is within the margin
/// plus this (m) of the obstacle; beyond, its multiplier has no gradient to act on.
const SQP_GRADIENT_REACH: f64 = 3e-3;

/// Working-set rounds per SQP step (count): the constraints the full step violated
/// join the working set and the QP is solved again.
pub const SQP_ROUNDS: usize = 3;

/// Trials along an SQP direction (halving the step each time) before it is given up.
pub const SQP_BACKTRACKS: usize = 4;

/// Most SQP steps per problem (count) before the augmented Lagrangian takes over
/// again, warm-started with the SQP's multipliers.
pub const SQP_STEPS: usize = 48;

/// First-order (KKT) residuals of an effort plan, with the multipliers the augmented
/// Lagrangian would take next, `λ̃ = max(0, λ − ρc)` (so `λ̃ ≥ 0` always).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kkt {
    /// `‖2hν_N − Ξ Gᵀ Pᵀ Σ λ̃ ∇ₓc‖₂ / (2h‖ν‖₂)`: stationarity relative to the
    /// objective's gradient scale.
    pub stationarity: f64,
    /// `max(0, −c)` over every constraint, and how far any planned tip lies outside
    /// the arm's reach ([`crate::plan::cost::REACH_MARGIN`]), in m.
    pub violation: f64,
    /// `Σ λ̃ |c|` relative to the effort `h·Σ|ν|²`.
    pub complementarity: f64,
}

impl Kkt {
    /// The convergence test of an effort plan: [`FEASIBILITY_TOLERANCE`],
    /// [`STATIONARITY_TOLERANCE`] and [`COMPLEMENTARITY_TOLERANCE`] all met.
    fn meets_tolerances(&self) -> bool {
        self.violation <= FEASIBILITY_TOLERANCE
            && self.stationarity <= STATIONARITY_TOLERANCE
            && self.complementarity <= COMPLEMENTARITY_TOLERANCE
    }
}

/// The effort objective's state: the augmented Lagrangian's multipliers and weight,
/// the L-BFGS memory, and the buffers of one line-search trial, all allocated once.
#[derive(Clone, Debug)]
pub(super) struct Effort {
    lambda: Vec<f64>,
    c: Vec<f64>,
    c_trial: Vec<f64>,
    /// The regime constraints' multipliers and values ([`crate::plan::regime`]),
    /// `per_sample` entries per planned sample `j = 0..N` (layout `k·j + b`).
    lambda_r: Vec<f64>,
    c_r: Vec<f64>,
    c_r_trial: Vec<f64>,
    /// The regime terms' gradient in `ν` of the last trial (then projected by `Ξ`).
    grad_nu: Vec<f64>,
    /// Augmented-Lagrangian evaluations since the problem last changed (count).
    evaluations: usize,
    rho: f64,
    grad: Vec<f64>,
    grad_trial: Vec<f64>,
    dir: Vec<f64>,
    nn_trial: Vec<f64>,
    nu_trial: Vec<f64>,
    z_trial: Vec<f64>,
    /// The L-BFGS pairs of `Φ` in `ν_N` ([`LBFGS_MEMORY`] of them).
    memory: Lbfgs,
    value: f64,
    value_trial: f64,
    inner: f64,
    last_violation: f64,
    converged: bool,
    kkt: Kkt,
    /// Most line-search trials per iteration ([`LINE_SEARCH_TRIALS`] unless
    /// [`Planner::limit_line_search`] set fewer).
    trials: usize,
    /// The active-set SQP's working set (static scenes only; `None` with a moving one).
    working: Option<Box<WorkingSet>>,
    /// The multipliers of an SQP trial (layout of `lambda`).
    lambda_trial: Vec<f64>,
    /// Constraints an SQP step added to its working set because its full step
    /// violated them (layout of `lambda`).
    added: Vec<bool>,
    /// The last step was an SQP step: `lambda` holds the QP's multipliers `μ` (not the
    /// augmented Lagrangian's), and `grad` the Lagrangian's gradient at them.
    exact: bool,
    /// SQP attempts since the problem last changed (count).
    sqp_steps: usize,
}

impl Effort {
    /// The state for `n_in` inputs, `n_out` outputs and `samples` planned samples (two
    /// constraints each), with the penalty weight `rho`, the L-BFGS memory's `γ₀` and,
    /// for a static scene, the SQP's working set. Allocates every buffer once.
    fn new(
        (n_in, n_out, samples, regime): (usize, usize, usize, usize),
        rho: f64,
        gamma0: f64,
        working: Option<Box<WorkingSet>>,
    ) -> Self {
        let n = samples;
        Self {
            lambda: vec![0.0; 2 * n],
            c: vec![f64::INFINITY; 2 * n],
            c_trial: vec![f64::INFINITY; 2 * n],
            lambda_r: vec![0.0; regime * (n + 1)],
            c_r: vec![f64::INFINITY; regime * (n + 1)],
            c_r_trial: vec![f64::INFINITY; regime * (n + 1)],
            grad_nu: vec![0.0; n_in],
            evaluations: 0,
            rho,
            grad: vec![0.0; n_in],
            grad_trial: vec![0.0; n_in],
            dir: vec![0.0; n_in],
            nn_trial: vec![0.0; n_in],
            nu_trial: vec![0.0; n_in],
            z_trial: vec![0.0; n_out],
            memory: Lbfgs::new(n_in, LBFGS_MEMORY, gamma0),
            value: f64::NAN,
            value_trial: f64::NAN,
            inner: INNER_TOLERANCE_START,
            last_violation: f64::INFINITY,
            converged: false,
            kkt: Kkt {
                stationarity: f64::INFINITY,
                violation: f64::INFINITY,
                complementarity: f64::INFINITY,
            },
            trials: LINE_SEARCH_TRIALS,
            working,
            lambda_trial: vec![0.0; 2 * n],
            added: vec![false; 2 * n],
            exact: false,
            sqp_steps: 0,
        }
    }

    /// The problem changed (its start, or the scene): the next iteration judges the
    /// plan afresh. The L-BFGS pairs stay.
    pub(super) fn judge_afresh(&mut self) {
        self.converged = false;
        self.evaluations = 0;
        self.value = f64::NAN;
    }

    /// True once the plan met the KKT tolerances or spent its [`EVALUATION_BUDGET`]
    /// (and until the problem changes).
    pub(super) fn is_converged(&self) -> bool {
        self.converged || self.evaluations >= EVALUATION_BUDGET
    }

    /// The largest violation `max(0, −c)` of a regime constraint (m), and `Σ λ̃|c|`.
    fn regime_residuals(&self, values: &[f64]) -> (f64, f64) {
        let mut violation: f64 = 0.0;
        let mut complementarity = 0.0;
        for (l, c) in self.lambda_r.iter().zip(values) {
            if c.is_finite() {
                violation = violation.max(-c);
                complementarity += self.multiplier(*l, *c) * c.abs();
            }
        }
        (violation, complementarity)
    }

    /// Some regime constraint is violated or carries a multiplier: the SQP, which
    /// linearises only the clearance, leaves the plan to the augmented Lagrangian.
    fn regime_active(&self) -> bool {
        self.lambda_r
            .iter()
            .zip(&self.c_r)
            .any(|(l, c)| c.is_finite() && (*c < 0.0 || self.multiplier(*l, *c) > 0.0))
    }

    /// The multiplier of a constraint with value `c` whose stored multiplier is `l`:
    /// `l` itself after an SQP step, else the augmented Lagrangian's `max(0, l − ρc)`.
    fn multiplier(&self, l: f64, c: f64) -> f64 {
        if !c.is_finite() {
            0.0
        } else if self.exact {
            l
        } else {
            (l - self.rho * c).max(0.0)
        }
    }
}

impl Planner {
    /// Sets what the planner optimises. [`Objective::Clear`] (as built) iterates eq. (24)
    /// on the obstacle cost; [`Objective::Effort`] minimises the effort subject to the
    /// clearance constraints with the augmented Lagrangian and L-BFGS of the module doc
    /// (whole-arm cost only; the paper's potential keeps [`Objective::Clear`], and so
    /// does a plan whose start arm clears some obstacle by less than the margin, where
    /// the constraints cannot hold at the first samples). Allocates the effort's
    /// working memory once.
    pub fn with_objective(mut self, objective: Objective) -> Self {
        // The constraints hold at every sample only if they can hold at the start: a
        // start arm within the margin would make the first samples leap away at any
        // effort, so such a plan is learned with the clear objective.
        let q0 = self.cost.planned_q(0);
        let start_clear = self.cost.clearance().min_distance(&q0) >= self.cost.margin();
        if objective == Objective::Clear || self.cost.kind() != CostKind::WholeArm || !start_clear {
            self.effort = None;
            return self;
        }
        // A regime set before (`with_regime`) keeps its constraints: their multipliers
        // are sized for it, one slot per bound and sample `j = 0..N`.
        let regime = self.cost.regime().map_or(0, |r| r.per_sample());
        let sizes = (
            self.model.input_len(),
            self.model.output_len(),
            self.model.samples(),
            regime,
        );
        let h = self.model.sample_time();
        let penalty_curvature = self.sigma_max_sq * self.curvature;
        let rho = PENALTY_RATIO * 2.0 * h / penalty_curvature;
        let gamma0 = 1.0 / (2.0 * h + rho * penalty_curvature);
        let working = self
            .cost
            .scene()
            .is_none()
            .then(|| Box::new(WorkingSet::new(self.decomposition.null_space_kernel())));
        self.effort = Some(Box::new(Effort::new(sizes, rho, gamma0, working)));
        self
    }

    /// Caps the effort objective's line search at `trials` trials per iteration (at
    /// least one; at most [`LINE_SEARCH_TRIALS`]): an iteration whose step would need
    /// more halvings takes none, and the next starts again from the gradient. Bounds
    /// the worst case of an iteration during the motion against a moving obstacle,
    /// where the problem changes every sample. No effect on [`Objective::Clear`].
    pub fn limit_line_search(&mut self, trials: usize) {
        if let Some(e) = &mut self.effort {
            e.trials = trials.clamp(1, LINE_SEARCH_TRIALS);
        }
    }

    /// The objective being optimised.
    pub fn objective(&self) -> Objective {
        if self.effort.is_some() {
            Objective::Effort
        } else {
            Objective::Clear
        }
    }

    /// The effort `h·Σ|ν(j)|²` of the current plan, in m²/s³.
    pub fn effort(&self) -> f64 {
        self.model.sample_time() * dot(&self.nu, &self.nu)
    }

    /// The KKT residuals at the last iteration of an effort plan (`None` for
    /// [`Objective::Clear`]).
    pub fn kkt(&self) -> Option<Kkt> {
        self.effort.as_ref().map(|e| e.kkt)
    }

    /// Adds the regime constraints of `settings` ([`crate::plan::regime`]) to an effort
    /// plan, loosened where the start (pose and joint speed) or a target's pose already
    /// breaks them ([`Regime::new`]); no effect on [`Objective::Clear`]. Allocates
    /// their multipliers once.
    pub fn with_regime(mut self, settings: &RegimeSettings) -> Self {
        let regime = self.regime_for(settings);
        if let Some(e) = &mut self.effort {
            let n = regime.per_sample() * (self.model.samples() + 1);
            e.lambda_r = vec![0.0; n];
            e.c_r = vec![f64::INFINITY; n];
            e.c_r_trial = vec![f64::INFINITY; n];
            e.judge_afresh();
            self.cost.set_regime(Some(regime));
        }
        self
    }

    /// The regime of `settings` for this plan's start and targets.
    fn regime_for(&self, settings: &RegimeSettings) -> Regime {
        let robot = self.cost.clearance().robot();
        let q0 = self.cost.planned_q(0);
        let v0 = Vector2::new(self.z0[2], self.z0[3]);
        let qd0 = robot
            .jacobian(&q0)
            .try_inverse()
            .map_or(Vector2::zeros(), |j| j * v0);
        Regime::new(settings, robot, &q0, &self.ends, &qd0)
    }

    /// Augmented-Lagrangian evaluations the effort plan spent on its problem since it
    /// last changed (count; 0 for [`Objective::Clear`]).
    pub fn evaluations(&self) -> usize {
        self.effort.as_ref().map_or(0, |e| e.evaluations)
    }

    /// True when the effort plan stopped on its [`EVALUATION_BUDGET`] without meeting
    /// the KKT tolerances.
    pub fn budget_exhausted(&self) -> bool {
        self.effort
            .as_ref()
            .is_some_and(|e| !e.converged && e.evaluations >= EVALUATION_BUDGET)
    }

    /// The multipliers `λ̃ ≥ 0` and values `c` (m) of the regime constraints
    /// ([`crate::plan::regime`], entry `k·j + b` for sample `j = 0..N`, bound `b`) at the
    /// current plan, written into `lambda` and `c` (`+∞` where flat: a bound without a
    /// multiplier that holds with room, [`Regime::values`]); false for
    /// [`Objective::Clear`].
    pub fn regime_multipliers(&self, lambda: &mut [f64], c: &mut [f64]) -> bool {
        let Some(e) = &self.effort else {
            return false;
        };
        for (((o, oc), l), v) in lambda
            .iter_mut()
            .zip(c.iter_mut())
            .zip(&e.lambda_r)
            .zip(&e.c_r)
        {
            *o = e.multiplier(*l, *v);
            *oc = *v;
        }
        true
    }

    /// The multipliers `λ̃ ≥ 0` of the constraints `c(j, i)` (sample `j = 1..N`, link
    /// `i`, entry `2(j−1) + i`) at the current plan, in m/s³, written into `out`; false
    /// (nothing written) for [`Objective::Clear`].
    pub fn multipliers(&self, out: &mut [f64]) -> bool {
        let Some(e) = &self.effort else {
            return false;
        };
        for ((o, l), c) in out.iter_mut().zip(&e.lambda).zip(&e.c) {
            *o = e.multiplier(*l, *c);
        }
        true
    }

    /// The augmented Lagrangian at `ν_N + t·d` into the trial buffers: the plan, the
    /// constraint values and `∇ₓψ` (its gradient in `ν_N` follows on demand,
    /// [`Planner::effort_trial_gradient`]).
    fn effort_trial(&mut self, e: &mut Effort, t: f64) {
        let h = self.model.sample_time();
        for ((((nn, nu), base), d), r) in e
            .nn_trial
            .iter_mut()
            .zip(e.nu_trial.iter_mut())
            .zip(&self.nu_n)
            .zip(&e.dir)
            .zip(&self.nu_r)
        {
            *nn = base + t * d;
            *nu = r + *nn;
        }
        self.model.forward(&e.nu_trial, &self.z0, &mut e.z_trial);
        e.evaluations += 1;
        let slots = self.cost.regime().is_some().then_some(RegimeSlots {
            lambda: &e.lambda_r,
            c: &mut e.c_r_trial,
            nu: &e.nu_trial,
            z0: self.z0,
            grad_nu: &mut e.grad_nu,
        });
        let penalty = self.cost.augmented(
            &e.z_trial,
            &e.lambda,
            e.rho,
            (&mut e.c_trial, slots),
            &mut self.grad_z,
        );
        e.value_trial = h * dot(&e.nn_trial, &e.nn_trial) + penalty;
    }

    /// The gradient of the last trial (the position gradient is still in `grad_z`, the
    /// input gradient of the regime's torque bounds in `e.grad_nu`):
    /// `ΞGᵀPᵀ∇ₓψ + Ξ∇_νψ + 2hν_N`.
    fn effort_trial_gradient(&mut self, e: &mut Effort) {
        let h = self.model.sample_time();
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut e.grad_trial);
        if self.cost.regime().is_some_and(|r| r.reads_input()) {
            self.decomposition.project(&mut e.grad_nu);
            for (g, d) in e.grad_trial.iter_mut().zip(&e.grad_nu) {
                *g += d;
            }
        }
        for (g, nn) in e.grad_trial.iter_mut().zip(&e.nn_trial) {
            *g += 2.0 * h * nn;
        }
    }

    /// Makes the trial the current plan.
    fn effort_accept(&mut self, e: &mut Effort) {
        let change = self
            .z
            .chunks_exact(4)
            .zip(e.z_trial.chunks_exact(4))
            .fold(0.0f64, |m, (a, b)| {
                m.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs())
            });
        self.last_change = change;
        std::mem::swap(&mut self.nu_n, &mut e.nn_trial);
        std::mem::swap(&mut self.nu, &mut e.nu_trial);
        std::mem::swap(&mut self.z, &mut e.z_trial);
        std::mem::swap(&mut e.grad, &mut e.grad_trial);
        std::mem::swap(&mut e.c, &mut e.c_trial);
        std::mem::swap(&mut e.c_r, &mut e.c_r_trial);
        e.value = e.value_trial;
        self.cost_value = e.value;
    }

    /// The KKT residuals of the current plan (see [`Kkt`]).
    fn effort_kkt(&self, e: &Effort) -> Kkt {
        let h = self.model.sample_time();
        let scale = 2.0 * h * dot(&self.nu, &self.nu).sqrt();
        let mut violation: f64 = 0.0;
        let mut complementarity = 0.0;
        for (l, c) in e.lambda.iter().zip(&e.c) {
            if c.is_finite() {
                violation = violation.max(-c);
                complementarity += e.multiplier(*l, *c) * c.abs();
            }
        }
        let (regime_violation, regime_complementarity) = e.regime_residuals(&e.c_r);
        complementarity += regime_complementarity;
        Kkt {
            stationarity: dot(&e.grad, &e.grad).sqrt() / scale.max(f64::MIN_POSITIVE),
            violation: violation
                .max(self.cost.reach_violation())
                .max(regime_violation),
            complementarity: complementarity / self.effort().max(f64::MIN_POSITIVE),
        }
    }

    /// Whether the next effort iteration is an SQP step ([`crate::plan::active_set`]):
    /// a static scene, every tip in reach, the plan within [`SQP_ENTRY`] of feasible
    /// with some constraint active, and SQP steps left.
    fn sqp_ready(&self, e: &Effort) -> bool {
        if e.working.is_none()
            || e.sqp_steps >= SQP_STEPS
            || self.cost.reach_violation() > 0.0
            || e.kkt.violation > SQP_ENTRY
            || e.regime_active()
        {
            return false;
        }
        e.exact
            || e.kkt.violation > 0.0
            || e.lambda
                .iter()
                .zip(&e.c)
                .any(|(l, c)| e.multiplier(*l, *c) > 0.0)
    }

    /// One SQP step (see [`crate::plan::active_set`]): the working set at the current
    /// plan, its dual QP, and the plan `ν_N' = (2h)⁻¹ ΞGᵀPᵀ Σ μ_a g_a` — or the first of
    /// `ν_N + t(ν_N' − ν_N)`, `t = 1, ½, …` ([`SQP_BACKTRACKS`] trials), that violates
    /// no constraint by more than [`SQP_ENTRY`] — made current, with the Lagrangian's
    /// gradient at `μ` as its gradient. False (nothing changed) when the working set
    /// overflows, the dual does not solve, or no trial is near enough to feasible.
    fn sqp_step(&mut self, e: &mut Effort) -> bool {
        let Some(mut ws) = e.working.take() else {
            return false;
        };
        e.added.iter_mut().for_each(|a| *a = false);
        let mut accepted = false;
        for _ in 0..SQP_ROUNDS {
            let mut grew = false;
            if !self.sqp_direction(e, &mut ws) {
                break;
            }
            std::mem::swap(&mut e.lambda, &mut e.lambda_trial);
            // The step, halved until near feasible; when no halving is, the constraints
            // the full step violated outside the working set join it and the QP is
            // solved again (an active-set method's growing working set).
            let mut t = 1.0;
            for trial in 0..SQP_BACKTRACKS {
                self.effort_trial(e, t);
                let violation = e
                    .c_trial
                    .iter()
                    .filter(|c| c.is_finite())
                    .fold(self.cost.reach_violation(), |m, c| m.max(-c))
                    .max(e.regime_residuals(&e.c_r_trial).0);
                if violation <= SQP_ENTRY {
                    accepted = true;
                    break;
                }
                if trial == 0 {
                    // Remember what the full step violated outside the working set.
                    for ((added, c), c_now) in e.added.iter_mut().zip(&e.c_trial).zip(&e.c) {
                        if *c < 0.0 && !c_now.is_finite() && !*added {
                            *added = true;
                            grew = true;
                        }
                    }
                }
                t *= BACKTRACK;
            }
            if accepted {
                break;
            }
            std::mem::swap(&mut e.lambda, &mut e.lambda_trial);
            if !grew {
                break;
            }
        }
        if accepted {
            self.sqp_residual(e, &ws);
            self.effort_accept(e);
            e.exact = true;
            e.memory.reset();
            e.sqp_steps += 1;
        }
        e.working = Some(ws);
        accepted
    }

    /// The SQP direction `ν_N' − ν_N` into `dir` and `μ` into `lambda_trial`. False
    /// when the working set overflows or its dual does not solve.
    fn sqp_direction(&mut self, e: &mut Effort, ws: &mut WorkingSet) -> bool {
        const P: usize = 4;
        let h = self.model.sample_time();
        let within = self.sqp_gradient_reach();
        ws.members.clear();
        // The working set: every constraint the last evaluation found within the margin
        // (`c` finite where `c < λ/ρ`: violated, or carrying a multiplier).
        for (entry, &c) in e.c.iter().enumerate() {
            if !c.is_finite() && !e.added[entry] {
                continue;
            }
            let (sample, link) = (entry / 2 + 1, entry % 2);
            let row = (sample - 1) * P;
            let x = Point2::new(self.z[row], self.z[row + 1]);
            // An added constraint is linearised where it stands now, however far.
            let reach = if e.added[entry] {
                f64::INFINITY
            } else {
                within
            };
            let Some((c, g)) = self.cost.constraint_gradient(&x, link, reach) else {
                continue;
            };
            if ws.members.len() == WORKING_SET_CAPACITY {
                return false;
            }
            ws.mu[ws.members.len()] = e.multiplier(e.lambda[entry], e.c[entry]);
            ws.members.push(Member { sample, link, c, g });
        }
        // (P G ν_N)(j): the plan's motion due to ν_N alone, from a zero start.
        self.model.forward(&self.nu_n, &[0.0; 4], &mut e.z_trial);
        let free = &e.z_trial;
        ws.assemble(h, |j| {
            Vector2::new(free[(j - 1) * P], free[(j - 1) * P + 1])
        });
        if !ws.solve() {
            return false;
        }
        // ν_N' = (2h)⁻¹ ΞGᵀPᵀ Σ μ_a g_a.
        self.grad_z.iter_mut().for_each(|v| *v = 0.0);
        e.lambda_trial.iter_mut().for_each(|l| *l = 0.0);
        for (a, mu) in ws.members.iter().zip(&ws.mu) {
            let row = (a.sample - 1) * P;
            self.grad_z[row] += mu * a.g.x / (2.0 * h);
            self.grad_z[row + 1] += mu * a.g.y / (2.0 * h);
            e.lambda_trial[2 * (a.sample - 1) + a.link] = *mu;
        }
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut e.dir);
        for (d, nn) in e.dir.iter_mut().zip(&self.nu_n) {
            *d -= nn;
        }
        true
    }

    /// The Lagrangian's gradient `2hν_N − ΞGᵀPᵀ Σ μ_a ∇ₓc_a` at the trial plan, into
    /// `grad_trial` (`μ` in `lambda`).
    fn sqp_residual(&mut self, e: &mut Effort, ws: &WorkingSet) {
        const P: usize = 4;
        let h = self.model.sample_time();
        let within = self.sqp_gradient_reach();
        self.grad_z.iter_mut().for_each(|v| *v = 0.0);
        for a in &ws.members {
            let mu = e.lambda[2 * (a.sample - 1) + a.link];
            if mu == 0.0 {
                continue;
            }
            let row = (a.sample - 1) * P;
            let x = Point2::new(e.z_trial[row], e.z_trial[row + 1]);
            if let Some((_, g)) = self.cost.constraint_gradient(&x, a.link, within) {
                self.grad_z[row] += mu * g.x;
                self.grad_z[row + 1] += mu * g.y;
            }
        }
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut e.grad_trial);
        for (g, nn) in e.grad_trial.iter_mut().zip(&e.nn_trial) {
            *g = 2.0 * h * nn - *g;
        }
    }

    /// The distance (m) within which a working-set constraint's link keeps a gradient.
    fn sqp_gradient_reach(&self) -> f64 {
        self.cost.margin() + SQP_GRADIENT_REACH
    }

    /// Hands the plan back to the augmented Lagrangian: its value and gradient at the
    /// current plan with the SQP's multipliers as `λ`, and a fresh L-BFGS memory.
    fn leave_sqp(&mut self, e: &mut Effort) {
        e.exact = false;
        e.memory.reset();
        e.dir.iter_mut().for_each(|d| *d = 0.0);
        self.effort_reevaluate(e);
        e.kkt = self.effort_kkt(e);
    }

    /// The augmented Lagrangian's value and gradient at `ν_N + 0·d` made current: the
    /// current plan evaluated again after its multipliers or weight changed.
    fn effort_reevaluate(&mut self, e: &mut Effort) {
        self.effort_trial(e, 0.0);
        self.effort_trial_gradient(e);
        self.effort_accept(e);
    }

    /// One iteration of the effort objective (see the module doc): the KKT test, a
    /// multiplier update when the inner problem is solved, then one L-BFGS step with a
    /// backtracking (Armijo) line search. A converged plan is left alone. Allocates
    /// nothing.
    pub(super) fn iterate_effort(&mut self) {
        self.iterations += 1;
        let Some(mut e) = self.effort.take() else {
            return;
        };
        self.effort_iteration(&mut e);
        self.effort = Some(e);
    }

    /// The body of [`Planner::iterate_effort`] on the effort state taken out of `self`.
    fn effort_iteration(&mut self, e: &mut Effort) {
        if e.converged || e.evaluations >= EVALUATION_BUDGET {
            self.last_change = 0.0;
            return;
        }
        if e.value.is_nan() {
            e.exact = false;
            e.sqp_steps = 0;
            self.effort_reevaluate(e);
        }
        e.kkt = self.effort_kkt(e);
        if e.kkt.meets_tolerances() {
            e.converged = true;
            self.last_change = 0.0;
            return;
        }
        if self.sqp_ready(e) {
            if self.sqp_step(e) {
                return;
            }
            // A failed step still counts against the budget; the augmented Lagrangian
            // moves the plan on, and a later iteration may try again.
            e.sqp_steps += 1;
        }
        if e.exact {
            // Back to the augmented Lagrangian, its multipliers the SQP's.
            self.leave_sqp(e);
        }
        if e.kkt.stationarity <= e.inner {
            self.update_multipliers(e);
        }
        self.lbfgs_step(e);
    }

    /// The inner problem is solved to its tolerance `η`: `λ ← max(0, λ − ρc)`, a larger
    /// `ρ` ([`PENALTY_GROWTH`]) when the violation fell by less than a factor of four
    /// ([`VIOLATION_DECREASE`]), a tighter `η` ([`INNER_TOLERANCE_DECREASE`], down to
    /// [`INNER_TOLERANCE_FLOOR`]), and the current plan evaluated again.
    fn update_multipliers(&mut self, e: &mut Effort) {
        for (l, c) in e
            .lambda
            .iter_mut()
            .zip(&e.c)
            .chain(e.lambda_r.iter_mut().zip(&e.c_r))
        {
            *l = if c.is_finite() {
                (*l - e.rho * c).max(0.0)
            } else {
                0.0
            };
        }
        if e.kkt.violation > VIOLATION_DECREASE * e.last_violation {
            e.rho *= PENALTY_GROWTH;
            e.memory.shrink_initial(PENALTY_GROWTH);
            e.memory.reset();
        }
        e.last_violation = e.kkt.violation;
        e.inner = (e.inner * INNER_TOLERANCE_DECREASE).max(INNER_TOLERANCE_FLOOR);
        e.dir.iter_mut().for_each(|d| *d = 0.0);
        self.effort_reevaluate(e);
    }

    /// One L-BFGS step on `Φ`: the direction (from the gradient alone when the memory's
    /// is not one of descent), at most `trials` backtracking trials ([`BACKTRACK`])
    /// until the Armijo condition ([`ARMIJO`]) holds, and the new pair stored. When no
    /// trial is accepted the plan stays and the memory is forgotten.
    fn lbfgs_step(&mut self, e: &mut Effort) {
        e.memory.direction(&e.grad, &mut e.dir);
        let mut slope = dot(&e.grad, &e.dir);
        if slope.is_nan() || slope >= 0.0 {
            e.memory.reset();
            e.memory.direction(&e.grad, &mut e.dir);
            slope = dot(&e.grad, &e.dir);
        }
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..e.trials {
            self.effort_trial(e, t);
            if e.value_trial <= e.value + ARMIJO * t * slope {
                self.effort_trial_gradient(e);
                accepted = true;
                break;
            }
            t *= BACKTRACK;
        }
        if !accepted {
            e.memory.reset();
            self.last_change = 0.0;
            return;
        }
        e.memory.push(t, &e.dir, &e.grad_trial, &e.grad);
        self.effort_accept(e);
    }
}
