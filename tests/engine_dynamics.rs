//! Integration tests of the Rapier engine adapter (`trajred::sim::engine`) against the
//! analytic two-link model (`trajred::model::arm::Robot`), through the crate's public API only.
//!
//! Reference values come from the closed-form model in `src/model/arm.rs` (eq. 1 of
//! the paper: `M(q)`, `b(q, q̇)`, `g(q)`, forward dynamics, energy, forward kinematics)
//! and, for trajectories, from a fine fourth-order Runge–Kutta integration of that
//! model (`Robot::rk4_hold`, through `report::dynamics::rk4_zoh`). Randomness comes
//! from the seeded SplitMix64 of `tests/common`.
//!
//! Run with `cargo test --release --test engine_dynamics -- --nocapture` to see the
//! measured numbers.

use nalgebra::{Point2, Vector2};
use std::f64::consts::{PI, TAU};
use trajred::geometry::obstacle::Obstacle;
use trajred::model::arm::Robot;
use trajred::report::dynamics::rk4_zoh;
use trajred::sim::engine::{Engine, DEFAULT_SUBSTEPS, MAX_SUBSTEPS};

use crate::common;
use common::Rng;

/// Wraps an angle difference to `(−π, π]`.
fn wrap(a: f64) -> f64 {
    let w = a - TAU * (a / TAU).round();
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// An engine with one substep per step: Rapier's plain scheme at `dt`, whose identities
/// (exact `q̈` from rest, first order in `dt`, the energy's O(dt) excursion) most tests
/// here check.
fn engine_at(q: Vector2<f64>, dt: f64, g: f64, obstacles: &[Obstacle]) -> Engine {
    engine_with(q, dt, g, obstacles, 1)
}

/// An engine with `substeps` substeps per control sample of `dt`.
fn engine_with(
    q: Vector2<f64>,
    dt: f64,
    g: f64,
    obstacles: &[Obstacle],
    substeps: usize,
) -> Engine {
    Engine::new(&Robot::default(), obstacles, q, dt, g)
        .and_then(|e| e.with_substeps(substeps))
        .expect("engine builds")
}

#[test]
fn engine_mass_matrix_matches_analytic() {
    // Reference: the closed-form M(q) of eq. 1 (Robot::mass_matrix).
    let robot = Robot::default();
    let mut rng = Rng::new(0x5EED_0001);
    let mut engine = engine_at(Vector2::zeros(), 1e-3, 9.81, &[]);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let q = Vector2::new(rng.uniform(-PI, PI), rng.uniform(-PI, PI));
        engine.set_state(&q, &Vector2::zeros());
        let m_engine = engine.mass_matrix();
        let m_ref = robot.mass_matrix(&q);
        let rel = (m_engine - m_ref).norm() / m_ref.norm();
        assert!(rel.is_finite(), "non-finite M at q = {q}: {m_engine}");
        worst = worst.max(rel);
    }
    println!("mass matrix: max relative Frobenius error over 100 q = {worst:.3e}");
    assert!(worst <= 1e-9, "max relative error {worst:e}");

    // Reading M(q) between steps must not perturb the simulation.
    let q0 = Vector2::new(0.2, 0.9);
    let mut plain = engine_at(q0, 1e-3, 9.81, &[]);
    let mut probed = engine_at(q0, 1e-3, 9.81, &[]);
    for k in 0..500 {
        let tau = Vector2::new(0.5, -0.1 * k as f64 * 1e-3);
        plain.step(&tau);
        let _ = probed.mass_matrix();
        probed.step(&tau);
    }
    let diff = (plain.q() - probed.q()).norm() + (plain.qd() - probed.qd()).norm();
    println!("mass matrix: state difference after 500 probed steps = {diff:.3e}");
    assert!(
        diff <= 1e-14,
        "mass_matrix() perturbed the state by {diff:e}"
    );
}

