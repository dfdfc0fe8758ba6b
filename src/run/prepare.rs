//! Learning the plan before motion ([`prepare`]), with the global route as the fallback
//! of a plan that stays stuck near an obstacle, and the run blocked when no route exists.

use super::blocked::stop_point;
use super::budget::{learn_within, Stop, ROUTE_AFTER_EVALUATIONS};
use super::build::{build_controller, controller_to, regime_settings};
use super::limits::plan_breach;
use super::outcome::{BlockReason, Blocked, EpisodeError, RouteUse};
use super::warm::time_scaled_input;
use crate::control::controller::Controller;
use crate::geometry::clearance::ArmPoints;
use crate::model::arm::ElbowBranch;
use crate::plan::cost::Objective;
use crate::plan::planner::Planner;
use crate::plan::regime::RegimeSettings;
use crate::plan::route::{NoRoute, RouteGrid, RouteSettings, Waypoint};
use crate::scenario::Scenario;
use nalgebra::{Point2, Vector2};

/// Learning iterations before motion after which a plan that still clears some obstacle
/// by less than half the margin (see [`prepare`]) is judged stuck and the global route is searched
/// ([`crate::plan::route`]; see [`crate::run`]); or after [`ROUTE_AFTER_EVALUATIONS`]
/// cost evaluations, when that comes first.
pub const ROUTE_AFTER_ITERATIONS: usize = 500;

/// A controller ready for motion: its plan learned before motion, the blocked decision,
/// the goal, and the learning iterations run.
#[derive(Clone)]
pub struct Prepared {
    /// The controller.
    pub controller: Controller,
    /// Set when the run is blocked.
    pub blocked: Option<Blocked>,
    /// Where the arm aims to be at rest at `T`, in m.
    pub goal: Point2<f64>,
    /// Learning iterations before motion, of every plan tried.
    pub pre_iterations: usize,
    /// What the route did.
    pub route: RouteUse,
    /// The effort plan was infeasible or worse and the clear plan replaced it.
    pub fell_back: bool,
}

/// An effort plan that violates a constraint by more than this (m) after its budget
/// falls back to the clear plan ([`prepare`]): the filter's own distance scale.
pub const FALLBACK_VIOLATION: f64 = 1e-3;

/// Smallest whole-arm clearance of a planner's current plan (the one it learns,
/// [`Planner::learned_state`]), over samples `0..=N` (the arm on the start's branch),
/// in m; `−∞` when a sample is out of reach.
pub fn plan_clearance(planner: &Planner) -> f64 {
    path_clearance(planner, |j| planner.learned_state(j).0)
}

/// Smallest whole-arm clearance along the tip path `tip(j)`, `j = 0..=N` (m), of
/// `planner`'s horizon, obstacles and start branch, in m; `−∞` when a sample is out of
/// reach ([`plan_clearance`] for the learned plan).
pub fn path_clearance(planner: &Planner, tip: impl Fn(usize) -> Point2<f64>) -> f64 {
    let scene = planner.cost().scene();
    let mut clearance = planner.cost().clearance().clone();
    let robot = *clearance.robot();
    let robot = &robot;
    let branch = ElbowBranch::of(&planner.cost().planned_q(0));
    (0..=planner.model().samples())
        .map(|j| {
            // A moving scene: each sample against the obstacles where the planner
            // predicts them then.
            if let Some(scene) = scene {
                scene.place(&mut clearance, j);
            }
            let x = tip(j);
            ArmPoints::from_tip(robot, &x, branch).map_or(f64::NEG_INFINITY, |arm| {
                let mut d = f64::INFINITY;
                clearance.for_each_pair_within_at(&arm, 1.0, |p| d = d.min(p.distance));
                d
            })
        })
        .fold(f64::INFINITY, f64::min)
}

/// The clearance a plan keeps to be judged not stuck (m): half the margin, or 90 % of
/// the start pose's clearance when that is smaller (a start pose closer than the
/// margin bounds every plan's clearance).
pub(super) fn enough_clearance(scenario: &Scenario, planner: &Planner) -> f64 {
    let start_clearance = planner.cost().clearance().min_distance(&scenario.start_q);
    (0.5 * scenario.margin).min(0.9 * start_clearance)
}

