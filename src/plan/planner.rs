//! The null-space learning planner (eqs. 21–27).
//!
//! The lifted input is `ν_T = ν_R* + ν_N` (eq. 26) with `ν_R*` the least-norm input that
//! meets the targets (eq. 21) and `ν_N = Ξ ν_O` in the null space of `ΦG` (eq. 23).
//! Because `Ξ` is a projector, the planner iterates `ν_N` directly (ERRATA, eq. 24):
//!
//! ```text
//! z^k   = G (ν_R* + ν_N^k) + H z(0)                      (eq. 27, the plan z_ff)
//! ν_N^{k+1} = ν_N^k − α Ξ Gᵀ Pᵀ ∇ₓJ₂(P z^k)             (eq. 24)
//! ```
//!
//! where `P` takes the positions out of `z`. The targets are met by every iterate,
//! whatever the step, because `ΦGΞ = 0`.
//!
//! **Cost of an iteration**: O(N) time, no allocation, four passes over the horizon:
//! the cost and its gradient at every sample ([`ObstacleCost::evaluate`]), the backward
//! sweep of `Gᵀ` that also gathers `ΦGGᵀ∇` ([`Decomposition::projected_adjoint`]), the
//! projection's correction (linear in the sample index between targets), and one
//! forward pass that updates `ν_N`, forms `ν` and simulates the new plan (eq. 6).
//!
//! **Step size** (eq. 25, read as in ERRATA): for a cost with `L_c`-Lipschitz gradient in
//! the planned positions, the cost of `ν_N` has a gradient that is `σ̄²(PGΞ)·L_c`
//! Lipschitz, and gradient descent decreases it for `α < 2/(σ̄²(PGΞ) L_c)`. The planner
//! takes `α = step_scale / (σ̄²(PGΞ) L_c)`, with `σ̄²(PGΞ)` from power iteration and `L_c`
//! from [`ObstacleCost::curvature_bound`]; `step_scale` (default 1, the bound is 2)
//! scales it. That is the **clear** objective ([`Objective::Clear`](crate::plan::cost::Objective::Clear)): the plan is left
//! alone once the cost is zero.
//!
//! **Effort objective** ([`Objective::Effort`](crate::plan::cost::Objective::Effort), [`Planner::with_objective`]): the least
//! effort at the margin,
//!
//! ```text
//! min  E = h·Σ|ν(j)|² = h(|ν_R*|² + |ν_N|²)      (ν_R* lies in the row space of ΦG)
//! s.t. c(j, i) = min_k d_ik(x(j)) − δ ≥ 0,      j = 1..N, link i = 0, 1,
//! ```
//!
//! the targets holding by construction. The constraints enter an augmented Lagrangian
//! with one multiplier `λ(j, i) ≥ 0` per sample and link (allocated once) and a weight
//! `ρ` (Rockafellar's form, [`crate::plan::cost::augmented_term`]):
//!
//! ```text
//! Φ(ν_N) = h|ν_N|² + Σ ψ(c(j, i), λ(j, i)),   ψ(c, λ) = −λc + ρc²/2 if ρc < λ, else −λ²/(2ρ)
//! ∇Φ     = 2hν_N − Ξ Gᵀ Pᵀ Σ λ̃(j, i) ∇ₓc(j, i),   λ̃ = max(0, λ − ρc),
//! ```
//!
//! so `∇Φ` *is* the Lagrangian's gradient at the multipliers `λ̃ ≥ 0`, and the KKT test
//! reads off the iterate: converged when the largest violation `max(0, −c)` is at most
//! [`FEASIBILITY_TOLERANCE`] (5 µm), `‖∇Φ‖₂ ≤` [`STATIONARITY_TOLERANCE`]` · 2h‖ν‖₂`
//! and `Σ λ̃|c| ≤` [`COMPLEMENTARITY_TOLERANCE`]` · E` ([`Kkt`]).
//! Each iteration takes one L-BFGS step on `Φ` in `ν_N` (two-loop recursion over
//! [`LBFGS_MEMORY`] pairs `s = Δν_N`, `y = Δ∇Φ`, `H₀ = (sᵀy/yᵀy) I`; backtracking by
//! [`BACKTRACK`] until `Φ(ν_N + t d) ≤ Φ + 10⁻⁴ t ∇Φᵀd`, [`ARMIJO`]). Every direction is
//! a combination of projected gradients, so `ν_N` stays in the null space. When `‖∇Φ‖₂`
//! falls below the inner tolerance `η · 2h‖ν‖₂` (η from 10⁻², [`INNER_TOLERANCE_START`],
//! down by ×0.1 per update, [`INNER_TOLERANCE_DECREASE`]), the multipliers take
//! `λ ← λ̃`, and `ρ` grows ×10 ([`PENALTY_GROWTH`]) when the violation fell by less than
//! a factor of four ([`VIOLATION_DECREASE`]).
//! `ρ` starts where the penalty's curvature `ρ σ̄²(PGΞ) L_c` is [`PENALTY_RATIO`] times
//! the objective's `2h`. A converged plan is a fixed point and is left alone (later
//! iterations return at once) until [`Planner::restart_from`] moves its start.
//!
//! **SQP finish** ([`crate::plan::active_set`]): the augmented Lagrangian finds the
//! neighbourhood of the solution in a few iterations but creeps through its last digits,
//! its penalty being stiff (`ρ`'s curvature is 10⁵ times the objective's). So once its
//! plan violates no constraint by more than [`SQP_ENTRY`] and some constraint carries a
//! multiplier, each iteration is instead an SQP step on the constraints within the
//! margin `W` (static scenes): with the constraints linearised,
//!
//! ```text
//! ν_N' = (2h)⁻¹ Ξ Gᵀ Pᵀ Σ_{a∈W} μ_a e_{j_a} ∇ₓc_a,     μ = argmin_{μ≥0} ½μᵀMμ − bᵀμ,
//! M_ab = k_Ξ(j_a, j_b) ∇ₓc_aᵀ∇ₓc_b / (2h),               b_a = ∇ₓc_aᵀ (PGν_N)(j_a) − c_a,
//! ```
//!
//! `k_Ξ` being the null space's position kernel in closed form
//! ([`crate::model::redundancy::NullSpaceKernel`]), so the step is a small dense QP in
//! the multipliers plus one backward sweep, and it stays in the null space. The step is
//! halved (at most [`SQP_BACKTRACKS`] times) until no constraint is violated by more
//! than [`SQP_ENTRY`]; when no halving is, the constraints the full step violated join
//! `W` and the QP is solved again (at most [`SQP_ROUNDS`] rounds). After an SQP step the
//! multipliers are the QP's `μ` and the KKT test reads `‖2hν_N − ΞGᵀPᵀ Σ μ_a ∇ₓc_a(x')‖`
//! at the new plan `x'`. Two to ten steps finish `fig1b`–`fig1e`. A step that fails
//! (the working set over [`crate::plan::active_set::WORKING_SET_CAPACITY`], or no round
//! near feasible) hands the plan back to the augmented Lagrangian, warm-started with
//! `μ`; a problem gets at most [`SQP_STEPS`] attempts.

