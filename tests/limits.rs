//! Hard limits (`robot.links[i]`: `torque_limit_nm`, `joint_limits_rad`,
//! `velocity_limit_radps`): the engine's motors saturate, its joints have end stops,
//! a start outside its stops is bad input, a torque limit below the holding torque at
//! the target (or a target outside the stops) blocks the run before it moves, and a
//! scenario without any limit key writes what it always wrote.

use nalgebra::Vector2;
use trajred::model::arm::Robot;
use trajred::sim::engine::Engine;

use crate::common;

/// An engine of the Table I arm at `q`, 1 ms samples, gravity `g` (m/s²), with limits.
fn engine(
    q: Vector2<f64>,
    g: f64,
    torque: [Option<f64>; 2],
    joints: [Option<[f64; 2]>; 2],
) -> Engine {
    Engine::new(&Robot::default(), &[], q, 1e-3, g)
        .and_then(|e| e.with_limits(torque, joints))
        .expect("engine")
}

#[test]
fn the_motor_applies_at_most_its_limit() {
    let mut e = engine(Vector2::new(0.3, 1.0), 0.0, [Some(0.5), None], [None, None]);
    let mut free = engine(Vector2::new(0.3, 1.0), 0.0, [None, None], [None, None]);
    let mut clamped = engine(Vector2::new(0.3, 1.0), 0.0, [None, None], [None, None]);
    for _ in 0..200 {
        e.step(&Vector2::new(3.0, -0.2));
        free.step(&Vector2::new(3.0, -0.2));
        clamped.step(&Vector2::new(0.5, -0.2));
        assert_eq!(e.last_applied_torque(), Vector2::new(0.5, -0.2));
        assert_eq!(free.last_applied_torque(), Vector2::new(3.0, -0.2));
    }
    // Saturated at 0.5 N·m is the same motion as commanding 0.5 N·m.
    assert_eq!(e.q(), clamped.q());
    assert!((e.q() - free.q()).norm() > 1e-2);
}

#[test]
fn a_joint_driven_into_its_stop_stops_there() {
    let stop = 1.2;
    let q0 = Vector2::new(0.0, 1.0);
    let mut e = engine(q0, 0.0, [None, None], [None, Some([-1.0, stop])]);
    let mut free = engine(q0, 0.0, [None, None], [None, None]);
    let mut worst: f64 = 0.0;
    for k in 0..1500 {
        e.step(&Vector2::new(0.0, 0.3));
        free.step(&Vector2::new(0.0, 0.3));
        if k > 1000 {
            worst = worst.max((e.q()[1] - stop).abs());
        }
    }
    println!("overshoot past the stop: {:.2e} rad", worst);
    // The free joint went far past; the limited one rests at its stop.
    assert!(free.q()[1] > stop + 0.5, "{}", free.q()[1]);
    assert!(worst < 2e-3, "{worst}");
    assert!(e.qd()[1].abs() < 0.05, "{}", e.qd()[1]);
}

#[test]
fn without_limits_the_engine_is_unchanged() {
    let q0 = Vector2::new(0.4, 1.3);
    let mut plain = Engine::new(&Robot::default(), &[], q0, 1e-3, 9.81).expect("engine");
    let mut limited = engine(q0, 9.81, [None, None], [None, None]);
    for k in 0..300 {
        let tau = Vector2::new((k as f64 * 0.01).sin(), 0.1);
        plain.step(&tau);
        limited.step(&tau);
    }
    assert_eq!(plain.q(), limited.q());
    assert_eq!(plain.qd(), limited.qd());
}

/// The built-in `fig1c` (gravity off) with `gravity` (m/s²) and the given
/// `[[robot.links]]` keys (one string of TOML lines per link).
fn fig1c_with(gravity: f64, links: [&str; 2]) -> trajred::scenario::Scenario {
    let text = common::built_in_text("fig1c")
        .replace("gravity_mps2 = 0.0", &format!("gravity_mps2 = {gravity}"));
    let mut text = text.to_string();
    for l in links {
        text.push_str(&format!("\n[[robot.links]]\n{l}\n"));
    }
    common::parse("fig1c.toml", &text)
}

#[test]
fn a_saturated_run_applies_at_most_the_limit_and_counts_it() {
    // The plan keeps the limit (its peak, 4.308 N·m unlimited, is inside 99 % of it),
    // so only the feedback under a seeded torque disturbance (0.2 N·m) can ask for
    // more: the motor saturates at the limit, and the steps are counted.
    let mut s = fig1c_with(0.0, ["torque_limit_nm = 4.4", ""]);
    s.stress.torque_noise = 0.2;
    let e = trajred::run::run(&s).expect("run");
    assert!(e.rows.iter().all(|r| r.tau_applied[0].abs() <= 4.4));
    let saturated = e.rows.iter().filter(|r| r.tau[0].abs() > 4.4).count();
    assert!(saturated > 0);
    assert_eq!(e.limit_steps[0].saturated, saturated);
    assert_eq!(e.limit_steps[1].saturated, 0);
    assert!(e.plan_peak_torque[0] <= 4.4, "{:?}", e.plan_peak_torque);
    let json = trajred::report::output::json::summary(&[(&e, "fig1c.csv".into())]);
    assert!(
        json.contains(&format!("\"saturated_steps\": {saturated},")),
        "{json}"
    );
    assert!(json.contains("\"joint_limits_rad\": null"), "{json}");
    let csv = trajred::report::output::csv::render(&e);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("filter_dnu,tau1_applied,tau2_applied"));
    let table = trajred::report::output::table::render(&[(e.clone(), 0.0)]);
    assert!(table.contains("/4.4!"), "{table}");
}

