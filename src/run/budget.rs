//! The budget of learning before motion ([`super::prepare`]), counted in iterations and
//! cost evaluations, never in wall time, so that a scene gives the same plan, and the
//! same bytes, on any machine and at any thread count.
//!
//! One iteration of the clear objective evaluates the cost once; one of the effort
//! objective evaluates its augmented Lagrangian once per line-search or SQP trial
//! ([`Planner::evaluations`]). Each evaluation is O(N) (a pass over the horizon), about
//! 0.3–0.7 ms for the fuzz horizons of 300–1500 samples. The stages of [`super::prepare`]
//! and their shares:
//!
//! - the first plan, before the route is judged: [`super::ROUTE_AFTER_ITERATIONS`]
//!   iterations or [`ROUTE_AFTER_EVALUATIONS`] evaluations;
//! - an effort plan (the first, its rest, or the route-seeded one):
//!   [`crate::plan::planner::EVALUATION_BUDGET`] evaluations of its problem;
//! - a clear plan (the first, the route-seeded one, or the fallback):
//!   [`CLEAR_ITERATIONS`] iterations, or a stall ([`STALL_WINDOW`], [`STALL_DECREASE`]).
//!
//! A plan stopped by its budget is judged as it stands (see [`super::prepare`]).

use crate::plan::cost::Objective;
use crate::plan::planner::Planner;

/// Evaluations after which a first plan that is not yet clear is judged stuck and the
/// global route is searched (count). A stuck least-effort plan spends a dozen
/// line-search trials per iteration (2000 in 140–260 iterations); one that is getting
/// clear converges sooner (99 % of the 526 scenes of the first 600 of `fuzz --seed 404`
/// that needed no route converged within 105 evaluations).
pub const ROUTE_AFTER_EVALUATIONS: usize = 400;

/// Most iterations of a clear-objective plan before motion (count): one cost evaluation
/// each. A plan the learning brings clear of every obstacle reaches zero cost within a
/// few hundred; one that creeps along an obstacle's margin is stopped here.
pub const CLEAR_ITERATIONS: usize = 1000;

/// A clear-objective plan has stalled when its cost fell by less than
/// [`STALL_DECREASE`] (relative) over the last this many iterations (count).
pub const STALL_WINDOW: usize = 100;

/// The relative cost decrease (dimensionless) a clear-objective plan must make over
/// each [`STALL_WINDOW`] iterations to go on learning.
pub const STALL_DECREASE: f64 = 0.01;

/// Why [`learn_within`] stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The plan converged ([`Planner::is_converged`]): zero cost, no change, or the
    /// effort objective's KKT test (or its own evaluation budget).
    Converged,
    /// The clear objective's cost stalled ([`STALL_WINDOW`], [`STALL_DECREASE`]).
    Stalled,
    /// The iterations or evaluations allowed ran out, or [`CLEAR_ITERATIONS`].
    Budget,
}

impl Stop {
    /// The plan can learn no further before motion: converged or stalled (a plan
    /// stopped by [`Stop::Budget`] may get more iterations in a later stage).
    pub fn is_final(self) -> bool {
        self != Stop::Budget
    }
}

/// Cost evaluations a planner has spent: its effort evaluations, or, for the clear
/// objective, its iterations (one evaluation each).
fn spent(planner: &Planner) -> usize {
    match planner.objective() {
        Objective::Effort => planner.evaluations(),
        Objective::Clear => planner.iterations(),
    }
}

/// Iterates `planner` until it converges ([`Planner::is_converged`] at `tolerance`,
/// m), at most `iterations` iterations and `evaluations` cost evaluations from now,
/// and, for the clear objective, until [`CLEAR_ITERATIONS`] in all or a stall. The
/// budget is checked before each iteration (an effort iteration may overrun it by
/// its line search's trials). Deterministic: counts only.
pub fn learn_within(
    planner: &mut Planner,
    iterations: usize,
    evaluations: usize,
    tolerance: f64,
) -> Stop {
    let clear = planner.objective() == Objective::Clear;
    let first = spent(planner);
    let mut window: Option<(usize, f64)> = None;
    for _ in 0..iterations {
        if spent(planner).saturating_sub(first) >= evaluations
            || (clear && planner.iterations() >= CLEAR_ITERATIONS)
        {
            return Stop::Budget;
        }
        planner.iterate();
        if planner.is_converged(tolerance) {
            return Stop::Converged;
        }
        if clear {
            let (k, cost) = (planner.iterations(), planner.cost_value());
            match window {
                None => window = Some((k, cost)),
                Some((k0, c0)) if k - k0 >= STALL_WINDOW => {
                    if cost > (1.0 - STALL_DECREASE) * c0 {
                        return Stop::Stalled;
                    }
                    window = Some((k, cost));
                }
                Some(_) => {}
            }
        }
    }
    Stop::Budget
}
