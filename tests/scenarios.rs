//! The built-in scenarios end to end in the engine: the acceptance of the core issue.

use trajred::run::{self as episode, Episode, Outcome};
use trajred::scenario::BUILT_IN;

use crate::common;
use common::built_in;

fn run(name: &str) -> Episode {
    let s = built_in(name);
    episode::run(&s).expect("runs")
}

/// Largest distance of the executed end-effector path from the straight start–goal line.
fn off_line(e: &Episode) -> f64 {
    let a = e.scenario.start_position();
    let d = (e.goal - a).normalize();
    e.rows
        .iter()
        .map(|r| {
            let v = r.x - a;
            (v - d * v.dot(&d)).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn every_built_in_scenario_never_touches_an_obstacle() {
    for (name, _) in BUILT_IN {
        let e = run(name);
        assert_eq!(e.rows.len(), e.scenario.samples + 1);
        let touching: Vec<usize> = (0..e.rows.len()).filter(|&j| e.rows[j].contact).collect();
        assert!(
            touching.is_empty(),
            "{name}: Rapier contact at rows {touching:?}"
        );
        for (j, r) in e.rows.iter().enumerate() {
            assert!(
                r.clearance > 0.0,
                "{name}: clearance {} at row {j}",
                r.clearance
            );
        }
        assert_eq!(e.contact_steps, 0);
    }
}

#[test]
fn every_unblocked_scenario_reaches_the_target_at_rest() {
    for (name, _) in BUILT_IN.iter().filter(|(n, _)| *n != "fig1f") {
        let e = run(name);
        assert_eq!(e.outcome, Outcome::Reached, "{name}");
        assert!(e.final_error <= 1e-3, "{name}: error {} m", e.final_error);
        assert!(e.final_speed <= 1e-2, "{name}: speed {} m/s", e.final_speed);
        assert!(e.blocked.is_none());
    }
}

#[test]
fn without_an_obstacle_in_the_way_the_path_is_the_straight_line() {
    for name in ["free", "fig1a"] {
        let e = run(name);
        let dev = off_line(&e);
        assert!(dev <= 1e-3, "{name}: path leaves the line by {dev} m");
    }
}

#[test]
fn obstacles_on_the_path_make_the_arm_go_around() {
    // The same check must fail where the obstacle is in the way: the planner detours.
    for name in ["fig1b", "fig1c", "fig1d", "fig1e"] {
        let e = run(name);
        assert!(off_line(&e) > 0.02, "{name}: no detour");
        assert!(e.plan_min_clearance >= e.scenario.margin * 0.9, "{name}");
    }
}

#[test]
fn an_obstacle_on_the_target_blocks_it_and_the_arm_rests_short_of_it() {
    let e = run("fig1f");
    assert_eq!(e.outcome, Outcome::Blocked);
    let b = e.blocked.as_ref().expect("blocked reason");
    assert!(b.clearance_at_target < e.scenario.margin);
    assert!(e.final_speed <= 1e-2, "not at rest: {} m/s", e.final_speed);
    assert!(
        e.goal_error <= 1e-3,
        "not at the stop point: {} m",
        e.goal_error
    );
    assert_eq!(e.contact_steps, 0);
    // The stop point lies on the start side of the obstacle, on the path.
    let s = e.scenario.start_position();
    let along = (b.stop - s).dot(&(e.scenario.target - s)) / (e.scenario.target - s).norm_squared();
    assert!(along > 0.0 && along < 1.0, "stop at {along} of the path");
    assert!(e.min_clearance > e.scenario.margin);
}

#[test]
fn a_run_is_deterministic() {
    let a = run("fig1c");
    let b = run("fig1c");
    let text = |e: &Episode| trajred::report::output::csv::render(e);
    assert_eq!(text(&a), text(&b));
}

#[test]
fn the_paper_schedule_still_meets_the_target_state() {
    // The null-space update cannot disturb the target (ΦGΞ = 0): with the paper's
    // schedule (r = 1, no iterations before motion, K = 50) the plan still ends at the
    // target at rest, whatever the obstacle made of the path.
    let text = common::built_in_text("fig1d");
    let text = format!("{text}\n[controller]\npreset = \"paper\"\n");
    let s = common::parse("fig1d-paper.toml", &text);
    assert_eq!(s.controller.pre_iterations_max, 0);
    let e = episode::run(&s).unwrap();
    assert_eq!(e.pre_iterations, 0);
    let (x, v) = (e.rows.last().unwrap().x_plan, e.rows.last().unwrap().v_plan);
    assert!((x - e.scenario.target).norm() < 1e-9, "plan ends at {x}");
    assert!(v.norm() < 1e-9);
}