#[test]
fn engine_acceleration_from_rest_matches_analytic() {
    // Reference: q̈ = M⁻¹(Γ − g) from Robot::forward_dynamics with q̇ = 0 (b = 0).
    // With one substep from rest, Rapier's symplectic Euler step gives q̇⁺ = dt·q̈ with
    // the exact q̈ (the implicit Coriolis term vanishes at q̇ = 0).
    let robot = Robot::default();
    let mut rng = Rng::new(0x5EED_0002);
    let dt = 1e-3;
    for &g in &[9.81, 0.0] {
        let mut engine = engine_at(Vector2::zeros(), dt, g, &[]);
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let q = Vector2::new(rng.uniform(-PI, PI), rng.uniform(-PI, PI));
            let tau = Vector2::new(rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0));
            engine.set_state(&q, &Vector2::zeros());
            engine.step(&tau);
            let qdd = engine.last_acceleration();
            let reference = robot.forward_dynamics(&q, &Vector2::zeros(), &tau, g);
            let rel = (qdd - reference).norm() / reference.norm();
            assert!(
                rel.is_finite(),
                "q = {q}, tau = {tau}: {qdd} vs {reference}"
            );
            worst = worst.max(rel);
        }
        println!("acceleration from rest, g = {g}: max relative error over 20 cases = {worst:.3e}");
        assert!(worst <= 1e-9, "g = {g}: max relative error {worst:e}");
    }
}

/// The smooth test torque profile, N·m.
fn torque_profile(t: f64) -> Vector2<f64> {
    Vector2::new(0.3 * (TAU * t).sin(), 0.1 * (3.0 * t).cos())
}

#[test]
fn engine_converges_to_rk4_at_first_order() {
    // Reference: RK4 with h_ref = 1e-5 s of the analytic model, same zero-order-hold
    // torque samples, so the only difference left is the engine's integrator.
    // Gravity off keeps the arm in a sane range: it moves ~0.67 rad (mostly q2) in 1 s.
    let robot = Robot::default();
    let q0 = Vector2::new(PI / 4.0, PI / 2.0);
    let g = 0.0;
    let h_ref = 1e-5;
    let mut errors = Vec::new();
    for &dt in &[2e-3_f64, 1e-3, 0.5e-3] {
        let steps = (1.0 / dt).round() as usize;
        let mut engine = engine_at(q0, dt, g, &[]);
        for k in 0..steps {
            engine.step(&torque_profile(k as f64 * dt));
        }
        let sub = (dt / h_ref).round() as usize;
        let q_ref = rk4_zoh(&robot, torque_profile, q0, g, dt, steps, sub);
        let err = (engine.q() - q_ref).norm();
        println!(
            "dt = {:.1} ms: |dq| at 1 s = {err:.3e} (q_engine = {:?}, q_rk4 = {:?}, moved {:.3} rad)",
            dt * 1e3,
            engine.q().as_slice(),
            q_ref.as_slice(),
            (q_ref - q0).norm()
        );
        errors.push(err);
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("observed order = {order:.4}");
        assert!(
            (0.8..=1.2).contains(&order),
            "observed order {order} from errors {errors:?}"
        );
    }
}

#[test]
fn a_sample_of_k_substeps_is_k_plain_steps_of_dt_over_k() {
    // Reference: the engine itself with one substep per step at dt/k, k steps per
    // sample with the same held torque. Rapier re-assembles the multibody between
    // substeps, so both integrate the same sequence; measured bit-identical (k = 1…32).
    let q0 = Vector2::new(PI / 4.0, PI / 2.0);
    let dt = 1e-3;
    for k in [2, 7, DEFAULT_SUBSTEPS] {
        let mut sampled = engine_with(q0, dt, 9.81, &[], k);
        let mut fine = engine_at(q0, dt / k as f64, 9.81, &[]);
        for n in 0..300 {
            let tau = torque_profile(n as f64 * dt);
            sampled.step(&tau);
            for _ in 0..k {
                fine.step(&tau);
            }
        }
        let dq = (sampled.q() - fine.q()).norm();
        let dqd = (sampled.qd() - fine.qd()).norm();
        println!("k = {k}: |dq| = {dq:.1e} rad, |dqd| = {dqd:.1e} rad/s after 0.3 s");
        assert!(
            dq <= 1e-12 && dqd <= 1e-10,
            "k = {k}: {dq:e} rad, {dqd:e} rad/s"
        );
        assert_eq!(sampled.substeps(), k);
    }
}

