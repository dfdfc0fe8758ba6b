//! The sampling route of an n-link run ([`routed_search`]): when the planner's descent
//! from the least-norm plan finds no clear plan, an RRT-Connect in joint space
//! ([`ChainRouteSearch`]) looks for a route through the via points to the target, and
//! the descent runs again from the route's tip path (projected onto the inputs that
//! meet the targets, eq. 23, [`ChainPlanner::seeded`]). The arm's internal motion stays
//! the controller's (the planner's prediction), not the route's joint path: the route
//! gives the tip a way round, the descent makes the predicted arm clear along it.

use super::chain::chain_task;
use super::outcome::EpisodeError;
use crate::control::chain::ChainController;
use crate::geometry::chain::ChainClearance;
use crate::model::chain::JointVector;
use crate::model::lifted::LiftedModel;
use crate::plan::chain::{
    ChainPlanSettings, ChainPlanner, ChainRoute, ChainRouteFailure, ChainRouteSearch,
    ChainRouteSettings, PlanSearch,
};
use crate::plan::route::Waypoint;
use crate::scenario::ChainRun;
use nalgebra::Vector2;

/// A planned run is accepted only when its predicted arm's tip stays this close to
/// the plan at every sample, in m ([`predicted_tip_drift`]).
pub const MAX_TIP_DRIFT_M: f64 = 0.01;

/// The largest distance (m) of the predicted arm's tip, `tip(q(j))` of
/// [`ChainController::predicted_motion`] from `q0`, from the planned position `x(j)`,
/// over `j = 0..=N` (`+∞` when the prediction stops early at a singular pose). The
/// prediction integrates the joint velocity `q̇ = J̄ẋ + Nu` by Euler steps, so its tip
/// can drift off a violent plan; the descent's cost sees only the predicted arm, and
/// without this check it found "clear" plans whose predicted arm never brought the
/// tip to the target (a target ringed by balls: a plan of 26 kN·m peak torque whose
/// run missed by 28 cm).
pub fn predicted_tip_drift(controller: &ChainController, q0: &JointVector) -> f64 {
    let plan = controller.plan();
    let motion = controller.predicted_motion(q0);
    if motion.len() != plan.samples() + 1 {
        return f64::INFINITY;
    }
    let chain = controller.estimate();
    motion
        .iter()
        .enumerate()
        .map(|(j, q)| (chain.tip(q) - plan.state(j).0).norm())
        .fold(0.0, f64::max)
}

/// What the route and the second descent gave.
#[derive(Clone, Debug)]
pub struct Routed {
    /// The route found, or why none was found within its budget.
    pub route: Result<ChainRoute, ChainRouteFailure>,
    /// The descent from the route's seed, when a route was found.
    pub found: Option<PlanSearch>,
}

/// The via points and the target of `s` as the route's waypoints, at rest at `T`.
pub fn chain_waypoints(s: &ChainRun) -> Vec<Waypoint> {
    let mut out: Vec<Waypoint> = s
        .vias
        .iter()
        .map(|v| Waypoint {
            sample: (v.time / s.arm.dt).round() as usize,
            position: v.position,
            velocity: v.velocity,
        })
        .collect();
    out.push(Waypoint {
        sample: s.samples,
        position: s.target,
        velocity: Vector2::zeros(),
    });
    out
}

/// The route of `s` on the controller `straight`'s estimated chain among `obstacles`
/// (module doc), with the route settings `route`, and the planner's descent from its
/// seed under `settings`.
pub fn routed_search(
    s: &ChainRun,
    straight: &ChainController,
    obstacles: &ChainClearance,
    (settings, route): (ChainPlanSettings, ChainRouteSettings),
) -> Result<Routed, EpisodeError> {
    let chain = straight.estimate();
    let q0 = s.arm.start_q;
    let waypoints = chain_waypoints(s);
    let hints: Vec<_> = straight
        .predicted_motion(&q0)
        .last()
        .copied()
        .into_iter()
        .collect();
    let found_route = ChainRouteSearch::new(
        chain,
        obstacles,
        s.margin,
        (&q0, &s.arm.joint_limits),
        route,
    )
    .search(&q0, &waypoints, &hints);
    let Ok(r) = &found_route else {
        return Ok(Routed {
            route: found_route,
            found: None,
        });
    };
    let nu_ref = r.reference_input(chain, s.arm.dt, Vector2::zeros(), &waypoints);
    let model = LiftedModel::new(s.arm.dt, s.samples, 2);
    let task = chain_task(s)?;
    let x0 = s.start_position();
    let found = ChainPlanner::new(
        straight.internal_motion(),
        obstacles,
        settings,
        (model, &task),
        ([x0.x, x0.y, 0.0, 0.0], q0),
    )?
    .with_stops(&s.arm.joint_limits)
    .seeded(&nu_ref)
    .search();
    Ok(Routed {
        route: found_route,
        found: Some(found),
    })
}