use crate::model::lifted::LiftedModel;
use crate::model::redundancy::Decomposition;
use crate::model::task::Task;
use crate::plan::cost::ObstacleCost;
use effort::Effort;
use nalgebra::{Point2, Vector2};

mod effort;

pub use effort::{
    Kkt, ARMIJO, BACKTRACK, COMPLEMENTARITY_TOLERANCE, EVALUATION_BUDGET, FEASIBILITY_TOLERANCE,
    INNER_TOLERANCE_DECREASE, INNER_TOLERANCE_FLOOR, INNER_TOLERANCE_START, LBFGS_MEMORY,
    LINE_SEARCH_TRIALS, PENALTY_GROWTH, PENALTY_RATIO, SQP_BACKTRACKS, SQP_ENTRY, SQP_ROUNDS,
    SQP_STEPS, STATIONARITY_TOLERANCE, VIOLATION_DECREASE,
};

/// Largest number of power iterations for `σ̄²(PGΞ)`.
const POWER_ITERATIONS: usize = 200;

/// Power iteration stops once its estimate changes by less than this fraction. The
/// estimate settles to rounding within about ten iterations (the spectrum of `PGΞ`
/// falls off fast: a double integrator's singular values go as 1/k²).
const POWER_TOLERANCE: f64 = 1e-12;

