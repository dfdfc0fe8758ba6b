//! The n-link planner and `trajred fuzz --links N` (issue 19): a 3-link scene whose
//! least-norm plan drives the end effector through a ball is planned around it
//! (reached, whole-arm clearance recomputed from `q1..q3` ≥ 1 mm); a search that runs
//! out says so; a seeded slice of the n-link fuzz keeps the issue's bar (no contact,
//! ≥ 1 mm, none missed or stopped); its bytes do not depend on the thread count; and
//! `--show` prints the scene that was run.

use trajred::control::chain::ChainController;
use trajred::geometry::chain::ChainClearance;
use trajred::model::lifted::LiftedModel;
use trajred::model::task::{Target, Task};
use trajred::plan::chain::{ChainPlanSettings, ChainPlanner};
use trajred::report::fuzz::chain as fuzz;
use trajred::report::sweep::SweepOutcome;
use trajred::run::{
    chain_controller, predicted_clearance, predicted_tip_drift, run_chain, run_chain_with,
    ChainPlanKind, Outcome, MAX_TIP_DRIFT_M, NO_ROUTE_WITHIN_BUDGET,
};
use trajred::scenario::{ChainRun, CHAIN_BUILT_IN};

use crate::common;
use common::{bin, scratch};

/// `three_link` with fig1c's ball: 5 cm, dead centre of the end effector's straight
/// path.
fn three_link_ball() -> ChainRun {
    let text = CHAIN_BUILT_IN
        .iter()
        .find(|(n, _)| *n == "three_link")
        .unwrap()
        .1;
    let text = format!(
        "{text}\n[[obstacles]]\nshape = \"ball\"\npath_fraction = 0.5\npath_offset_m = 0.0\nradius_m = 0.05\n"
    );
    ChainRun::from_toml("three_link_ball.toml", &text).unwrap()
}

#[test]
fn a_ball_on_the_straight_path_of_a_three_link_arm_is_planned_around() {
    let s = three_link_ball();
    let straight = chain_controller(&s).unwrap();
    let (hit, _) = predicted_clearance(&s, &straight).unwrap();
    assert!(hit < 0.0, "the straight plan clears it by {hit} m");
    let e = run_chain(&s).unwrap();
    assert_eq!(e.planning.kind, ChainPlanKind::Planned);
    assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
    assert_eq!(e.contact_steps, 0);
    // The whole-arm clearance recomputed from the joint angles alone.
    let lowest = common::clearance_from_q(&e);
    println!(
        "straight plan {:.1} mm; planned: predicted {:.2} mm, run {:.2} mm from q, {} \
         evaluations, tracking {:.3e} m",
        1e3 * hit,
        1e3 * e.plan_min_clearance,
        1e3 * lowest,
        e.planning.evaluations,
        e.max_tracking_error
    );
    assert!(lowest >= 1e-3, "{lowest} m");
    assert!(e.plan_min_clearance >= s.margin, "{}", e.plan_min_clearance);
    assert!(
        e.max_tracking_error <= 1e-4,
        "{:.3e} m",
        e.max_tracking_error
    );
}

#[test]
fn a_search_that_runs_out_is_not_clear_and_a_run_without_a_plan_is_blocked() {
    let s = three_link_ball();
    let c = chain_controller(&s).unwrap();
    let obstacles = ChainClearance::new(c.estimate(), &s.obstacles).unwrap();
    let task = Task::new(
        s.samples,
        2,
        vec![Target {
            sample: s.samples,
            position: vec![s.target.x, s.target.y],
            velocity: vec![0.0, 0.0],
        }],
    )
    .unwrap();
    let x0 = s.start_position();
    let settings = ChainPlanSettings {
        evaluations: 1,
        ..ChainPlanSettings::for_margin(s.margin)
    };
    let found = ChainPlanner::new(
        c.internal_motion(),
        &obstacles,
        settings,
        (LiftedModel::new(s.arm.dt, s.samples, 2), &task),
        ([x0.x, x0.y, 0.0, 0.0], s.arm.start_q),
    )
    .unwrap()
    .search();
    assert!(!found.clear && found.evaluations == 1);
    assert_eq!(found.plan, *c.plan(), "one evaluation: the least-norm plan");
    // A scene of the fuzz the descent alone blocked (seed 1, 4 links, scene 61) is
    // reached from the sampling route's seed; a scene no route reaches is `blocked`,
    // NO_ROUTE_WITHIN_BUDGET (`chain_route.rs`).
    let r = fuzz::run_scene(4, 1, 61);
    assert_eq!(r.run.outcome, SweepOutcome::Run(Outcome::Reached));
    assert_eq!(r.plan, Some(ChainPlanKind::Routed));
    assert_eq!(r.run.contact_steps, 0);
    assert_eq!(NO_ROUTE_WITHIN_BUDGET, "no route found within budget");
}

