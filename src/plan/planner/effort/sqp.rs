//! The active-set SQP steps of the effort objective ([`crate::plan::active_set`]): when
//! to take one, the step with its working set, and the Lagrangian's gradient at the
//! QP's multipliers.

use super::{
    Effort, BACKTRACK, SQP_BACKTRACKS, SQP_ENTRY, SQP_GRADIENT_REACH, SQP_ROUNDS, SQP_STEPS,
};
use crate::plan::active_set::{Member, WorkingSet};
use crate::plan::planner::Planner;
use nalgebra::{Point2, Vector2};

impl Planner {
    /// Whether the next effort iteration is an SQP step ([`crate::plan::active_set`]):
    /// a static scene, every tip in reach, the plan within [`SQP_ENTRY`] of feasible
    /// with some constraint active, and SQP steps left.
    pub(super) fn sqp_ready(&self, e: &Effort) -> bool {
        if e.working.is_none()
            || e.sqp_steps >= SQP_STEPS
            || self.cost.reach_violation() > 0.0
            || e.kkt.violation > SQP_ENTRY
            || (e.regime_active() && !e.regime_sqp)
        {
            return false;
        }
        e.exact
            || e.kkt.violation > 0.0
            || (e.regime_sqp && e.regime_active())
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
    pub(super) fn sqp_step(&mut self, e: &mut Effort) -> bool {
        let Some(mut ws) = e.working.take() else {
            return false;
        };
        e.added.iter_mut().for_each(|a| *a = false);
        e.added_r.iter_mut().for_each(|a| *a = false);
        let mut accepted = false;
        for _ in 0..SQP_ROUNDS {
            let mut grew = false;
            if !self.sqp_direction(e, &mut ws) {
                break;
            }
            self.swap_sqp_multipliers(e);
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
                    grew |= e.regime_sqp && Self::add_violated_regime(e);
                }
                t *= BACKTRACK;
            }
            if accepted {
                break;
            }
            self.swap_sqp_multipliers(e);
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
            if ws.members.len() == ws.capacity() {
                return false;
            }
            ws.mu[ws.members.len()] = e.multiplier(e.lambda[entry], e.c[entry]);
            ws.members.push(Member {
                sample,
                link,
                c,
                g,
                regime: None,
            });
        }
        if e.regime_sqp && !self.regime_members(e, ws) {
            return false;
        }
        // (P G ν_N)(j): the plan's motion due to ν_N alone, from a zero start.
        self.model.forward(&self.nu_n, &[0.0; 4], &mut e.z_trial);
        let (free, nu_n) = (&e.z_trial, &self.nu_n);
        ws.assemble(h, |j| {
            let at = |k: usize| Vector2::new(free[(j - 1) * P + k], free[(j - 1) * P + k + 1]);
            let u = nu_n
                .get(2 * j..2 * j + 2)
                .map_or(Vector2::zeros(), |n| Vector2::new(n[0], n[1]));
            match j {
                0 => [Vector2::zeros(), Vector2::zeros(), u],
                _ => [at(0), at(2), u],
            }
        });
        if !ws.solve() {
            return false;
        }
        self.sqp_plan(e, ws);
        true
    }

    /// `ν_N' − ν_N` into `dir` from the dual's `μ` (into `lambda_trial` and
    /// `lambda_r_trial`): `ν_N' = (2h)⁻¹ Ξ(GᵀPᵀ Σ μ_a g_a + Σ μ_a ∇_ν c_a)`.
    fn sqp_plan(&mut self, e: &mut Effort, ws: &WorkingSet) {
        const P: usize = 4;
        let h = self.model.sample_time();
        self.grad_z.iter_mut().for_each(|v| *v = 0.0);
        e.lambda_trial.iter_mut().for_each(|l| *l = 0.0);
        e.lambda_r_trial.iter_mut().for_each(|l| *l = 0.0);
        e.grad_nu.iter_mut().for_each(|g| *g = 0.0);
        for (a, mu) in ws.members.iter().zip(&ws.mu) {
            if let Some((gv, gu, i)) = a.regime {
                let grads = (&mut self.grad_z[..], &mut e.grad_nu[..]);
                Self::push_regime_gradient(grads, a.sample, (a.g, gv, gu), mu / (2.0 * h));
                e.lambda_r_trial[i] = *mu;
                continue;
            }
            let row = (a.sample - 1) * P;
            self.grad_z[row] += mu * a.g.x / (2.0 * h);
            self.grad_z[row + 1] += mu * a.g.y / (2.0 * h);
            e.lambda_trial[2 * (a.sample - 1) + a.link] = *mu;
        }
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut e.dir);
        if e.regime_sqp {
            self.decomposition.project(&mut e.grad_nu);
            for (d, g) in e.dir.iter_mut().zip(&e.grad_nu) {
                *d += g;
            }
        }
        for (d, nn) in e.dir.iter_mut().zip(&self.nu_n) {
            *d -= nn;
        }
    }

    /// Swaps the multipliers with the SQP trial's (the regime's too in a plan with
    /// limits).
    fn swap_sqp_multipliers(&mut self, e: &mut Effort) {
        std::mem::swap(&mut e.lambda, &mut e.lambda_trial);
        if e.regime_sqp {
            std::mem::swap(&mut e.lambda_r, &mut e.lambda_r_trial);
        }
    }

    /// The Lagrangian's gradient `2hν_N − ΞGᵀPᵀ Σ μ_a ∇ₓc_a` at the trial plan, into
    /// `grad_trial` (`μ` in `lambda`).
    fn sqp_residual(&mut self, e: &mut Effort, ws: &WorkingSet) {
        const P: usize = 4;
        let h = self.model.sample_time();
        let within = self.sqp_gradient_reach();
        self.grad_z.iter_mut().for_each(|v| *v = 0.0);
        if e.regime_sqp {
            self.regime_residual(e, ws);
        }
        for a in ws.members.iter().filter(|a| a.regime.is_none()) {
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
        if e.regime_sqp {
            for (g, d) in e.grad_trial.iter_mut().zip(&e.grad_nu) {
                *g += d;
            }
        }
        for (g, nn) in e.grad_trial.iter_mut().zip(&e.nn_trial) {
            *g = 2.0 * h * nn - *g;
        }
    }

    /// The distance (m) within which a working-set constraint's link keeps a gradient.
    fn sqp_gradient_reach(&self) -> f64 {
        self.cost.margin() + SQP_GRADIENT_REACH
    }
}
