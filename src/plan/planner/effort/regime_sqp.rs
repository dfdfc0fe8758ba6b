//! The regime constraints in the active-set SQP of a plan with limits
//! ([`crate::plan::regime`], issue 17): a torque, joint-angle or joint-speed constraint
//! of sample `j` that is violated or carries a multiplier joins the working set,
//! linearised at the current plan in the position `x(j)`, the velocity `ẋ(j)` and the
//! input `ν(j)` ([`crate::plan::active_set::Member`]); its row of the QP is
//! `a = Ξ(Gᵀ[∇ₓc; ∇_ẋc] e_j + ∇_νc e_j)`, whose products the closed-form kernel of
//! [`crate::plan::active_set::StateKernel`] gives. The QP's multipliers `μ ≥ 0` then
//! stand for the regime constraints' as for the clearance's.

use super::Effort;
use crate::plan::active_set::{Member, StateKernel, WorkingSet};
use crate::plan::cost::RegimeGradient;
use crate::plan::planner::Planner;
use nalgebra::{Point2, Vector2};

/// Most members of the working set of a plan with limits (count): the torque
/// constraints of a limited plan are active over long arcs (`fig1c-50%`: 247 of them).
pub const LIMITED_WORKING_SET_CAPACITY: usize = 640;

impl Planner {
    /// Lets the SQP's working set take the regime constraints (`n` of them: bounds ×
    /// samples); allocates the larger working set and the state kernel once.
    pub(super) fn enable_regime_sqp(&mut self, n: usize) {
        let h = self.model.sample_time();
        let samples = self.model.samples();
        let Some(state) = StateKernel::new(h, samples, self.decomposition.target_samples()) else {
            return;
        };
        let kernel = self.decomposition.null_space_kernel();
        let Some(e) = &mut self.effort else {
            return;
        };
        if e.working.is_none() {
            return;
        }
        e.working = Some(Box::new(WorkingSet::with_capacity(
            kernel,
            Some(state),
            LIMITED_WORKING_SET_CAPACITY,
        )));
        e.regime_sqp = true;
        e.lambda_r_trial = vec![0.0; n];
        e.added_r = vec![false; n];
    }

    /// Regime entry `i` belongs in the working set: violated, carrying a multiplier, or
    /// added by an SQP step whose full step violated it.
    pub(super) fn regime_member(e: &Effort, i: usize) -> bool {
        let c = e.c_r[i];
        e.added_r[i] || (c.is_finite() && (c < 0.0 || e.multiplier(e.lambda_r[i], c) > 0.0))
    }

    /// Regime entry `i` (sample `j = i / k`, bound `i % k`) at the plan `z`, `nu`:
    /// its value (m) and its gradients in the tip position, velocity and input (zero in
    /// the state at the fixed start `j = 0`).
    fn regime_jet(&self, (z, nu): (&[f64], &[f64]), i: usize) -> Option<RegimeGradient> {
        const P: usize = 4;
        let k = self.cost.regime()?.per_sample();
        let (j, b) = (i / k, i % k);
        let state = if j == 0 {
            &self.z0[..]
        } else {
            &z[(j - 1) * P..j * P]
        };
        let x = Point2::new(state[0], state[1]);
        let v = Vector2::new(state[2], state[3]);
        let input = nu.get(2 * j..2 * j + 2).map(|n| Vector2::new(n[0], n[1]));
        let (c, gx, gv, gu) = self.cost.regime_gradient((&x, &v, input), b)?;
        if j == 0 {
            return Some((c, Vector2::zeros(), Vector2::zeros(), gu));
        }
        Some((c, gx, gv, gu))
    }

    /// Adds the regime members at the current plan to `ws` (their multipliers warm
    /// from the current ones); false when the working set overflows.
    pub(super) fn regime_members(&self, e: &Effort, ws: &mut WorkingSet) -> bool {
        for i in 0..e.c_r.len() {
            if !Self::regime_member(e, i) {
                continue;
            }
            let Some((c, g, gv, gu)) = self.regime_jet((&self.z, &self.nu), i) else {
                continue;
            };
            if ws.members.len() == ws.capacity() {
                return false;
            }
            let k = self.cost.regime().map_or(1, |r| r.per_sample());
            ws.mu[ws.members.len()] = e.multiplier(e.lambda_r[i], e.c_r[i]);
            ws.members.push(Member {
                sample: i / k,
                link: i % k,
                c: if e.c_r[i].is_finite() { e.c_r[i] } else { c },
                g,
                regime: Some((gv, gu, i)),
            });
        }
        true
    }

    /// Adds `weight · μ_a ∇c_a` of a regime member to the state gradient `grad_z` and
    /// the input gradient `grad_nu` (layouts of the lifted model).
    pub(super) fn push_regime_gradient(
        (grad_z, grad_nu): (&mut [f64], &mut [f64]),
        sample: usize,
        (g, gv, gu): (Vector2<f64>, Vector2<f64>, Vector2<f64>),
        weight: f64,
    ) {
        const P: usize = 4;
        if sample >= 1 {
            let row = (sample - 1) * P;
            grad_z[row] += weight * g.x;
            grad_z[row + 1] += weight * g.y;
            grad_z[row + 2] += weight * gv.x;
            grad_z[row + 3] += weight * gv.y;
        }
        if let Some(n) = grad_nu.get_mut(2 * sample..2 * sample + 2) {
            n[0] += weight * gu.x;
            n[1] += weight * gu.y;
        }
    }

    /// The regime members' part of the Lagrangian's gradient at the trial plan:
    /// `Σ μ_a ∇c_a` (`μ` in `lambda_r`) added to `grad_z` and, projected by `Ξ`, returned
    /// in `e.grad_nu` (zero without regime members).
    pub(super) fn regime_residual(&mut self, e: &mut Effort, ws: &WorkingSet) {
        e.grad_nu.iter_mut().for_each(|g| *g = 0.0);
        for a in &ws.members {
            let Some((_, _, i)) = a.regime else {
                continue;
            };
            let mu = e.lambda_r[i];
            if mu == 0.0 {
                continue;
            }
            if let Some((_, g, gv, gu)) = self.regime_jet((&e.z_trial, &e.nu_trial), i) {
                Self::push_regime_gradient(
                    (&mut self.grad_z, &mut e.grad_nu),
                    a.sample,
                    (g, gv, gu),
                    mu,
                );
            }
        }
        self.decomposition.project(&mut e.grad_nu);
    }

    /// The regime constraints the full step violated outside the working set join it
    /// (`added_r`); true when some did.
    pub(super) fn add_violated_regime(e: &mut Effort) -> bool {
        let mut grew = false;
        for i in 0..e.added_r.len() {
            if e.c_r_trial[i] < 0.0 && !Self::regime_member(e, i) {
                e.added_r[i] = true;
                grew = true;
            }
        }
        grew
    }
}