#[test]
fn a_torque_limit_below_the_holding_torque_blocks_at_once() {
    let s = fig1c_with(9.81, ["torque_limit_nm = 0.5", ""]);
    let e = trajred::run::run(&s).expect("run");
    let b = e.blocked.as_ref().expect("blocked");
    // 0.5 N·m cannot hold the start pose either (it needs about 4.9 N·m), so the arm
    // sags under gravity; `blocked` means at rest short of the target, so a sagging arm
    // is `missed` (the block and its reason stay recorded).
    assert!(
        ["blocked", "missed"].contains(&e.outcome.name()),
        "{}",
        e.outcome.name()
    );
    assert_eq!(b.reason.name(), "torque limit");
    assert_eq!(b.reason.joint(), Some(0));
    // Held at rest at the start (the motor saturates, so the arm may sag a little).
    assert_eq!(b.stop, s.start_position());
    let line = b.describe(s.margin, &s.target);
    assert!(line.contains("needs") && !line.contains("  "), "{line}");
    let json = trajred::report::output::json::summary(&[(&e, "fig1c.csv".into())]);
    assert!(json.contains("\"reason\": \"torque limit\""), "{json}");
    assert!(json.contains("\"least_duration_s\": null"), "{json}");
    assert!(json.contains("\"joint\": 1,"), "{json}");
    // The same limit without gravity holds nothing: not blocked.
    let s = fig1c_with(0.0, ["torque_limit_nm = 0.5", ""]);
    assert!(trajred::run::blocked_limits(&s).is_none());
}

#[test]
fn a_target_outside_the_joint_stops_blocks_at_once() {
    let s = common::built_in("fig1c");
    let branch = trajred::model::arm::ElbowBranch::of(&s.start_q);
    let qt = s
        .robot
        .inverse_kinematics(&s.target, branch, s.start_q[0])
        .expect("reach");
    let q2 = s.start_q[1];
    let mid = 0.5 * (q2 + qt[1]);
    let stops = if qt[1] > q2 {
        [q2 - 0.1, mid]
    } else {
        [mid, q2 + 0.1]
    };
    let s = fig1c_with(
        0.0,
        [
            "",
            &format!("joint_limits_rad = [{}, {}]", stops[0], stops[1]),
        ],
    );
    let b = trajred::run::blocked_limits(&s).expect("blocked");
    assert_eq!(b.reason.name(), "joint limit");
    assert_eq!(b.reason.joint(), Some(1));
    // Stops that hold the target too block nothing.
    let s = fig1c_with(0.0, ["", "joint_limits_rad = [-3, 3]"]);
    assert!(trajred::run::blocked_limits(&s).is_none());
}

#[test]
fn without_limit_keys_no_output_changes() {
    let e = trajred::run::run(&common::built_in("free")).expect("run");
    assert!(!e.scenario.has_limits());
    let json = trajred::report::output::json::summary(&[(&e, "free.csv".into())]);
    for key in [
        "saturated_steps",
        "joint_limit_steps",
        "speed_limit_steps",
        "plan_peak_torque_nm",
        "joint_limits_rad",
        "velocity_limit_radps",
        "least_duration_s",
    ] {
        assert!(!json.contains(key), "{key}");
    }
    let csv = trajred::report::output::csv::render(&e);
    let head = csv.lines().next().unwrap();
    assert_eq!(head, trajred::report::output::csv::header(0));
    assert!(e.rows.iter().all(|r| r.tau_applied == r.tau));
}

#[test]
fn speed_and_joint_limit_rows_are_counted() {
    // The plan keeps joint 1 under 99 % of 0.25 rad/s (unlimited: 0.326 rad/s); a
    // seeded torque disturbance of 0.5 N·m pushes it over, and those steps are counted.
    let mut s = fig1c_with(0.0, ["velocity_limit_radps = 0.25", ""]);
    s.stress.torque_noise = 0.5;
    let e = trajred::run::run(&s).expect("run");
    let fast = e.rows.iter().filter(|r| r.qd[0].abs() > 0.25).count();
    assert!(fast > 0);
    assert_eq!(e.limit_steps[0].speed_limit, fast);
    assert_eq!(e.limit_steps[1].speed_limit, 0);
    let json = trajred::report::output::json::summary(&[(&e, "fig1c.csv".into())]);
    assert!(
        json.contains(&format!("\"speed_limit_steps\": {fast}\n")),
        "{json}"
    );
}
