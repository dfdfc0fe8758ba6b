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
//! scales it. That is the **clear** objective ([`Objective::Clear`]): the plan is left
//! alone once the cost is zero.
//!
//! **Effort objective** ([`Objective::Effort`], [`Planner::with_objective`]): the least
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
//! [`LBFGS_MEMORY`] pairs `s = Δν_N`, `y = Δ∇Φ`, `H₀ = (sᵀy/yᵀy) I`; backtracking until
//! `Φ(ν_N + t d) ≤ Φ + 10⁻⁴ t ∇Φᵀd`). Every direction is a combination of projected
//! gradients, so `ν_N` stays in the null space. When `‖∇Φ‖₂` falls below the inner
//! tolerance `η · 2h‖ν‖₂` (η from 10⁻² down by ×0.1 per update), the multipliers take
//! `λ ← λ̃`, and `ρ` grows ×10 when the violation fell by less than a factor of four.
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
use crate::plan::active_set::{Member, WorkingSet};
use crate::plan::cost::{Objective, ObstacleCost};
use nalgebra::{Point2, Vector2};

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
        self.model.forward(&self.nu, &self.z0, &mut self.z);
        if let Some(e) = &mut self.effort {
            // The problem moved with its start: judge it afresh. The curvature pairs
            // stay, since the objective's Hessian does not depend on the start.
            e.converged = false;
            e.value = f64::NAN;
        }
        // The next iteration judges convergence, and the cost, on the moved plan.
        self.last_change = f64::INFINITY;
        self.cost_value = f64::NAN;
        true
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
            e.converged = false;
            e.value = f64::NAN;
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

    /// True once the last iteration found zero cost or moved no planned position by more
    /// than `tolerance` (m).
    pub fn is_converged(&self, tolerance: f64) -> bool {
        if let Some(e) = &self.effort {
            return e.converged;
        }
        self.cost_value == 0.0 || self.last_change < tolerance
    }

    /// Feed-forward input `ν_T(j)` of the current plan, in m/s² (`j < N`).
    pub fn input(&self, j: usize) -> Vector2<f64> {
        Vector2::new(self.nu[2 * j], self.nu[2 * j + 1])
    }

    /// Planned position and velocity `z_ff(j)` (eq. 27), `j = 0..=N`, in m and m/s.
    pub fn state(&self, j: usize) -> (Point2<f64>, Vector2<f64>) {
        let s: &[f64] = if j == 0 {
            &self.z0
        } else {
            &self.z[(j - 1) * 4..j * 4]
        };
        (Point2::new(s[0], s[1]), Vector2::new(s[2], s[3]))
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

/// The effort objective's state: the augmented Lagrangian's multipliers and weight,
/// the L-BFGS memory, and the buffers of one line-search trial, all allocated once.
#[derive(Clone, Debug)]
struct Effort {
    lambda: Vec<f64>,
    c: Vec<f64>,
    c_trial: Vec<f64>,
    rho: f64,
    grad: Vec<f64>,
    grad_trial: Vec<f64>,
    dir: Vec<f64>,
    nn_trial: Vec<f64>,
    nu_trial: Vec<f64>,
    z_trial: Vec<f64>,
    s: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    sy: Vec<f64>,
    alpha: Vec<f64>,
    len: usize,
    head: usize,
    gamma0: f64,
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

impl Effort {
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

/// Line-search trials per effort iteration (halving the step each time) unless
/// [`Planner::limit_line_search`] sets fewer.
pub const LINE_SEARCH_TRIALS: usize = 30;

/// `aᵀb` with eight independent partial sums (a sequential sum waits on every add's
/// latency; this one lets the adds overlap), in a fixed order, so deterministic.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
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
        if objective == Objective::Clear
            || self.cost.kind() != crate::plan::cost::CostKind::WholeArm
            || !start_clear
        {
            self.effort = None;
            return self;
        }
        let (n_in, n_out, n) = (
            self.model.input_len(),
            self.model.output_len(),
            self.model.samples(),
        );
        let h = self.model.sample_time();
        let penalty_curvature = self.sigma_max_sq * self.curvature;
        let rho = PENALTY_RATIO * 2.0 * h / penalty_curvature;
        self.effort = Some(Box::new(Effort {
            lambda: vec![0.0; 2 * n],
            c: vec![f64::INFINITY; 2 * n],
            c_trial: vec![f64::INFINITY; 2 * n],
            rho,
            grad: vec![0.0; n_in],
            grad_trial: vec![0.0; n_in],
            dir: vec![0.0; n_in],
            nn_trial: vec![0.0; n_in],
            nu_trial: vec![0.0; n_in],
            z_trial: vec![0.0; n_out],
            s: vec![vec![0.0; n_in]; LBFGS_MEMORY],
            y: vec![vec![0.0; n_in]; LBFGS_MEMORY],
            sy: vec![0.0; LBFGS_MEMORY],
            alpha: vec![0.0; LBFGS_MEMORY],
            len: 0,
            head: 0,
            gamma0: 1.0 / (2.0 * h + rho * penalty_curvature),
            value: f64::NAN,
            value_trial: f64::NAN,
            inner: 1e-2,
            last_violation: f64::INFINITY,
            converged: false,
            kkt: Kkt {
                stationarity: f64::INFINITY,
                violation: f64::INFINITY,
                complementarity: f64::INFINITY,
            },
            trials: LINE_SEARCH_TRIALS,
            working: self
                .cost
                .scene()
                .is_none()
                .then(|| Box::new(WorkingSet::new(self.decomposition.null_space_kernel()))),
            lambda_trial: vec![0.0; 2 * n],
            added: vec![false; 2 * n],
            exact: false,
            sqp_steps: 0,
        }));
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
        let penalty = self.cost.augmented(
            &e.z_trial,
            &e.lambda,
            e.rho,
            &mut e.c_trial,
            &mut self.grad_z,
        );
        e.value_trial = h * dot(&e.nn_trial, &e.nn_trial) + penalty;
    }

    /// The gradient of the last trial (the position gradient is still in `grad_z`).
    fn effort_trial_gradient(&mut self, e: &mut Effort) {
        let h = self.model.sample_time();
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut e.grad_trial);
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
        Kkt {
            stationarity: dot(&e.grad, &e.grad).sqrt() / scale.max(f64::MIN_POSITIVE),
            violation: violation.max(self.cost.reach_violation()),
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
                    .fold(self.cost.reach_violation(), |m, c| m.max(-c));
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
                t *= 0.5;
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
            e.len = 0;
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
            if ws.members.len() == crate::plan::active_set::WORKING_SET_CAPACITY {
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
        e.len = 0;
        e.dir.iter_mut().for_each(|d| *d = 0.0);
        self.effort_trial(e, 0.0);
        self.effort_trial_gradient(e);
        self.effort_accept(e);
        e.kkt = self.effort_kkt(e);
    }

    /// `d = −H g` by L-BFGS's two-loop recursion over the stored pairs.
    fn effort_direction(e: &mut Effort) {
        e.dir.copy_from_slice(&e.grad);
        let m = LBFGS_MEMORY;
        for k in 0..e.len {
            let i = (e.head + m - 1 - k) % m;
            let a = dot(&e.s[i], &e.dir) / e.sy[i];
            e.alpha[i] = a;
            e.dir.iter_mut().zip(&e.y[i]).for_each(|(d, y)| *d -= a * y);
        }
        let gamma = if e.len > 0 {
            let i = (e.head + m - 1) % m;
            e.sy[i] / dot(&e.y[i], &e.y[i])
        } else {
            e.gamma0
        };
        e.dir.iter_mut().for_each(|d| *d *= gamma);
        for k in (0..e.len).rev() {
            let i = (e.head + m - 1 - k) % m;
            let b = dot(&e.y[i], &e.dir) / e.sy[i];
            let a = e.alpha[i];
            e.dir
                .iter_mut()
                .zip(&e.s[i])
                .for_each(|(d, s)| *d += (a - b) * s);
        }
        e.dir.iter_mut().for_each(|d| *d = -*d);
    }

    /// One iteration of the effort objective (see the module doc): the KKT test, a
    /// multiplier update when the inner problem is solved, then one L-BFGS step with a
    /// backtracking (Armijo) line search. A converged plan is left alone. Allocates
    /// nothing.
    fn iterate_effort(&mut self) {
        self.iterations += 1;
        let Some(mut e) = self.effort.take() else {
            return;
        };
        if e.converged {
            self.last_change = 0.0;
            self.effort = Some(e);
            return;
        }
        if e.value.is_nan() {
            e.exact = false;
            e.sqp_steps = 0;
            self.effort_trial(&mut e, 0.0);
            self.effort_trial_gradient(&mut e);
            self.effort_accept(&mut e);
        }
        e.kkt = self.effort_kkt(&e);
        if e.kkt.violation <= FEASIBILITY_TOLERANCE
            && e.kkt.stationarity <= STATIONARITY_TOLERANCE
            && e.kkt.complementarity <= COMPLEMENTARITY_TOLERANCE
        {
            e.converged = true;
            self.last_change = 0.0;
            self.effort = Some(e);
            return;
        }
        if self.sqp_ready(&e) {
            if self.sqp_step(&mut e) {
                self.effort = Some(e);
                return;
            }
            // A failed step still counts against the budget; the augmented Lagrangian
            // moves the plan on, and a later iteration may try again.
            e.sqp_steps += 1;
        }
        if e.exact {
            // Back to the augmented Lagrangian, its multipliers the SQP's.
            self.leave_sqp(&mut e);
        }
        if e.kkt.stationarity <= e.inner {
            // The inner problem is solved to its tolerance: λ ← max(0, λ − ρc), and a
            // larger ρ when the violation fell by less than a factor of four.
            for (l, c) in e.lambda.iter_mut().zip(&e.c) {
                *l = if c.is_finite() {
                    (*l - e.rho * c).max(0.0)
                } else {
                    0.0
                };
            }
            if e.kkt.violation > 0.25 * e.last_violation {
                e.rho *= 10.0;
                e.gamma0 /= 10.0;
                e.len = 0;
            }
            e.last_violation = e.kkt.violation;
            e.inner = (e.inner * 0.1).max(0.5 * STATIONARITY_TOLERANCE);
            e.dir.iter_mut().for_each(|d| *d = 0.0);
            self.effort_trial(&mut e, 0.0);
            self.effort_trial_gradient(&mut e);
            self.effort_accept(&mut e);
        }
        Self::effort_direction(&mut e);
        let mut slope = dot(&e.grad, &e.dir);
        if slope.is_nan() || slope >= 0.0 {
            e.len = 0;
            Self::effort_direction(&mut e);
            slope = dot(&e.grad, &e.dir);
        }
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..e.trials {
            self.effort_trial(&mut e, t);
            if e.value_trial <= e.value + 1e-4 * t * slope {
                self.effort_trial_gradient(&mut e);
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            e.len = 0;
            self.last_change = 0.0;
            self.effort = Some(e);
            return;
        }
        let m = LBFGS_MEMORY;
        let i = e.head;
        for ((s, y), (d, (g1, g0))) in e.s[i]
            .iter_mut()
            .zip(e.y[i].iter_mut())
            .zip(e.dir.iter().zip(e.grad_trial.iter().zip(&e.grad)))
        {
            *s = t * d;
            *y = g1 - g0;
        }
        let sy = dot(&e.s[i], &e.y[i]);
        if sy > 1e-12 * dot(&e.y[i], &e.y[i]).sqrt() * dot(&e.s[i], &e.s[i]).sqrt() {
            e.sy[i] = sy;
            e.head = (e.head + 1) % m;
            e.len = (e.len + 1).min(m);
        }
        self.effort_accept(&mut e);
        self.effort = Some(e);
    }
}