/// Builds the controller and learns its plan before motion (see [`crate::run`]; a
/// blocked run's plan, to its stop point, learns the same way):
/// [`ROUTE_AFTER_ITERATIONS`] iterations (or the schedule's `pre_iterations_max`, when
/// smaller) or [`ROUTE_AFTER_EVALUATIONS`] cost evaluations from the least-norm plan,
/// each plan within the budgets of the run layer's `budget` module; a plan that still clears some
/// obstacle by less than half the margin (or 90 % of the start pose's clearance, when
/// that is smaller) then has the global route searched. No route makes the run
/// `blocked`. With a route and iterations left, a second planner is seeded from it
/// and learns with the rest of the budget; it is kept when it clears half the margin,
/// else the first one learns its rest too and the plan that clears more is kept.
///
/// An effort plan that is infeasible, worse or beyond a limit then falls back to the
/// clear plan, and one over its evaluation budget does unless it clears more than the
/// clear plan (`Fallback`); a plan that still breaks a limit is not
/// run: the run is `blocked` before moving (`blocked_by_limits`).
pub fn prepare(scenario: &Scenario) -> Result<Prepared, EpisodeError> {
    prepare_corrected(scenario, None)
}

/// [`prepare`] with the tracking input of the plan learned corrected by `correction`
/// in target space before any learning iteration
/// ([`Planner::correct_learned_range`]), when given and the run is not blocked: the
/// whole learning before motion then works on the corrected targets (learning across
/// trials, [`crate::run::trials`]).
pub(super) fn prepare_corrected(
    scenario: &Scenario,
    correction: Option<&[f64]>,
) -> Result<Prepared, EpisodeError> {
    let prepared = learn(scenario, correction, None)?;
    blocked_by_limits(scenario, prepared)
}

/// [`prepare`] with the plan aiming at `limit_margin` inside the torque and speed
/// limits ([`crate::plan::regime::RegimeSettings::limit_margin`]) and, when `seed` is
/// given and the run is not blocked, its learning warm-started from that effort plan of
/// the same task over a nearby horizon: its input time-scaled to this horizon
/// ([`time_scaled_input`], [`Planner::seed_null_space`]) and its multipliers
/// ([`Planner::seed_multipliers`]) instead of the least-norm plan at `λ = 0`.
pub(super) fn prepare_seeded(
    scenario: &Scenario,
    seed: Option<&Planner>,
    limit_margin: f64,
) -> Result<Prepared, EpisodeError> {
    let prepared = learn(scenario, None, Some((seed, limit_margin)))?;
    blocked_by_limits(scenario, prepared)
}

