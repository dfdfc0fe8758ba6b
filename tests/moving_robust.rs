//! Moving obstacles on scenes nobody wrote (issue 18): each defect's scene. The state
//! never breaks down (a target at the edge of the reach, a cuboid on a sinusoid); a
//! target is judged blocked over `[T, T + hold]` from the prediction and from what
//! happened, never from the obstacle's pose at `t = 0`; `blocked` is at rest;
//! predictions do not outlive the obstacle; the CSV's polygon positions are the
//! described centre moved by its motion.

use trajred::run::{self as episode, Episode, Outcome};
use trajred::scenario::Scenario;

use crate::common;

/// The paper's arm and start, 0.6 s to `target` (a `[target]` table's body), with
/// `obstacles` (`[[obstacles]]` tables) and `extra` lines (at the top).
fn scene(name: &str, target: &str, obstacles: &str, extra: &str) -> Scenario {
    let text = format!(
        "name = \"{name}\"\nduration_s = 0.6\ndt_s = 0.001\ngravity_mps2 = 0.0\n{extra}\n\
         [start]\nq_rad = [0.7853981633974483, 1.5707963267948966]\n\
         [target]\n{target}\n{obstacles}"
    );
    common::parse(&format!("{name}.toml"), &text)
}

/// Every row's joint state and torque are finite.
fn finite(e: &Episode) -> bool {
    e.rows.iter().all(|r| {
        r.q.iter()
            .chain(r.qd.iter())
            .chain(r.tau.iter())
            .all(|x| x.is_finite())
    })
}

#[test]
fn a_controller_step_at_a_singular_pose_stays_finite_and_bounded() {
    // |sin q2| = 1e-6, the arm stretched: the exact operational-space inverse asks
    // ~1e6 times the command of the joints. The guarded one stays within the filter's
    // joint-acceleration bound (1000 rad/s², about 2.5 kN·m on this arm).
    let s = scene("stretched", "offset_m = [0.25, 0.0]", "", "");
    let (mut controller, _, _) = episode::build_controller(&s).unwrap();
    let q = nalgebra::Vector2::new(0.3, 1e-6);
    let qd = nalgebra::Vector2::new(1.0, -2.0);
    for j in [0, 300, 600] {
        let cmd = controller.step(j, &q, &qd);
        assert!(
            cmd.torque.iter().all(|t| t.is_finite()) && cmd.torque.amax() < 3000.0,
            "sample {j}: torque {}",
            cmd.torque
        );
    }
}

#[test]
fn a_target_at_the_edge_of_the_reach_with_a_sinusoid_cuboid_never_breaks_down() {
    // The target 1 mm inside the reach (3.45 m): the plan ends at |sin q2| ≈ 0.02,
    // with a cuboid oscillating next to the path under the constant-velocity
    // prediction.
    let r = 3.449_f64;
    let a = 0.9_f64;
    let target = format!("position_m = [{}, {}]", r * a.cos(), r * a.sin());
    let cuboid = "[[obstacles]]\nshape = \"cuboid\"\nmotion = \"sinusoid\"\n\
                  path_fraction = 0.5\npath_offset_m = 0.15\nhalf_extents_m = [0.03, 0.02]\n\
                  amplitude_m = [0.06, 0.04]\nperiod_s = 0.5\n";
    for hold in ["", "[outcome]\nhold_s = 0.5\n"] {
        let text = format!("{cuboid}{hold}");
        let e = episode::run(&scene("edge", &target, &text, "")).unwrap();
        assert!(finite(&e), "a non-finite state");
        assert_ne!(e.outcome, Outcome::Diverged);
        assert!(e.peak_torque < 3000.0, "peak {} N·m", e.peak_torque);
    }
}

/// A 3 cm ball whose centre is `offset` (m) from the target at `t = 0`, moving at
/// `velocity` (m/s), with `more` keys; the free scene's target.
fn ball_at_target(name: &str, offset: [f64; 2], velocity: [f64; 2], more: &str) -> Scenario {
    let free = common::built_in("free");
    let c = [free.target.x + offset[0], free.target.y + offset[1]];
    let ball = format!(
        "[[obstacles]]\nshape = \"ball\"\nradius_m = 0.03\nmotion = \"constant_velocity\"\n\
         center_m = [{}, {}]\nvelocity_mps = [{}, {}]\n{more}",
        c[0], c[1], velocity[0], velocity[1]
    );
    scene(name, "offset_m = [0.25, 0.0]", &ball, "")
}