/// Why a planner cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The task and the lifted model disagree on the horizon or the axes.
    #[error("the task does not fit the lifted model")]
    Mismatch,
    /// The Gram matrix `ΦG(ΦG)ᵀ` is not positive definite.
    #[error("the task's Gram matrix is singular")]
    Singular,
}

/// The planner's state: the current null-space input, the plan it gives, and the
/// working memory of one iteration.
#[derive(Clone, Debug)]
pub struct Planner {
    model: LiftedModel,
    decomposition: Decomposition,
    cost: ObstacleCost,
    z0: [f64; 4],
    nu_r: Vec<f64>,
    nu_n: Vec<f64>,
    nu: Vec<f64>,
    z: Vec<f64>,
    z_next: Vec<f64>,
    grad_z: Vec<f64>,
    grad_nu: Vec<f64>,
    step: f64,
    sigma_max_sq: f64,
    curvature: f64,
    cost_value: f64,
    iterations: usize,
    last_change: f64,
    /// Set by [`Planner::with_restart`]: `ν_R*` as an affine map of the start state.
    restart: Option<Box<Restart>>,
    /// Set by [`Planner::with_objective`] for [`Objective::Effort`]: the augmented
    /// Lagrangian's multipliers and the L-BFGS working memory.
    effort: Option<Box<Effort>>,
    /// The joint angles at every target (inverse kinematics on the start's branch): the
    /// plan's fixed poses, which the regime bounds must allow.
    ends: Vec<Vector2<f64>>,
    /// Set by [`Planner::correct_range`]: the correction of the served plan.
    correction: Option<Box<Correction>>,
}

/// A target-space correction of the served plan ([`Planner::correct_range`]): the input
/// `(ΦG)† c` (m/s², layout of `ν`) and the states it adds from a zero start (m, m/s,
/// layout of `z`, eq. 27).
#[derive(Clone, Debug)]
struct Correction {
    nu: Vec<f64>,
    z: Vec<f64>,
}

/// `ν_R*(z0) = base + Σ_i z0_i · basis_i` (eq. 21 is linear in `z_ref − ΦH z(0)`).
#[derive(Clone, Debug)]
struct Restart {
    base: Vec<f64>,
    basis: [Vec<f64>; 4],
}

impl Planner {
    /// A planner for `task` from the start state `z0 = [x; ẋ]` (m, m/s) of a planar
    /// (two-axis) end-effector, minimising `cost`, with the step scaled by `step_scale`.
    pub fn new(
        model: LiftedModel,
        task: &Task,
        cost: ObstacleCost,
        z0: [f64; 4],
        step_scale: f64,
    ) -> Result<Self, PlanError> {
        if model.axes() != 2 || task.axes() != 2 || task.samples() != model.samples() {
            return Err(PlanError::Mismatch);
        }
        let mut decomposition = Decomposition::new(model, task).ok_or(PlanError::Singular)?;
        let nu_r = decomposition.tracking_input(task, &z0);
        let (n_in, n_out) = (model.input_len(), model.output_len());
        let mut planner = Self {
            model,
            decomposition,
            cost,
            z0,
            nu: nu_r.clone(),
            nu_r,
            nu_n: vec![0.0; n_in],
            z: vec![0.0; n_out],
            z_next: vec![0.0; n_out],
            grad_z: vec![0.0; n_out],
            grad_nu: vec![0.0; n_in],
            step: 0.0,
            sigma_max_sq: 0.0,
            curvature: 0.0,
            cost_value: f64::NAN,
            iterations: 0,
            last_change: f64::INFINITY,
            restart: None,
            effort: None,
            ends: Vec::new(),
            correction: None,
        };
        planner
            .model
            .forward(&planner.nu, &planner.z0, &mut planner.z);
        planner.sigma_max_sq = planner.null_space_gain();
        let q_start = planner.cost.planned_q(0);
        let last = task.targets().last().map(|t| t.position.clone());
        let mut configurations = vec![q_start];
        if let Some(p) = last {
            let robot = planner.cost.clearance().robot();
            let branch = crate::model::arm::ElbowBranch::of(&q_start);
            if let Some(q) = robot.inverse_kinematics(&Point2::new(p[0], p[1]), branch, q_start[0])
            {
                configurations.push(q);
            }
        }
        planner.curvature = planner.cost.curvature_bound(&configurations);
        planner.ends = task
            .targets()
            .iter()
            .filter_map(|t| {
                let robot = planner.cost.clearance().robot();
                let branch = crate::model::arm::ElbowBranch::of(&q_start);
                let p = Point2::new(t.position[0], t.position[1]);
                robot.inverse_kinematics(&p, branch, q_start[0])
            })
            .collect();
        planner.step = step_scale / (planner.sigma_max_sq * planner.curvature);
        Ok(planner)
    }