/// The body of [`prepare_corrected`] and [`prepare_seeded`] up to the limits' judgement
/// (`seeded`: the seed and the limit margin of [`prepare_seeded`]).
fn learn(
    scenario: &Scenario,
    correction: Option<&[f64]>,
    seeded: Option<(Option<&Planner>, f64)>,
) -> Result<Prepared, EpisodeError> {
    let (mut controller, blocked, goal) = build_controller(scenario)?;
    if let (Some(c), None) = (correction, &blocked) {
        controller.planner_mut().correct_learned_range(c);
    }
    if let (Some((seed, limit_margin)), None) = (seeded, &blocked) {
        let settings = RegimeSettings {
            limit_margin,
            ..regime_settings(scenario)
        };
        let planner = controller.planner().clone().with_regime(&settings);
        *controller.planner_mut() = planner;
        if let Some(from) = seed {
            let planner = controller.planner_mut();
            planner.seed_null_space(&time_scaled_input(from, scenario.samples));
            planner.seed_multipliers(from);
        }
    }
    let settings = *controller.settings();
    let (max, tol) = (settings.pre_iterations_max, settings.convergence);
    if scenario.obstacles.is_empty() {
        let fallback = Fallback {
            fresh: controller.planner().clone(),
            nu: None,
            budget: max,
            tol,
            enough: f64::NEG_INFINITY,
        };
        let pre_iterations = controller.prepare();
        let prepared = Prepared {
            controller,
            blocked,
            goal,
            pre_iterations,
            route: RouteUse::default(),
            fell_back: false,
        };
        return Ok(fallback.apply(scenario, prepared));
    }
    let fresh = controller.planner().clone();
    let mut plan = fresh.clone();
    let budget = ROUTE_AFTER_ITERATIONS.min(max);
    let stop = learn_within(&mut plan, budget, ROUTE_AFTER_EVALUATIONS, tol);
    let run = plan.iterations();
    // A start pose closer than the margin bounds every plan's clearance: judge the
    // plan against 90 % of it then.
    let enough = enough_clearance(scenario, &fresh);
    let clear = plan_clearance(&plan) >= enough;
    let first = FirstPlan {
        controller,
        blocked,
        goal,
        fresh,
        plan,
        run,
        stop,
        max,
        tol,
        enough,
    };
    let fallback = Fallback {
        fresh: first.fresh.clone(),
        nu: None,
        budget: max,
        tol,
        enough,
    };
    if clear {
        return Ok(fallback.apply(scenario, first.alone(RouteUse::default())));
    }
    let (prepared, nu) = with_route(scenario, first)?;
    Ok(Fallback { nu, ..fallback }.apply(scenario, prepared))
}

/// A plan that breaks a limit of `scenario` ([`plan_breach`]: a torque, joint or speed
/// limit, or the tracking bound [`super::TRACKING_SPEED_MAX`]) is not run: the run is
/// `blocked` with that reason, the arm held at rest at its start. A run already
/// blocked keeps its reason.
fn blocked_by_limits(scenario: &Scenario, prepared: Prepared) -> Result<Prepared, EpisodeError> {
    if prepared.blocked.is_some() {
        return Ok(prepared);
    }
    let Some(reason) = plan_breach(prepared.controller.planner(), scenario) else {
        return Ok(prepared);
    };
    let stop = scenario.start_position();
    let clearance = scenario.clearance_at(&scenario.estimate(), 0.0)?;
    let mut controller = controller_to(scenario, clearance, &stop, false)?;
    let pre_iterations = prepared.pre_iterations + controller.prepare();
    Ok(Prepared {
        controller,
        blocked: Some(Blocked {
            reason,
            obstacle: 0,
            obstacles: Vec::new(),
            clearance_at_target: f64::NAN,
            stop,
        }),
        goal: stop,
        pre_iterations,
        route: prepared.route,
        fell_back: prepared.fell_back,
    })
}

/// The fallback of an effort plan that is infeasible or worse: the clear plan, seeded
/// from the route when one was searched.
struct Fallback {
    /// The planner as built, before any iteration.
    fresh: Planner,
    /// The route's null-space input, when a route seeded a plan.
    nu: Option<Vec<f64>>,
    /// The clear plan's iterations (count).
    budget: usize,
    /// The convergence tolerance of the schedule.
    tol: f64,
    /// The clearance a plan keeps to be judged not stuck, in m.
    enough: f64,
}

