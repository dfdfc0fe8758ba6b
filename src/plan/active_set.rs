//! Active-set SQP steps that finish an effort plan ([`crate::plan::planner`]).
//!
//! Near its solution the effort problem is, to first order in the constraints, the QP
//!
//! ```text
//! min  h|ν_N'|²   s.t.  c_a + a_aᵀ(ν_N' − ν_N) ≥ 0,   a ∈ W,
//! a_a = Ξ Gᵀ Pᵀ e_{j_a} g_a,     g_a = ∇ₓ c_a  (constraint a's tip gradient at sample j_a),
//! ```
//!
//! over a working set `W` of constraints near the margin. Its objective's Hessian is
//! `2h I` on the null space, so its solution is `ν_N' = (2h)⁻¹ Σ μ_a a_a` — in the null
//! space by construction, the targets untouched — with the multipliers `μ ≥ 0` of the
//! small dual QP
//!
//! ```text
//! min_{μ ≥ 0}  ½ μᵀ M μ − bᵀ μ,     M_ab = k_Ξ(j_a, j_b) g_aᵀ g_b / (2h),
//!                                    b_a  = g_aᵀ (P G ν_N)(j_a) − c_a,
//! ```
//!
//! where `k_Ξ` is the closed-form position kernel of the null space
//! ([`NullSpaceKernel`], eqs. 6, 22–23): `a_aᵀ a_b = g_aᵀ [PGΞGᵀPᵀ](j_a, j_b) g_b`.
//! Building `M` costs O(|W|²·L), solving it a few Cholesky updates of size |W| (the
//! active constraints of a plan around an obstacle are a short arc of samples: 5–17 on
//! `fig1b`–`fig1d`, about 100 on `fig1e`), and the step itself one backward sweep
//! ([`crate::model::redundancy::Decomposition::projected_adjoint`]) of `Σ μ_a g_a`.
//! The dual is solved by the active-set method of Lawson and Hanson (*Solving Least
//! Squares Problems*, 1974, ch. 23, for `min ½μᵀMμ − bᵀμ` in place of NNLS), warm-started
//! from the multipliers already known. Every buffer is allocated once, for at most
//! [`WORKING_SET_CAPACITY`] constraints.

use crate::model::redundancy::NullSpaceKernel;
use nalgebra::Vector2;

/// Most constraints in the working set (count); a plan with more near the margin is
/// finished by the augmented Lagrangian alone.
pub const WORKING_SET_CAPACITY: usize = 256;

/// One constraint of the working set: sample `j ≥ 1`, link `i`, its value and tip
/// gradient at the current plan.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Member {
    pub sample: usize,
    pub link: usize,
    pub c: f64,
    pub g: Vector2<f64>,
}

/// The working set, the dual QP and its factor, allocated once (a clone too: see its
/// `Clone`).
#[derive(Debug)]
pub(crate) struct WorkingSet {
    pub kernel: NullSpaceKernel,
    pub members: Vec<Member>,
    /// The dual solution, one per member.
    pub mu: Vec<f64>,
    b: Vec<f64>,
    m: Vec<f64>,
    /// Cholesky factor (row-major, lower) of `M` on the free set, in `free`'s order.
    chol: Vec<f64>,
    free: Vec<usize>,
    is_free: Vec<bool>,
    s: Vec<f64>,
    y: Vec<f64>,
}

/// Diagonal shift of `M` relative to its largest diagonal entry: keeps the factor
/// positive definite when two constraints are nearly the same.
const RIDGE: f64 = 1e-10;

/// A copy with the full capacity of every buffer (a derived clone would give the
/// growing lists only their length, and the first step of the copy would allocate).
impl Clone for WorkingSet {
    fn clone(&self) -> Self {
        let with_capacity = |v: &[usize]| {
            let mut out = Vec::with_capacity(WORKING_SET_CAPACITY);
            out.extend_from_slice(v);
            out
        };
        let mut members = Vec::with_capacity(WORKING_SET_CAPACITY);
        members.extend_from_slice(&self.members);
        Self {
            kernel: self.kernel.clone(),
            members,
            mu: self.mu.clone(),
            b: self.b.clone(),
            m: self.m.clone(),
            chol: self.chol.clone(),
            free: with_capacity(&self.free),
            is_free: self.is_free.clone(),
            s: self.s.clone(),
            y: self.y.clone(),
        }
    }
}

impl WorkingSet {
    /// A working set for plans with the null-space kernel `kernel`.
    pub fn new(kernel: NullSpaceKernel) -> Self {
        let cap = WORKING_SET_CAPACITY;
        Self {
            kernel,
            members: Vec::with_capacity(cap),
            mu: vec![0.0; cap],
            b: vec![0.0; cap],
            m: vec![0.0; cap * cap],
            chol: vec![0.0; cap * cap],
            free: Vec::with_capacity(cap),
            is_free: vec![false; cap],
            s: vec![0.0; cap],
            y: vec![0.0; cap],
        }
    }