#[test]
fn a_ball_on_the_target_at_the_start_that_leaves_does_not_block_it() {
    // On the target at t = 0, gone upwards at 0.5 m/s: 0.3 m clear at T.
    let e = episode::run(&ball_at_target("leaves", [0.0, 0.0], [0.0, 0.5], "")).unwrap();
    assert!(e.blocked.is_none(), "{:?}", e.blocked);
    assert_eq!(
        e.outcome,
        Outcome::Reached,
        "{} mm off",
        e.final_error * 1e3
    );
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn a_ball_that_arrives_on_the_target_at_t_blocks_it_and_the_arm_rests_short() {
    // 0.3 m above the target at t = 0, coming down at 0.5 m/s: on it at T.
    let e = episode::run(&ball_at_target("arrives", [0.0, 0.3], [0.0, -0.5], "")).unwrap();
    assert_eq!(e.outcome, Outcome::Blocked, "{} mm/s", e.final_speed * 1e3);
    assert!(e.final_speed <= 0.01, "{} m/s", e.final_speed);
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn a_prediction_does_not_outlive_the_obstacle() {
    // Coming down onto the target, but gone at 0.3 s: constant velocity must not put it
    // on the target at T, and the target is reached.
    let e = episode::run(&ball_at_target(
        "vanishes",
        [0.0, 0.3],
        [0.0, -0.5],
        "vanish_s = 0.3\n",
    ))
    .unwrap();
    assert!(e.blocked.is_none(), "{:?}", e.blocked);
    assert_eq!(
        e.outcome,
        Outcome::Reached,
        "{} mm off",
        e.final_error * 1e3
    );
}

#[test]
fn a_block_the_obstacle_does_not_bear_out_is_not_the_outcome() {
    // Frozen prediction: the ball on the target at t = 0 is assumed to stay there, so
    // the arm is sent to a stop point; the ball leaves, the block is re-judged from the
    // latest measurement (every 10 ms), and once the target is clear the rest of the
    // motion is re-planned to it: the plan's target is restored as the obstacle is
    // observed, and the outcome says what happened instead of `blocked`.
    let s = ball_at_target(
        "frozen",
        [0.0, 0.0],
        [0.0, 0.5],
        "[controller]\nobstacle_prediction = \"frozen\"\n",
    );
    let clearance = s.clearance_at(&s.estimate(), 0.0).unwrap();
    assert!(
        trajred::run::blocked_target(&s, &clearance).is_some(),
        "the frozen prediction from t = 0 blocks the target"
    );
    let e = episode::run(&s).unwrap();
    assert!(e.blocked.is_none(), "{:?}", e.blocked);
    assert_eq!(e.replans, 1, "the rest of the motion re-planned once");
    assert_eq!(
        e.outcome,
        Outcome::Reached,
        "{} mm off",
        e.final_error * 1e3
    );
    assert_eq!(e.contact_steps, 0);
}

/// Scene 260 of `trajred fuzz --moving --seed 2` (kept as
/// `tests/scenes/fuzz-moving-2-260.toml`), a passable scene that missed its via point:
/// the `frozen` prediction from `t = 0` puts a ball on the via point, the via is
/// dropped from the plan (a `via in obstacle` block), but the ball moves on and the
/// via is clear at its time. The block is re-judged as the ball is observed and the
/// via point restored to the plan: met, and the run reaches.
#[test]
fn a_via_point_the_prediction_blocked_is_restored_when_it_clears() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenes/fuzz-moving-2-260.toml"
    );
    let s = common::parse(
        "fuzz-moving-2-260.toml",
        &std::fs::read_to_string(path).unwrap(),
    );
    let e = episode::run(&s).unwrap();
    assert!(e.blocked.is_none(), "{:?}", e.blocked);
    assert!(e.vias[0].met, "{} mm off", e.vias[0].position_error * 1e3);
    assert_eq!(e.outcome, Outcome::Reached);
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn the_csv_gives_a_polygon_at_its_described_centre() {
    // A triangle whose vertex mean is 13.3 mm from its `center_m`, moving at 0.1 m/s.
    let poly = "[[obstacles]]\nshape = \"polygon\"\ncenter_m = [1.0, 0.5]\n\
                vertices_m = [[0.0, 0.0], [0.04, 0.0], [0.0, 0.04]]\n\
                motion = \"constant_velocity\"\nvelocity_mps = [0.1, 0.0]\n";
    let e = episode::run(&scene("tri", "offset_m = [0.25, 0.0]", poly, "")).unwrap();
    let text = trajred::report::output::csv::render(&e);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for line in lines.step_by(97) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let t = v[col("t")];
        assert!((v[col("o0_x")] - (1.0 + 0.1 * t)).abs() < 1e-12, "t = {t}");
        assert!((v[col("o0_y")] - 0.5).abs() < 1e-12, "t = {t}");
    }
}