impl Fallback {
    /// An effort plan that is infeasible (a constraint of the clearance or the regime
    /// violated by more than [`FALLBACK_VIOLATION`], a limit of `scenario` broken:
    /// [`plan_breach`]), or clears less than [`Fallback::enough`], is replaced by the
    /// clear plan (the route-seeded one when a route was searched), whatever that one
    /// clears (the clear plan's tracking is never hopeless in the way an infeasible
    /// least-effort plan's is: fuzz-303-907's effort plan costs 1.1e5 m²/s³, its clear
    /// plan 69). An otherwise feasible effort plan that spent its evaluation budget
    /// ([`crate::plan::planner::EVALUATION_BUDGET`]) without meeting the KKT test is
    /// replaced too, unless the clear plan, stopped by its own budget
    /// ([`super::budget`]), clears less than it. The other plans are unchanged.
    ///
    /// With limits set, a feasible effort plan over its budget is kept too when the
    /// clear plan (which knows no limits) breaks one: that clear plan would only block
    /// the run, and the effort plan is a plan within the limits, if not the least effort
    /// one (near the least duration the augmented Lagrangian converges slowest).
    fn apply(self, scenario: &Scenario, mut prepared: Prepared) -> Prepared {
        let planner = prepared.controller.planner();
        let Some(kkt) = planner.kkt() else {
            return prepared;
        };
        let clearance = plan_clearance(planner);
        let feasible = kkt.violation <= FALLBACK_VIOLATION
            && clearance >= self.enough
            && plan_breach(planner, scenario).is_none();
        let over_budget = planner.budget_exhausted();
        if feasible && !over_budget {
            return prepared;
        }
        let mut clear = self.fresh.with_objective(Objective::Clear);
        if let Some(nu) = &self.nu {
            clear.seed_null_space(nu);
        }
        learn_within(&mut clear, self.budget, usize::MAX, self.tol);
        prepared.pre_iterations += clear.iterations();
        let breaks_limit = scenario.has_limits() && plan_breach(&clear, scenario).is_some();
        if feasible && (breaks_limit || plan_clearance(&clear) < clearance) {
            // The effort plan over its budget clears more, or keeps the limits the clear
            // plan breaks: it runs (the clear plan's iterations counted as spent).
            let effort = planner.clone();
            prepared.controller.replan(clear);
            prepared.controller.replan(effort);
            return prepared;
        }
        prepared.controller.replan(clear);
        prepared.fell_back = true;
        prepared
    }
}

/// What [`prepare`] has learned when it judges whether the route is needed.
struct FirstPlan {
    /// The controller (its planner not yet replaced).
    controller: Controller,
    /// Set when the run is blocked.
    blocked: Option<Blocked>,
    /// Where the arm aims to be at rest at `T`, in m.
    goal: Point2<f64>,
    /// The planner as built, before any iteration.
    fresh: Planner,
    /// The first plan, after its first learning iterations.
    plan: Planner,
    /// The iterations run on it (count).
    run: usize,
    /// Why its first learning stopped.
    stop: Stop,
    /// The budget of learning iterations before motion (count).
    max: usize,
    /// The convergence tolerance of the schedule.
    tol: f64,
    /// The clearance a plan keeps to be judged not stuck, in m.
    enough: f64,
}

impl FirstPlan {
    /// The first plan goes on alone: it learns the rest of the budget (unless it has
    /// converged) and is followed.
    fn alone(self, route: RouteUse) -> Prepared {
        let FirstPlan {
            mut controller,
            blocked,
            goal,
            mut plan,
            run,
            stop,
            max,
            tol,
            ..
        } = self;
        if !stop.is_final() {
            learn_within(&mut plan, max - run, usize::MAX, tol);
        }
        let pre_iterations = plan.iterations();
        controller.replan(plan);
        Prepared {
            controller,
            blocked,
            goal,
            pre_iterations,
            route,
            fell_back: false,
        }
    }

    /// A second planner seeded with the route's null-space input `nu` learns the rest
    /// of the budget; it is kept when it clears [`FirstPlan::enough`], else the first
    /// plan learns its rest too and the plan that clears more is kept.
    fn seeded(self, nu: &[f64], mut route: RouteUse) -> Prepared {
        let FirstPlan {
            mut controller,
            blocked,
            goal,
            fresh,
            plan: mut a,
            run,
            stop,
            max,
            tol,
            enough,
        } = self;
        let mut b = fresh;
        b.seed_null_space(nu);
        learn_within(&mut b, max - run, usize::MAX, tol);
        let seeded_clear = plan_clearance(&b);
        let (keep, other, seeded) = if seeded_clear >= enough {
            (b, a, true)
        } else {
            if !stop.is_final() {
                learn_within(&mut a, max - run, usize::MAX, tol);
            }
            if seeded_clear > plan_clearance(&a) {
                (b, a, true)
            } else {
                (a, b, false)
            }
        };
        route.seeded = seeded;
        let pre_iterations = keep.iterations() + other.iterations();
        controller.replan(other);
        controller.replan(keep);
        Prepared {
            controller,
            blocked,
            goal,
            pre_iterations,
            route,
            fell_back: false,
        }
    }
}

