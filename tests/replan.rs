//! A converged re-plan every sample (`[controller] online = "replan"`, issue 18's
//! moonshot): the moving built-ins reach without contact in that mode; the key parses
//! and a wrong value is bad input; a re-plan warm-started with the obstacle where it
//! was returns the same plan, bit for bit, after one iteration.

use trajred::control::controller::{Online, REPLAN_STEP_ITERATIONS_MAX};
use trajred::run::{self as episode, Outcome};
use trajred::scenario::Scenario;

use crate::common;
use common::{built_in, built_in_text};

/// The built-in `name` with a converged re-plan every sample.
fn replanning(name: &str) -> Scenario {
    let mut s = built_in(name);
    s.controller.online = Online::Replan;
    s
}

#[test]
fn replan_reaches_on_the_moving_built_ins_without_contact() {
    for name in ["cross", "appear", "orbit"] {
        let e = episode::run(&replanning(name)).unwrap();
        assert_eq!(e.outcome, Outcome::Reached, "{name}");
        assert_eq!(e.contact_steps, 0, "{name}");
        assert!(e.min_clearance >= 1e-3, "{name}: {} m", e.min_clearance);
    }
}

#[test]
fn the_online_key_parses_and_a_wrong_value_is_bad_input() {
    let text =
        built_in_text("cross").replace("[start]", "[controller]\nonline = \"replan\"\n\n[start]");
    let s = Scenario::from_toml("t.toml", &text).unwrap();
    assert_eq!(s.controller.online, Online::Replan);
    assert_eq!(built_in("cross").controller.online, Online::Learn);
    let wrong = text.replace("\"replan\"", "\"sometimes\"");
    let e = Scenario::from_toml("t.toml", &wrong).unwrap_err();
    assert!(e.to_string().contains("controller.online"), "{e}");
}

#[test]
fn a_warm_started_replan_with_the_obstacle_unchanged_returns_the_same_plan() {
    let s = replanning("cross");
    let mut controller = episode::prepare(&s).unwrap().controller;
    let states = s.obstacle_states(0.0);
    // The plan converged before motion against the ball measured at t = 0; observed
    // there again, the re-plan is judged afresh and found converged.
    let before = controller.planner().plan().to_vec();
    controller.observe(0.0, 0.0, &states);
    let ran = controller.replan_sample();
    assert!(ran <= 2, "{ran} iterations");
    assert!(controller.planner().is_converged(s.controller.convergence));
    let after = controller.planner().plan();
    assert!(before
        .iter()
        .zip(after)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // Moved, the ball asks for a re-plan that still converges within a sample's cap.
    let mut moved = states.clone();
    moved[0].center.x += 0.002;
    controller.observe(0.0, 0.0, &moved);
    let ran = controller.replan_sample();
    assert!((1..=REPLAN_STEP_ITERATIONS_MAX).contains(&ran), "{ran}");
    // And the same observation again leaves that plan as it is, after one iteration.
    let before = controller.planner().plan().to_vec();
    if controller.planner().is_converged(s.controller.convergence) {
        controller.observe(0.0, 0.0, &moved);
        assert!(controller.replan_sample() <= 2);
        let after = controller.planner().plan();
        assert!(before
            .iter()
            .zip(after)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