    /// Forms `M` and `b` for the members, `free_motion(j)` being `(P G ν_N)(j)`, and
    /// `h` the sample time. Members the null space cannot move (a zero row of `M`, as
    /// at a target sample) are dropped first, with their entries of `mu`.
    pub fn assemble(&mut self, h: f64, free_motion: impl Fn(usize) -> Vector2<f64>) {
        let kernel = &self.kernel;
        let largest = self
            .members
            .iter()
            .map(|a| kernel.at(a.sample, a.sample) * a.g.norm_squared())
            .fold(0.0f64, f64::max);
        let mut kept = 0;
        for r in 0..self.members.len() {
            let a = self.members[r];
            if kernel.at(a.sample, a.sample) * a.g.norm_squared() > 1e-9 * largest {
                self.members[kept] = a;
                self.mu[kept] = self.mu[r];
                kept += 1;
            }
        }
        self.members.truncate(kept);
        let n = kept;
        let scale = 1.0 / (2.0 * h);
        for (r, a) in self.members.iter().enumerate() {
            self.b[r] = a.g.dot(&free_motion(a.sample)) - a.c;
            for (col, other) in self.members.iter().enumerate().take(r + 1) {
                let v = scale * self.kernel.at(a.sample, other.sample) * a.g.dot(&other.g);
                self.m[r * n + col] = v;
                self.m[col * n + r] = v;
            }
        }
    }