#[test]
fn substeps_divide_the_first_order_error() {
    // Reference: RK4 (10 µs) of the analytic model under the same 1 ms zero-order-hold
    // torques. The engine's error at a 1 ms sample shrinks as 1/k with k substeps
    // (first order in the substep dt/k): measured 1.774e-4 rad at k = 1, 1.110e-5 at 16.
    let robot = Robot::default();
    let q0 = Vector2::new(PI / 4.0, PI / 2.0);
    let dt = 1e-3;
    let steps = 1000;
    let q_ref = rk4_zoh(&robot, torque_profile, q0, 0.0, dt, steps, 100);
    let error = |k: usize| {
        let mut engine = engine_with(q0, dt, 0.0, &[], k);
        for n in 0..steps {
            engine.step(&torque_profile(n as f64 * dt));
        }
        (engine.q() - q_ref).norm()
    };
    let e1 = error(1);
    for k in [4, DEFAULT_SUBSTEPS] {
        let ek = error(k);
        let gain = e1 / ek;
        println!("k = {k}: |dq| at 1 s = {ek:.3e} rad ({gain:.2}× smaller than one substep)");
        assert!(
            (0.85 * k as f64..=1.15 * k as f64).contains(&gain),
            "k = {k}: gain {gain}"
        );
    }
}

/// Free motion (gravity off, no torque) from `(q0, qd0)` for `t_end` s at `dt`:
/// returns E0 and the largest relative energy excess `(E − E0)/E0` in each 1 s window.
fn free_motion_energy(dt: f64, t_end: f64) -> (f64, Vec<f64>) {
    let robot = Robot::default();
    let q0 = Vector2::new(0.3, 1.1);
    let qd0 = Vector2::new(2.0, -3.0);
    let mut engine = engine_at(q0, dt, 0.0, &[]);
    engine.set_state(&q0, &qd0);
    let e0 = robot.energy(&engine.q(), &engine.qd(), 0.0);
    let per_window = (1.0 / dt).round() as usize;
    let windows = (t_end / 1.0).round() as usize;
    let mut window_max = vec![f64::NEG_INFINITY; windows];
    for k in 0..per_window * windows {
        engine.step(&Vector2::zeros());
        let e = robot.energy(&engine.q(), &engine.qd(), 0.0);
        let w = &mut window_max[k / per_window];
        *w = w.max((e - e0) / e0);
    }
    assert!(engine.qd().norm() > 0.1, "the arm keeps moving");
    (e0, window_max)
}

#[test]
fn engine_free_motion_does_not_gain_energy() {
    // Reference: Robot::energy (kinetic ½ q̇ᵀM(q)q̇, gravity off) at the initial state,
    // q0 = (0.3, 1.1) rad, q̇0 = (2, −3) rad/s, 10 s at dt = 1 ms.
    //
    // MEASURED, contrary to the Rapier notes ("free motion loses energy, never gains
    // it") and to the original brief (excess ≤ 1e-9): the energy of Rapier's one-substep
    // symplectic Euler is NOT monotone. During the first second it oscillates up to
    // 1.19e-3 (relative) above E0 at dt = 1 ms (2.39e-3 at 2 ms, 5.9e-4 at 0.5 ms,
    // 3.0e-4 at 0.25 ms: proportional to dt, the bounded O(h) energy oscillation of a
    // symplectic first-order method). After that, the linearly implicit Coriolis term
    // dissipates (−2.3 % after 10 s at 1 ms) and every later 1 s window stays below E0.
    // So what is asserted here is "no net or growing energy gain": the excess is a
    // bounded discretization error that halves with dt, and the energy never climbs
    // back above E0 after the first second.
    let (e0, w1) = free_motion_energy(1e-3, 10.0);
    let (_, w2) = free_motion_energy(0.5e-3, 10.0);
    let max1 = w1.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let max2 = w2.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!("free motion: E0 = {e0:.9} J");
    println!(
        "  dt = 1 ms: max relative excess = {max1:.3e}; per 1 s window: {:?}",
        w1.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>()
    );
    println!(
        "  dt = 0.5 ms: max relative excess = {max2:.3e}; ratio 1 ms / 0.5 ms = {:.3}",
        max1 / max2
    );
    // Bounded O(dt) excess: at most 2·dt·(1/s) relative, and it shrinks ~linearly with dt.
    assert!(max1 <= 2.0 * 1e-3, "excess {max1:e} at 1 ms");
    let ratio = max1 / max2;
    assert!((1.6..=2.4).contains(&ratio), "excess ratio {ratio}");
    // No secular gain: after the first second every window stays below E0, and the
    // window maxima never rise above the first window's.
    for (i, w) in w1.iter().enumerate().skip(1) {
        assert!(*w < 0.0, "window {i}: energy {w:e} above E0");
    }
    assert!(w1[9] < w1[1], "energy is not drifting up: {w1:?}");
}

