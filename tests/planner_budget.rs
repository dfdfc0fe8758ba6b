//! The budget of learning before motion (issue 23): counted in iterations and cost
//! evaluations, never wall time. Scenes that used to run the whole 5000-iteration
//! schedule (their clear plan never reaching zero cost) now stop within the stated
//! budget, with the outcome they had. The scenes are kept as files (the generator may
//! change): `trajred fuzz --show 463 --seed 404` and `--show 1528 --seed 505` of the
//! release before the budget.

use trajred::plan::cost::Objective;
use trajred::plan::planner::EVALUATION_BUDGET;
use trajred::run::{
    build_controller, learn_within, Outcome, Stop, CLEAR_ITERATIONS, ROUTE_AFTER_ITERATIONS,
};
use trajred::scenario::Scenario;

/// A scene kept as a file.
fn kept(name: &str) -> Scenario {
    let path = format!("{}/tests/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("scene file");
    Scenario::from_toml(name, &text).expect("parses")
}

/// Most learning iterations before motion the budget allows a scene: the first plan's
/// iterations before the route is judged, an effort plan's (at least one evaluation per
/// iteration) for the route-seeded plan and for the first plan's rest, and the clear
/// fallback's.
const PRE_ITERATIONS_BOUND: usize =
    ROUTE_AFTER_ITERATIONS + 2 * EVALUATION_BUDGET + CLEAR_ITERATIONS;

/// Scene 463 of seed 404: its effort plan ends on its evaluation budget 3.9 mm inside a
/// regime bound, and its clear fallback creeps along an obstacle's margin (5.05 mm
/// after 100 iterations, 5.40 mm after 5000: 6312 iterations before motion, 2.9 s of
/// CPU; its cost still falls by 1.1 % per 100 iterations at 1000). The clear plan now
/// stops at [`CLEAR_ITERATIONS`] (its stall would come at about 1100), unconverged, and
/// the run still reaches, without contact, more than 5 mm clear.
#[test]
fn a_creeping_clear_plan_stops_at_its_budget_and_still_reaches() {
    let s = kept("fuzz-404-463.toml");
    let (controller, _, _) = build_controller(&s).expect("controller");
    let mut clear = controller
        .planner()
        .clone()
        .with_objective(Objective::Clear);
    let stop = learn_within(&mut clear, 5000, usize::MAX, s.controller.convergence);
    assert_eq!(stop, Stop::Budget);
    assert_eq!(clear.iterations(), CLEAR_ITERATIONS);
    assert!(clear.cost_value() > 0.0);
    let e = trajred::run::run(&s).expect("run");
    assert_eq!(e.outcome, Outcome::Reached);
    assert_eq!(e.contact_steps, 0);
    assert!(e.min_clearance > 5e-3, "{}", e.min_clearance);
    assert!(
        e.pre_iterations <= EVALUATION_BUDGET + CLEAR_ITERATIONS,
        "{} iterations before motion",
        e.pre_iterations
    );
}

/// Scene 1528 of seed 505 (8.4 s): a stuck first plan, the route, a route-seeded effort
/// plan feasible but over its budget, and a clear fallback still 3 mm inside an
/// obstacle after 500 iterations (8047 iterations before motion in all). The budget
/// stops every stage; the effort plan, clearing more than the stopped clear plan,
/// runs, and reaches without contact, keeping the margin.
#[test]
fn a_route_scene_stops_within_its_budget_and_runs_its_best_plan() {
    let s = kept("fuzz-505-1528.toml");
    let e = trajred::run::run(&s).expect("run");
    assert_eq!(e.outcome, Outcome::Reached);
    assert_eq!(e.contact_steps, 0);
    assert!(e.route.searched && e.route.seeded);
    assert!(e.min_clearance > 9.9e-3, "{}", e.min_clearance);
    assert!(
        e.pre_iterations <= PRE_ITERATIONS_BOUND,
        "{} iterations before motion",
        e.pre_iterations
    );
}

/// The budget is counted, not timed: the same scene learns the same plan twice.
#[test]
fn the_budget_is_deterministic() {
    let s = kept("fuzz-404-463.toml");
    let a = trajred::run::run(&s).expect("run");
    let b = trajred::run::run(&s).expect("run");
    assert_eq!(a.pre_iterations, b.pre_iterations);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.final_error.to_bits(), b.final_error.to_bits());
}