    /// Solves the dual QP over the assembled members, warm-started from `mu` (entries
    /// `> 0` start free). False when the method did not finish in its iteration budget
    /// (`mu` then holds a feasible but not optimal point).
    pub fn solve(&mut self) -> bool {
        let n = self.members.len();
        if n == 0 {
            return true;
        }
        let ridge = RIDGE * (0..n).map(|i| self.m[i * n + i]).fold(0.0f64, f64::max);
        self.warm_start(n, ridge);
        let tolerance = 1e-12 * self.b[..n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for _ in 0..3 * n + 10 {
            let Some(entering) = self.most_violated(n, tolerance) else {
                return true;
            };
            self.free.push(entering);
            self.is_free[entering] = true;
            if !self.extend(ridge) {
                self.free.pop();
                self.is_free[entering] = false;
                return false;
            }
            self.descend_free(n, ridge);
        }
        false
    }

    /// Warm start: the free set of the known multipliers (`mu > 0`), with negative
    /// solutions dropped until the rest solve positive; `mu` then holds that solution
    /// (zero off the free set).
    fn warm_start(&mut self, n: usize, ridge: f64) {
        self.free.clear();
        for i in 0..n {
            self.is_free[i] = self.mu[i] > 0.0;
            if self.is_free[i] {
                self.free.push(i);
            }
            self.mu[i] = 0.0;
        }
        while !self.free.is_empty() {
            if !self.factor(ridge) {
                self.clear_free();
                break;
            }
            self.back_solve();
            if self.s[..self.free.len()].iter().all(|v| *v > 0.0) {
                for (k, &i) in self.free.iter().enumerate() {
                    self.mu[i] = self.s[k];
                }
                break;
            }
            let mut k = 0;
            while k < self.free.len() {
                if self.s[k] <= 0.0 {
                    let i = self.free.remove(k);
                    self.is_free[i] = false;
                    self.s.copy_within(k + 1.., k);
                } else {
                    k += 1;
                }
            }
        }
    }

    /// The most violated dual condition among the bound multipliers, above
    /// `tolerance`: `(b − Mμ)_i > 0` means raising `μ_i` lowers the dual objective.
    fn most_violated(&self, n: usize, tolerance: f64) -> Option<usize> {
        let mut best = None;
        let mut best_w = tolerance;
        for i in (0..n).filter(|&i| !self.is_free[i]) {
            let w = self.b[i] - (0..n).map(|k| self.m[i * n + k] * self.mu[k]).sum::<f64>();
            if w > best_w {
                best_w = w;
                best = Some(i);
            }
        }
        best
    }

    /// Moves `mu` toward the free set's solution `s`: all the way when every free `s`
    /// is positive, else to the first free multiplier that reaches zero, which leaves
    /// the free set; at most `n + 1` such steps.
    fn descend_free(&mut self, n: usize, ridge: f64) {
        for _ in 0..=n {
            self.back_solve();
            // The first free multiplier to reach zero on the way from μ to s.
            let mut alpha = 1.0f64;
            let mut blocking = None;
            for (k, &i) in self.free.iter().enumerate() {
                if self.s[k] <= 0.0 {
                    let mu = self.mu[i];
                    let ratio = if mu > 0.0 { mu / (mu - self.s[k]) } else { 0.0 };
                    if blocking.is_none() || ratio < alpha {
                        alpha = ratio.min(1.0);
                        blocking = Some(i);
                    }
                }
            }
            let Some(blocked) = blocking else {
                for (k, &i) in self.free.iter().enumerate() {
                    self.mu[i] = self.s[k];
                }
                break;
            };
            for (k, &i) in self.free.iter().enumerate() {
                self.mu[i] += alpha * (self.s[k] - self.mu[i]);
            }
            // Exactly zero where the step stopped, whatever the rounding.
            self.mu[blocked] = 0.0;
            let mut k = 0;
            while k < self.free.len() {
                let i = self.free[k];
                if self.mu[i] <= 0.0 {
                    self.mu[i] = 0.0;
                    self.is_free[i] = false;
                    self.free.remove(k);
                } else {
                    k += 1;
                }
            }
            if self.free.is_empty() || !self.factor(ridge) {
                break;
            }
        }
    }

    fn clear_free(&mut self) {
        for &i in &self.free {
            self.is_free[i] = false;
        }
        self.free.clear();
    }

    /// Cholesky factor of `M + ridge·I` on the free set, from scratch.
    fn factor(&mut self, ridge: f64) -> bool {
        let k = self.free.len();
        (0..k).all(|r| self.factor_row(r, ridge))
    }

    /// Appends the last free member's row to the factor (O(k²)).
    fn extend(&mut self, ridge: f64) -> bool {
        self.factor_row(self.free.len() - 1, ridge)
    }

    /// Row `r` of the factor from rows `0..r`.
    fn factor_row(&mut self, r: usize, ridge: f64) -> bool {
        let (n, cap) = (self.members.len(), WORKING_SET_CAPACITY);
        let i = self.free[r];
        for c in 0..=r {
            let j = self.free[c];
            let mut v = self.m[i * n + j] + if c == r { ridge } else { 0.0 };
            for t in 0..c {
                v -= self.chol[r * cap + t] * self.chol[c * cap + t];
            }
            if c == r {
                if v <= 0.0 {
                    return false;
                }
                self.chol[r * cap + r] = v.sqrt();
            } else {
                self.chol[r * cap + c] = v / self.chol[c * cap + c];
            }
        }
        true
    }

    /// `s = M_FF⁻¹ b_F` from the factor.
    fn back_solve(&mut self) {
        let (k, cap) = (self.free.len(), WORKING_SET_CAPACITY);
        for r in 0..k {
            let mut v = self.b[self.free[r]];
            for t in 0..r {
                v -= self.chol[r * cap + t] * self.y[t];
            }
            self.y[r] = v / self.chol[r * cap + r];
        }
        for r in (0..k).rev() {
            let mut v = self.y[r];
            for t in r + 1..k {
                v -= self.chol[t * cap + r] * self.s[t];
            }
            self.s[r] = v / self.chol[r * cap + r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A kernel-free check of the dual solver on random PSD problems: the result meets
    /// the QP's optimality conditions `μ ≥ 0`, `w = b − Mμ ≤ 0` where `μ = 0`, `w = 0`
    /// where `μ > 0`.
    #[test]
    fn dual_solution_meets_its_optimality_conditions() {
        let mut rng = crate::rng::SplitMix64::new(5);
        let model = crate::model::lifted::LiftedModel::new(0.01, 10, 2);
        let task = crate::model::task::Task::new(
            10,
            2,
            vec![crate::model::task::Target {
                sample: 10,
                position: vec![0.0, 0.0],
                velocity: vec![0.0, 0.0],
            }],
        )
        .unwrap();
        let kernel = crate::model::redundancy::Decomposition::new(model, &task)
            .unwrap()
            .null_space_kernel();
        for round in 0..200 {
            let mut ws = WorkingSet::new(kernel.clone());
            let n = 1 + round % 30;
            // M = AᵀA with A random (rank 6 in every third round: semidefinite).
            let rank = if round % 3 == 0 { 6 } else { n };
            let a: Vec<f64> = (0..rank * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            for _ in 0..n {
                ws.members.push(Member {
                    sample: 1,
                    link: 0,
                    c: 0.0,
                    g: Vector2::zeros(),
                });
            }
            // b = Aᵀr lies in M's range, so the dual is bounded below (as it is for the
            // planner, where M = AAᵀ and b = Aν − c).
            let residual: Vec<f64> = (0..rank).map(|_| rng.uniform(-1.0, 1.0)).collect();
            for r in 0..n {
                ws.b[r] = (0..rank).map(|t| a[t * n + r] * residual[t]).sum();
                ws.mu[r] = if rng.uniform(0.0, 1.0) < 0.3 {
                    1.0
                } else {
                    0.0
                };
                for c in 0..n {
                    ws.m[r * n + c] = (0..rank).map(|t| a[t * n + r] * a[t * n + c]).sum();
                }
            }
            assert!(ws.solve(), "round {round}: no solution");
            let scale = ws.b[..n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                let w = ws.b[i] - (0..n).map(|k| ws.m[i * n + k] * ws.mu[k]).sum::<f64>();
                assert!(ws.mu[i] >= 0.0);
                if ws.mu[i] > 0.0 {
                    assert!(w.abs() <= 1e-6 * scale, "round {round}: w = {w} at μ > 0");
                } else {
                    assert!(w <= 1e-9 * scale, "round {round}: w = {w} at μ = 0");
                }
            }
        }
    }
}