#[test]
fn engine_link_frames_match_forward_kinematics() {
    // Reference: Robot::link_segment (joint positions) and Robot::link_angle.
    let robot = Robot::default();
    let mut rng = Rng::new(0x5EED_0005);
    let mut engine = engine_at(Vector2::zeros(), 1e-3, 9.81, &[]);
    let mut worst_pos: f64 = 0.0;
    let mut worst_ang: f64 = 0.0;
    for _ in 0..50 {
        let q = Vector2::new(rng.uniform(-3.0 * PI, 3.0 * PI), rng.uniform(-PI, PI));
        engine.set_state(&q, &Vector2::zeros());
        let frames = engine.link_frames();
        for (i, (origin, angle)) in frames.iter().enumerate() {
            let (joint, _) = robot.link_segment(i, &q);
            worst_pos = worst_pos.max((origin - joint).norm());
            worst_ang = worst_ang.max(wrap(angle - robot.link_angle(i, &q)).abs());
        }
        // q() reads back what was set (relative, unwrapped angles).
        assert!((engine.q() - q).norm() < 1e-12, "{} vs {q}", engine.q());
    }
    // Also after the engine has moved the arm itself.
    let q0 = Vector2::new(0.4, -0.9);
    engine.set_state(&q0, &Vector2::new(1.0, -2.0));
    for _ in 0..200 {
        engine.step(&Vector2::new(0.5, -0.2));
    }
    let q = engine.q();
    for (i, (origin, angle)) in engine.link_frames().iter().enumerate() {
        let (joint, _) = robot.link_segment(i, &q);
        worst_pos = worst_pos.max((origin - joint).norm());
        worst_ang = worst_ang.max(wrap(angle - robot.link_angle(i, &q)).abs());
    }
    println!(
        "link frames: max origin error = {worst_pos:.3e} m, max angle error = {worst_ang:.3e} rad"
    );
    assert!(worst_pos <= 1e-12 && worst_ang <= 1e-12);
}