/// The route fallback of a stuck first plan: the global route is searched; no route
/// makes the run `blocked`; with a route and iterations left, a second planner is
/// seeded from it ([`FirstPlan::seeded`]); otherwise (no iterations left, the paper's
/// schedule, or a blocked run's stop point without a route) the first plan goes on alone.
fn with_route(
    scenario: &Scenario,
    first: FirstPlan,
) -> Result<(Prepared, Option<Vec<f64>>), EpisodeError> {
    let mut route = RouteUse {
        searched: true,
        ..RouteUse::default()
    };
    let clearance = first.fresh.cost().clearance();
    let mut grid = RouteGrid::new(
        clearance,
        scenario.margin,
        &scenario.start_q,
        &RouteSettings::default(),
    )
    .with_joint_limits(&scenario.joint_limits);
    // A blocked run's plan goes to its stop point, without the via points.
    let with_vias = first.blocked.is_none();
    let waypoints = waypoints_for(scenario, &first.goal, with_vias);
    let found = grid.search(clearance, &scenario.start_q, &waypoints);
    route.queries = grid.queries;
    match (found, &first.blocked) {
        (Ok(r), _) if first.run < first.max => {
            let nu = r.reference_input(
                first.controller.estimate(),
                scenario.dt,
                Vector2::zeros(),
                &waypoints,
            );
            Ok((first.seeded(&nu, route), Some(nu)))
        }
        // The route is searched among the obstacles at t = 0: when they move, its
        // "no route" is no block (the way may open), and the learned plan goes on.
        (Err(no), None) if !scenario.has_moving_obstacles() => {
            Ok((blocked_by_no_route(scenario, no, route)?, None))
        }
        _ => Ok((first.alone(route), None)),
    }
}

/// The via points (when `with_vias`) and the goal as the route's waypoints, at rest at
/// the goal at `T`.
pub fn waypoints_for(scenario: &Scenario, goal: &Point2<f64>, with_vias: bool) -> Vec<Waypoint> {
    let vias = if with_vias { &scenario.vias[..] } else { &[] };
    let mut out: Vec<Waypoint> = vias
        .iter()
        .map(|v| Waypoint {
            sample: (v.time / scenario.dt).round() as usize,
            position: v.position,
            velocity: v.velocity,
        })
        .collect();
    out.push(Waypoint {
        sample: scenario.samples,
        position: *goal,
        velocity: Vector2::zeros(),
    });
    out
}

/// A run blocked because no route exists: the arm comes to rest on the straight line
/// short of the first obstacle that closes the way (all of them when none is on it).
fn blocked_by_no_route(
    scenario: &Scenario,
    no: NoRoute,
    route: RouteUse,
) -> Result<Prepared, EpisodeError> {
    let estimate = scenario.estimate();
    let clearance = scenario.clearance_at(&estimate, 0.0)?;
    let all: Vec<usize> = (0..scenario.obstacles.len()).collect();
    let stop = stop_point(scenario, &clearance, &all);
    let branch = ElbowBranch::of(&scenario.start_q);
    let at_target = estimate
        .inverse_kinematics(&scenario.target, branch, scenario.start_q[0])
        .map_or(f64::NAN, |q| clearance.min_distance(&q));
    let blocked = Blocked {
        reason: BlockReason::NoRoute {
            leg: no.leg,
            workspace_edge: no.workspace_edge,
            joint_limits: no.joint_limits,
        },
        obstacle: no.obstacles.first().copied().unwrap_or(0),
        obstacles: no.obstacles,
        clearance_at_target: at_target,
        stop,
    };
    let mut controller = controller_to(scenario, clearance, &stop, false)?;
    let pre_iterations = controller.prepare();
    Ok(Prepared {
        controller,
        blocked: Some(blocked),
        goal: stop,
        pre_iterations,
        route,
        fell_back: false,
    })
}
