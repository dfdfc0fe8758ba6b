//! A warm start of the effort objective's multipliers from another plan of the same
//! task over a nearby horizon ([`Planner::seed_multipliers`]): with the plan's input
//! time-scaled onto this horizon ([`Planner::seed_null_space`]), the augmented
//! Lagrangian then starts near that plan's KKT point instead of at `λ = 0`, where its
//! first iterations trade the constraints for effort and leave the warm start's
//! feasibility behind.

use super::super::Planner;

impl Planner {
    /// Takes the effort objective's multipliers and penalty weight from `other`, an
    /// effort plan of the same constraints over `M` samples, onto this plan's `N`: the
    /// multiplier `λ̃ = max(0, λ − ρc)` (or the SQP's `μ`) of each of its constraints at
    /// sample `j` becomes this plan's at sample `round(j·N/M)`, unscaled (the horizons
    /// are close); the weight `ρ` is `other`'s, the L-BFGS memory's initial scale
    /// shrunk in step with it and its pairs dropped. The next iteration judges the
    /// plan afresh. Returns `false` (and changes nothing) when either plan is not an
    /// effort plan or their regime bounds differ in number.
    pub fn seed_multipliers(&mut self, other: &Planner) -> bool {
        let (n, m) = (self.model.samples(), other.model.samples());
        let (Some(e), Some(o)) = (self.effort.as_deref_mut(), other.effort.as_deref()) else {
            return false;
        };
        let k = e.lambda_r.len() / (n + 1);
        if k * (m + 1) != o.lambda_r.len() || n == 0 || m == 0 {
            return false;
        }
        let at = |j: usize| ((j * m) as f64 / n as f64).round() as usize;
        // Clearance: entry 2(j−1) + i for sample j = 1..N, link i.
        for (entry, l) in e.lambda.iter_mut().enumerate() {
            let (j, i) = (entry / 2 + 1, entry % 2);
            let src = 2 * (at(j).clamp(1, m) - 1) + i;
            *l = o.multiplier(o.lambda[src], o.c[src]);
        }
        // Regime: entry k·j + b for sample j = 0..N, bound b.
        for (entry, l) in e.lambda_r.iter_mut().enumerate() {
            let (j, b) = (entry / k, entry % k);
            let src = k * at(j).min(m) + b;
            *l = o.multiplier(o.lambda_r[src], o.c_r[src]);
        }
        if o.rho > e.rho {
            e.memory.shrink_initial(o.rho / e.rho);
        }
        e.rho = e.rho.max(o.rho);
        e.memory.reset();
        e.exact = false;
        e.judge_afresh();
        true
    }
}