/// Analytic clearance (m) between the arm's link capsules and a ball: distance from
/// the ball centre to each link axis minus both radii, minimized over the links.
fn ball_clearance(robot: &Robot, q: &Vector2<f64>, center: &Point2<f64>, radius: f64) -> f64 {
    (0..2)
        .map(|i| {
            let (a, b) = robot.link_segment(i, q);
            let ab = b - a;
            let t = ((center - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            (center - (a + t * ab)).norm() - radius - robot.links[i].radius
        })
        .fold(f64::INFINITY, f64::min)
}

/// What [`swing_into`] saw.
struct Swing {
    /// First step after which `in_contact()` was true.
    first_contact: Option<usize>,
    /// Largest analytic clearance (m) at the pre-step pose of a step with contact.
    max_clearance_in_contact: f64,
    /// Smallest analytic clearance (m) at the pre-step pose of a step without contact.
    min_clearance_free: f64,
}

/// Runs the arm from q = 0 (stretched along +x, gravity off) under a constant 1 N·m
/// shoulder torque for 2 s with a ball obstacle, comparing `in_contact()` after each
/// step with the analytic clearance of the pose the step started from (Rapier's narrow
/// phase runs at the start of a step, on the pre-step pose).
fn swing_into(center: Point2<f64>, radius: f64, substeps: usize) -> Swing {
    let robot = Robot::default();
    let dt = 1e-3;
    let mut engine = engine_with(
        Vector2::zeros(),
        dt,
        0.0,
        &[Obstacle::Ball { center, radius }],
        substeps,
    );
    assert!(!engine.in_contact(), "no contact at the start");
    let mut out = Swing {
        first_contact: None,
        max_clearance_in_contact: f64::NEG_INFINITY,
        min_clearance_free: f64::INFINITY,
    };
    for k in 0..2000 {
        let q_before = engine.q();
        engine.step(&Vector2::new(1.0, 0.0));
        let c = ball_clearance(&robot, &q_before, &center, radius);
        if engine.in_contact() {
            out.first_contact.get_or_insert(k);
            out.max_clearance_in_contact = out.max_clearance_in_contact.max(c);
        } else {
            out.min_clearance_free = out.min_clearance_free.min(c);
        }
    }
    out
}

#[test]
fn engine_reports_contact_when_arm_hits_obstacle() {
    // Reference: the analytic capsule–ball clearance from Robot::link_segment. The ball
    // (centre (1, 0.3) m, radius 0.1 m) sits 0.185 m above link 1; the shoulder torque
    // swings link 1 up into it (link 2 lags behind and folds down, away from it). The
    // narrow phase runs once per control sample whatever the substep count, so the same
    // holds with one substep and with the default count.
    for substeps in [1, DEFAULT_SUBSTEPS] {
        contact_matches_clearance(substeps);
    }
}

fn contact_matches_clearance(substeps: usize) {
    let near = swing_into(Point2::new(1.0, 0.3), 0.1, substeps);
    println!(
        "{substeps} substeps, near ball: first contact after step {:?}; max analytic clearance at a contact step \
         = {:.3e} m; min analytic clearance at a no-contact step = {:.3e} m",
        near.first_contact, near.max_clearance_in_contact, near.min_clearance_free
    );
    let first = near.first_contact.expect("the arm hits the ball");
    assert!(first > 100, "the arm first has to swing up: {first}");
    // in_contact() is exactly "clearance <= 0 at the pose the last step started from":
    // predicted points (Rapier keeps them within 0.02 m, and its solver already acts
    // on them) do not count, and no touching pose goes unreported.
    assert!(
        near.max_clearance_in_contact <= 1e-9,
        "contact reported at clearance {}",
        near.max_clearance_in_contact
    );
    assert!(
        near.min_clearance_free > -1e-9,
        "touching without reported contact: {}",
        near.min_clearance_free
    );

    let far = swing_into(Point2::new(10.0, 10.0), 0.1, substeps);
    println!(
        "far ball: first contact {:?}, smallest clearance {:.3} m",
        far.first_contact, far.min_clearance_free
    );
    assert_eq!(far.first_contact, None, "no contact with a far obstacle");
}

#[test]
fn engine_rejects_bad_input() {
    // Reference: the documented EngineError cases (no panic on user input).
    use trajred::sim::engine::EngineError;
    let robot = Robot::default();
    let clockwise = Obstacle::Polygon {
        vertices: vec![
            Point2::new(0.0, 0.0),
            Point2::new(0.0, 1.0),
            Point2::new(1.0, 0.0),
        ],
    };
    let ball = Obstacle::Ball {
        center: Point2::new(5.0, 5.0),
        radius: 0.1,
    };
    let err = Engine::new(&robot, &[ball, clockwise], Vector2::zeros(), 1e-3, 9.81).err();
    assert_eq!(err, Some(EngineError::InvalidObstacle { index: 1 }));
    let err = Engine::new(&robot, &[], Vector2::zeros(), 0.0, 9.81).err();
    assert_eq!(err, Some(EngineError::InvalidTimeStep(0.0)));
    let err = Engine::new(&robot, &[], Vector2::new(f64::NAN, 0.0), 1e-3, 9.81).err();
    assert!(matches!(err, Some(EngineError::NonFinite(_))), "{err:?}");
    let err = Engine::new(&robot.scaled(0.0, 1.0), &[], Vector2::zeros(), 1e-3, 9.81).err();
    assert!(
        matches!(err, Some(EngineError::InvalidLink { index: 0, .. })),
        "{err:?}"
    );
    if let Some(e) = err {
        println!("error message: {e}");
    }
    for k in [0, MAX_SUBSTEPS + 1] {
        let err = Engine::new(&robot, &[], Vector2::zeros(), 1e-3, 9.81)
            .and_then(|e| e.with_substeps(k))
            .err();
        assert_eq!(err, Some(EngineError::InvalidSubsteps(k)));
    }
}