/// The controller following the plan of the planner's descent from the least-norm plan
/// of `s`, whatever it is (not checked for clearance or for its predicted tip).
fn descent_controller(s: &ChainRun) -> ChainController {
    let c = chain_controller(s).unwrap();
    let obstacles = ChainClearance::new(c.estimate(), &s.obstacles).unwrap();
    let task = Task::new(
        s.samples,
        2,
        vec![Target {
            sample: s.samples,
            position: vec![s.target.x, s.target.y],
            velocity: vec![0.0, 0.0],
        }],
    )
    .unwrap();
    let x0 = s.start_position();
    let found = ChainPlanner::new(
        c.internal_motion(),
        &obstacles,
        ChainPlanSettings::for_margin(s.margin),
        (LiftedModel::new(s.arm.dt, s.samples, 2), &task),
        ([x0.x, x0.y, 0.0, 0.0], s.arm.start_q),
    )
    .unwrap()
    .search();
    let estimate = s.estimate();
    ChainController::new(
        found.plan,
        estimate,
        s.arm.gravity,
        (s.controller.kp, s.controller.kd),
        s.joint_task,
        s.arm.dt,
    )
    .with_obstacles(ChainClearance::new(&estimate, &s.obstacles).unwrap())
}

#[test]
fn a_seeded_slice_of_the_n_link_fuzz_keeps_the_issues_bar() {
    // The prediction is the run's: with every joint task (the clearance task's
    // first pull, a stiff spring, was 45–50 mm off at n = 4 and 5).
    let mut worst: f64 = 0.0;
    for (links, scenes) in [(3, 0..10), (4, 0..8), (5, 0..6), (6, 0..4)] {
        for i in scenes {
            let r = fuzz::run_scene(links, 2, i);
            println!(
                "n = {links} scene {i}: {} ({} task, plan {}, {} evaluations), {:.2} mm",
                r.run.outcome.name(),
                r.joint_task,
                r.plan.map_or("-", |p| p.name()),
                r.plan_evaluations,
                1e3 * r.run.min_clearance
            );
            assert!(r.run.started(), "n = {links} scene {i}: {}", r.run.reason);
            let ok = [Outcome::Reached, Outcome::Blocked]
                .map(SweepOutcome::Run)
                .contains(&r.run.outcome);
            assert!(ok, "n = {links} scene {i}: {}", r.run.reason);
            assert_eq!(r.run.contact_steps, 0, "n = {links} scene {i}");
            assert!(
                r.run.min_clearance >= 1e-3,
                "n = {links} scene {i}: {} m",
                r.run.min_clearance
            );
            if r.run.outcome == SweepOutcome::Run(Outcome::Reached) && r.run.min_clearance < 0.1 {
                let off = (r.run.plan_min_clearance - r.run.min_clearance).abs();
                assert!(off <= 3e-3, "n = {links} scene {i}: prediction {off} m off");
                worst = worst.max(off);
            }
        }
    }
    println!(
        "worst |predicted − run| least clearance: {:.2} mm",
        1e3 * worst
    );
}