    /// `σ̄²(PGΞ)` by power iteration on `ΞGᵀPᵀPGΞ`, from a fixed start vector, until
    /// the estimate settles ([`POWER_TOLERANCE`]).
    fn null_space_gain(&mut self) -> f64 {
        let n_in = self.model.input_len();
        let mut v: Vec<f64> = (0..n_in).map(|i| 1.0 + (i as f64 * 0.37).sin()).collect();
        let mut zbuf = vec![0.0; self.model.output_len()];
        let mut w = vec![0.0; n_in];
        let zero = [0.0; 4];
        let mut estimate: f64 = 0.0;
        for _ in 0..POWER_ITERATIONS {
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm == 0.0 {
                return 0.0;
            }
            v.iter_mut().for_each(|x| *x /= norm);
            self.decomposition.project(&mut v);
            self.model.forward(&v, &zero, &mut zbuf);
            for s in zbuf.chunks_mut(4) {
                s[2] = 0.0;
                s[3] = 0.0;
            }
            self.decomposition.projected_adjoint(&zbuf, &mut w);
            let previous = estimate;
            estimate = w.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>();
            std::mem::swap(&mut v, &mut w);
            if (estimate - previous).abs() <= POWER_TOLERANCE * estimate.abs() {
                break;
            }
        }
        // Power iteration approaches σ̄² from below; a small allowance keeps α inside
        // the bound.
        estimate * 1.01
    }