/// The free scene with a via point at the path's midpoint at 0.3 s (at the least-norm
/// motion's speed there) and a 3 cm ball `offset` (m) from the via at `t = 0`, moving
/// at `velocity` (m/s).
fn ball_at_via(name: &str, offset: [f64; 2], velocity: [f64; 2]) -> Scenario {
    let free = common::built_in("free");
    let via = free.start_position() + (free.target - free.start_position()) * 0.5;
    let c = [via.x + offset[0], via.y + offset[1]];
    let text = format!(
        "[[via]]\ntime_s = 0.3\nposition_m = [{}, {}]\nvelocity_mps = [0.625, 0.0]\n\
         [[obstacles]]\nshape = \"ball\"\nradius_m = 0.03\nmotion = \"constant_velocity\"\n\
         center_m = [{}, {}]\nvelocity_mps = [{}, {}]\n",
        via.x, via.y, c[0], c[1], velocity[0], velocity[1]
    );
    scene(name, "offset_m = [0.25, 0.0]", &text, "")
}

#[test]
fn a_ball_by_the_via_point_at_the_start_that_leaves_does_not_block_it() {
    // 5 mm from the arm at the via pose at t = 0 (inside the 1 cm margin), gone upwards
    // at 0.5 m/s: 0.15 m further at the via's time. Judged at t = 0 it blocked the via.
    let e = episode::run(&ball_at_via("via-leaves", [0.0, 0.05], [0.0, 0.5])).unwrap();
    assert!(e.blocked.is_none(), "{:?}", e.blocked);
    assert_eq!(e.contact_steps, 0);
    assert!(e.vias[0].met, "{:?}", e.vias[0]);
}

#[test]
fn a_ball_that_arrives_on_the_via_point_at_its_time_blocks_it() {
    // 0.15 m above the via point at t = 0, coming down at 0.5 m/s: on it at 0.3 s.
    let e = episode::run(&ball_at_via("via-arrives", [0.0, 0.15], [0.0, -0.5])).unwrap();
    let b = e.blocked.as_ref().expect("blocked");
    assert_eq!(
        b.reason,
        trajred::run::BlockReason::ViaInObstacle { via: 0 }
    );
    assert!(trajred::run::via_occupied(&e.scenario, 0));
}

#[test]
fn in_a_long_hold_the_crossing_ball_is_evaded_and_counted() {
    // `cross` held 5 s: the ball never stops and, predicted at constant velocity, lies
    // on the arm at the target pose near the end of the hold, so the target is blocked
    // and the arm rests at its stop point; the ball comes through it there at ~5.3 s.
    // The filter makes the arm evade: no contact, and the evasion is counted.
    let text = common::built_in_text("cross")
        .replace("[[obstacles]]", "[outcome]\nhold_s = 5.0\n\n[[obstacles]]");
    let e = episode::run(&common::parse("cross-hold.toml", &text)).unwrap();
    assert_eq!(e.contact_steps, 0);
    assert!(e.evasions >= 1, "{} evasions", e.evasions);
    assert!(finite(&e));
    // summary.json counts them.
    let json = trajred::report::output::json::summary(&[(&e, "cross.csv".into())]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["scenarios"][0]["evasions"], e.evasions);
    // The ball comes down onto link 1 near the base (at 0.4 m/s, at ~5.2 s) and goes on
    // forever: link 1 (1.93 m) cannot get back past it without touching it, so at the
    // end of the hold (5.6 s) the arm is still evading, not at rest: never `blocked`.
    assert_ne!(e.outcome, Outcome::Blocked);
}

/// Scene 69 of `trajred fuzz --moving --seed 1` (kept as
/// `tests/scenes/fuzz-moving-1-69.toml`), a passable scene that missed its via point:
/// a polygon on a sinusoid next to the path under the `frozen` prediction. The plan
/// meets the via point by construction (`ΦGΞ = 0`) all along, but the re-learned plan
/// moves under the arm and the arm was 4.1 mm, 47 mm/s off it at the via's time, the
/// PD loop closing only half of a 6.8 mm gap in the 90 ms before it. Within 0.1 s of a
/// target the feedback now steers the measured deviation to zero at the target (the
/// least-norm input over the remaining samples): the via is met and the run reaches.
#[test]
fn the_arm_meets_the_via_point_the_plan_meets() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenes/fuzz-moving-1-69.toml"
    );
    let s = common::parse(
        "fuzz-moving-1-69.toml",
        &std::fs::read_to_string(path).unwrap(),
    );
    let e = episode::run(&s).unwrap();
    let via = &e.vias[0];
    // The plan sits on the via point at its time.
    let j = (via.time / s.dt).round() as usize;
    assert!((e.rows[j].x_plan - via.position).norm() < 1e-6);
    assert!(via.met, "{} mm off", via.position_error * 1e3);
    assert!(via.position_error < 1e-4, "{} m", via.position_error);
    assert_eq!(e.outcome, Outcome::Reached);
    assert_eq!(e.contact_steps, 0);
}