/// `trajred fuzz --links 3 --count 6 --seed 3` on `threads` workers: its `fuzz.csv`
/// and its table (without the wall-time line).
fn fuzz_bytes(threads: &str) -> (String, String) {
    let dir = scratch(&format!("fuzz-links-{threads}"));
    let out = bin()
        .args(["fuzz", "--links", "3", "--count", "6", "--seed", "3"])
        .args(["--threads", threads, "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table: String = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.contains(" s wall"))
        .map(|l| format!("{l}\n"))
        .collect();
    (
        std::fs::read_to_string(dir.join("fuzz.csv")).unwrap(),
        table,
    )
}

#[test]
fn fuzz_links_gives_the_same_bytes_on_one_and_two_threads() {
    let one = fuzz_bytes("1");
    assert_eq!(one, fuzz_bytes("2"));
    assert_eq!(one.0.lines().count(), 7, "{}", one.0);
    assert!(
        one.1.contains("trajred fuzz --links 3 --seed 3"),
        "{}",
        one.1
    );
}

#[test]
fn fuzz_links_show_prints_the_scene_that_runs() {
    let out = bin()
        .args(["fuzz", "--links", "4", "--seed", "1", "--show", "2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let scene = fuzz::scene(4, 1, 2);
    assert_eq!(text, scene.text);
    assert!(text.starts_with("# trajred fuzz --links 4 --seed 1 --show 2\n"));
    let s = ChainRun::from_toml("shown.toml", &text).unwrap();
    assert_eq!(s.arm.chain.n(), 4);
    assert_eq!(s.obstacles.len(), scene.info.shapes.len());
    // Running the printed file is running the scene.
    let e = run_chain(&s).unwrap();
    let r = fuzz::run_scene(4, 1, 2);
    assert_eq!(r.run.outcome, SweepOutcome::Run(e.outcome));
    assert_eq!(r.run.final_error, e.final_error);
    assert_eq!(r.run.min_clearance, fuzz::csv_clearance(&e));
    // Out of range, or moving and limited at once: a usage error (`--moving` alone is
    // tests/chain_moving.rs', `--limits` tests/chain_limits.rs').
    for args in [
        &["fuzz", "--links", "2"][..],
        &["fuzz", "--links", "7"],
        &["fuzz", "--links", "3", "--limits", "--moving"],
    ] {
        let out = bin().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn a_run_whose_state_blows_up_without_a_nan_is_judged_diverged() {
    // Scene 137 of `fuzz --links 4 --seed 3`: its planned detour passes near a singular
    // pose; without the safety filter the joints reach 650 rad/s and then 1e160 rad/s,
    // all finite, and the run was judged `missed` (exit 0). A joint past
    // BREAKDOWN_SPEED_RADPS is a state that broke down.
    let text = fuzz::scene(4, 3, 137)
        .text
        .replace("[controller]\n", "[controller]\nsafety_filter = false\n");
    let s = ChainRun::from_toml("s137.toml", &text).unwrap();
    // Its descent's plan is no longer run: its predicted tip drifts off the plan by
    // more than MAX_TIP_DRIFT_M (the run takes the sampling route's plan and reaches);
    // run as it was, it still breaks down.
    let planned = descent_controller(&s);
    assert!(predicted_tip_drift(&planned, &s.arm.start_q) > MAX_TIP_DRIFT_M);
    assert_eq!(run_chain(&s).unwrap().outcome, Outcome::Reached);
    let e = run_chain_with(&s, planned).unwrap();
    assert_eq!(e.outcome, Outcome::Diverged);
    let fastest = e.rows.iter().map(|r| r.qd.amax()).fold(0.0, f64::max);
    assert!(fastest <= trajred::run::BREAKDOWN_SPEED_RADPS, "{fastest}");
    // With the filter (the fuzz's run) the arm is held off the ball instead.
    let r = fuzz::run_scene(4, 3, 137);
    assert_ne!(r.run.outcome, SweepOutcome::Run(Outcome::Diverged));
    assert_eq!(r.run.contact_steps, 0);
}