    /// One learning iteration (eq. 24): evaluates the cost of the current plan, steps
    /// `ν_N` along the projected negative gradient, and re-plans. Allocates nothing.
    pub fn iterate(&mut self) {
        if self.effort.is_some() {
            self.iterate_effort();
            return;
        }
        self.cost_value = self.cost.evaluate(&self.z, &mut self.grad_z);
        self.iterations += 1;
        if self.cost_value == 0.0 {
            self.last_change = 0.0;
            return;
        }
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut self.grad_nu);
        self.step_and_replan();
    }

    /// `ν_N −= α g`, `ν = ν_R* + ν_N` (eqs. 24, 26) and the new plan `z = G ν + H z(0)`
    /// (eq. 27, the forward sweep of [`LiftedModel::forward`]) in one pass, with the
    /// largest change of a planned position.
    fn step_and_replan(&mut self) {
        let h = self.model.sample_time();
        let half_h2 = 0.5 * h * h;
        let step = self.step;
        let [mut x0, mut x1, mut v0, mut v1] = self.z0;
        let mut change: f64 = 0.0;
        for ((((nu, nn), r), g), (z, old)) in self
            .nu
            .chunks_exact_mut(2)
            .zip(self.nu_n.chunks_exact_mut(2))
            .zip(self.nu_r.chunks_exact(2))
            .zip(self.grad_nu.chunks_exact(2))
            .zip(self.z_next.chunks_exact_mut(4).zip(self.z.chunks_exact(4)))
        {
            nn[0] -= step * g[0];
            nn[1] -= step * g[1];
            nu[0] = r[0] + nn[0];
            nu[1] = r[1] + nn[1];
            x0 += h * v0 + half_h2 * nu[0];
            v0 += h * nu[0];
            x1 += h * v1 + half_h2 * nu[1];
            v1 += h * nu[1];
            z[0] = x0;
            z[1] = x1;
            z[2] = v0;
            z[3] = v1;
            change = change.max((x0 - old[0]).abs()).max((x1 - old[1]).abs());
        }
        self.last_change = change;
        std::mem::swap(&mut self.z, &mut self.z_next);
    }

    /// Iterates until the plan clears every obstacle (zero cost) or the largest change of
    /// a planned position in one iteration falls below `tolerance` (m), at most
    /// `max_iterations` times. Returns the number of iterations taken.
    pub fn converge(&mut self, max_iterations: usize, tolerance: f64) -> usize {
        let start = self.iterations;
        for _ in 0..max_iterations {
            self.iterate();
            if self.is_converged(tolerance) {
                break;
            }
        }
        self.iterations - start
    }

    /// Makes the plan's start movable ([`Planner::restart_from`]) for `task`, the task
    /// this planner was built for: stores `ν_R*` as an affine map of the start state
    /// (five tracking inputs, O(N) each, at set-up).
    pub fn with_restart(mut self, task: &Task) -> Self {
        let base = self.decomposition.tracking_input(task, &[0.0; 4]);
        let basis = std::array::from_fn(|i| {
            let mut unit = [0.0; 4];
            unit[i] = 1.0;
            let mut e = self.decomposition.tracking_input(task, &unit);
            for (e, b) in e.iter_mut().zip(&base) {
                *e -= b;
            }
            e
        });
        self.restart = Some(Box::new(Restart { base, basis }));
        self
    }

    /// Moves the plan's start state to `z0 = [x; ẋ]` (m, m/s), keeping the learned
    /// `ν_N`: `ν_N` lies in the null space of `ΦG`, which does not depend on `z(0)`
    /// (eq. 23), so only `ν_R*` changes (eq. 21), and the new plan meets the targets
    /// exactly from the new start. O(N); allocates nothing. Returns `false` (and changes
    /// nothing) unless [`Planner::with_restart`] made the start movable.
    pub fn restart_from(&mut self, z0: [f64; 4]) -> bool {
        let Some(r) = &self.restart else {
            return false;
        };
        for (k, (nu, (nu_r, nu_n))) in self
            .nu
            .iter_mut()
            .zip(self.nu_r.iter_mut().zip(&self.nu_n))
            .enumerate()
        {
            *nu_r = r.base[k]
                + z0[0] * r.basis[0][k]
                + z0[1] * r.basis[1][k]
                + z0[2] * r.basis[2][k]
                + z0[3] * r.basis[3][k];
            *nu = *nu_r + nu_n;
        }
        self.z0 = z0;
        self.moved();
        true
    }

    /// After the start or the range input moved: simulates the plan of the new `ν`
    /// (eq. 27), and leaves convergence, the cost and an effort problem to be judged
    /// afresh on it by the next iteration. The effort's curvature pairs stay, since the
    /// objective's Hessian depends on neither.
    fn moved(&mut self) {
        self.model.forward(&self.nu, &self.z0, &mut self.z);
        if let Some(e) = &mut self.effort {
            e.judge_afresh();
        }
        self.last_change = f64::INFINITY;
        self.cost_value = f64::NAN;
    }

    /// Takes a measurement of the moving obstacles at `t` (s), the plan's sample 0 being
    /// at `t_plan0` (s) ([`ObstacleCost::observe`]): the problem changed with the
    /// scene, so a converged plan is judged afresh by the next iteration (the L-BFGS
    /// pairs stay; a direction that is no longer one of descent resets them). The
    /// samples before the current one were executed: the effort objective pins them
    /// ([`ObstacleCost::pin`]). Does nothing for a static scene. Allocates nothing.
    pub fn observe_obstacles(
        &mut self,
        t: f64,
        t_plan0: f64,
        states: &[crate::geometry::motion::ObstacleState],
    ) {
        if !self.cost.observe(t, t_plan0, states) {
            return;
        }
        // Samples before the current one were executed: pin them (planned sample `s`
        // is `z` entry `s − 1`).
        let h = self.model.sample_time();
        let now = ((t - t_plan0) / h).round().max(0.0) as usize;
        self.cost.pin(&self.z, now.saturating_sub(1));
        if let Some(e) = &mut self.effort {
            e.judge_afresh();
        }
        self.last_change = f64::INFINITY;
        self.cost_value = f64::NAN;
    }

    /// Seeds the learning with a reference input `nu_ref` (m/s², layout of `ν`), e.g.
    /// the input that makes the plan follow a global route ([`crate::plan::route`]):
    /// `ν_N = Ξ (ν_ref − ν_R*)` (eq. 23), so that `ν = ν_R* + ν_N` (eq. 26) is the input
    /// closest to `ν_ref`, in the input norm, of all that meet the targets exactly, and
    /// equals `ν_ref` when `ν_ref` meets them. Re-plans (eq. 27); the next iteration
    /// judges convergence and the cost afresh. O(N·L). Returns `false` (and changes
    /// nothing) when `nu_ref` has the wrong length.
    pub fn seed_null_space(&mut self, nu_ref: &[f64]) -> bool {
        if nu_ref.len() != self.nu_n.len() {
            return false;
        }
        for ((nn, r), x) in self.nu_n.iter_mut().zip(&self.nu_r).zip(nu_ref) {
            *nn = x - r;
        }
        self.decomposition.project(&mut self.nu_n);
        for ((nu, r), nn) in self.nu.iter_mut().zip(&self.nu_r).zip(&self.nu_n) {
            *nu = r + nn;
        }
        self.model.forward(&self.nu, &self.z0, &mut self.z);
        self.last_change = f64::INFINITY;
        self.cost_value = f64::NAN;
        true
    }

    /// Corrects the tracking input by `c` in target space (`p·L` entries, stacked as
    /// `z_ref`, eq. 17): the served input ([`Planner::input`]) and plan
    /// ([`Planner::state`]) become `ν + (ΦG)† c` (eq. 21, through the Gram block, O(N·L))
    /// and `z + G (ΦG)† c`, so the served targets move by `c`; corrections add up. The
    /// learning works on the plan without the correction, so its `ν_N` (which cannot
    /// move the targets, eq. 23) and its convergence are those of the uncorrected
    /// targets: the plan whose clearance is learned is the one the arm is made to meet
    /// at the targets, while the served plan is offset by what the model error moves the
    /// arm off it. The learning-across-trials update of the paper's ref. \[7\] passes
    /// `c = Σ β e` (the run layer's `trials` module). Returns `false` (and changes
    /// nothing) when `c` has the wrong length.
    pub fn correct_range(&mut self, c: &[f64]) -> bool {
        if c.len() != 2 * self.model.axes() * self.decomposition.target_count() {
            return false;
        }
        let mut nu = vec![0.0; self.nu.len()];
        self.decomposition.add_range_input(c, &mut nu);
        let mut z = vec![0.0; self.z.len()];
        self.model.forward(&nu, &[0.0; 4], &mut z);
        match &mut self.correction {
            Some(k) => {
                k.nu.iter_mut().zip(&nu).for_each(|(a, b)| *a += b);
                k.z.iter_mut().zip(&z).for_each(|(a, b)| *a += b);
            }
            None => self.correction = Some(Box::new(Correction { nu, z })),
        }
        true
    }

    /// Corrects the tracking input of the plan the learning works on by `c` in target
    /// space: `ν_R ← ν_R + (ΦG)† c` (eq. 21), keeping `ν_N`, and re-plans (eq. 27), so
    /// that the next iterations learn the clearance of the corrected plan (unlike
    /// [`Planner::correct_range`], which serves the correction on top of the learned
    /// plan). Returns `false` (and changes nothing) when `c` has the wrong length.
    pub fn correct_learned_range(&mut self, c: &[f64]) -> bool {
        if c.len() != 2 * self.model.axes() * self.decomposition.target_count() {
            return false;
        }
        self.decomposition.add_range_input(c, &mut self.nu_r);
        for ((nu, r), nn) in self.nu.iter_mut().zip(&self.nu_r).zip(&self.nu_n) {
            *nu = r + nn;
        }
        self.moved();
        true
    }

    /// True once the last iteration found zero cost or moved no planned position by more
    /// than `tolerance` (m).
    pub fn is_converged(&self, tolerance: f64) -> bool {
        if let Some(e) = &self.effort {
            return e.is_converged();
        }
        self.cost_value == 0.0 || self.last_change < tolerance
    }

    /// Feed-forward input `ν_T(j)` of the current plan, in m/s² (`j < N`), as served:
    /// with the correction of [`Planner::correct_range`].
    pub fn input(&self, j: usize) -> Vector2<f64> {
        let nu = Vector2::new(self.nu[2 * j], self.nu[2 * j + 1]);
        match &self.correction {
            Some(k) => nu + Vector2::new(k.nu[2 * j], k.nu[2 * j + 1]),
            None => nu,
        }
    }

    /// Planned position and velocity `z_ff(j)` (eq. 27), `j = 0..=N`, in m and m/s, as
    /// served: with the correction of [`Planner::correct_range`].
    pub fn state(&self, j: usize) -> (Point2<f64>, Vector2<f64>) {
        let (x, v) = self.learned_state(j);
        match (&self.correction, j) {
            (Some(k), 1..) => {
                let d = &k.z[(j - 1) * 4..j * 4];
                (x + Vector2::new(d[0], d[1]), v + Vector2::new(d[2], d[3]))
            }
            _ => (x, v),
        }
    }

    /// Planned position and velocity `z_ff(j)` (eq. 27), `j = 0..=N`, in m and m/s, of
    /// the plan the learning works on (without the correction of
    /// [`Planner::correct_range`]: its clearance is the one learned).
    pub fn learned_state(&self, j: usize) -> (Point2<f64>, Vector2<f64>) {
        let s: &[f64] = if j == 0 {
            &self.z0
        } else {
            &self.z[(j - 1) * 4..j * 4]
        };
        (Point2::new(s[0], s[1]), Vector2::new(s[2], s[3]))
    }

    /// The target samples `w_1 < … < w_L` the plan meets by construction (eq. 21):
    /// the via points' and the final one.
    pub fn target_samples(&self) -> &[usize] {
        self.decomposition.target_samples()
    }

    /// The lifted model.
    pub fn model(&self) -> &LiftedModel {
        &self.model
    }

    /// The obstacle cost being minimised.
    pub fn cost(&self) -> &ObstacleCost {
        &self.cost
    }

    /// The cost `J₂` of the plan at the start of the last iteration.
    pub fn cost_value(&self) -> f64 {
        self.cost_value
    }

    /// Learning iterations taken so far.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The gradient step `α` (eq. 25, see the module doc).
    pub fn step_size(&self) -> f64 {
        self.step
    }

    /// `σ̄²(PGΞ)`, the squared gain from null-space input to planned positions.
    pub fn null_space_gain_sq(&self) -> f64 {
        self.sigma_max_sq
    }

    /// The cost's curvature bound `L_c` used for the step.
    pub fn curvature_bound(&self) -> f64 {
        self.curvature
    }

    /// The least-norm tracking input `ν_R*` (eq. 21).
    pub fn tracking_input(&self) -> &[f64] {
        &self.nu_r
    }

    /// The current null-space input `ν_N`.
    pub fn null_space_input(&self) -> &[f64] {
        &self.nu_n
    }

    /// The current plan `z_ff` for samples `1..=N` (layout of [`LiftedModel`]).
    pub fn plan(&self) -> &[f64] {
        &self.z
    }
}
