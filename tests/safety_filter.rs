//! The safety filter (`trajred::control::safety`): its small QP is the exact least change, its
//! model of the clearance's acceleration matches the dynamics, it leaves clear motion
//! alone bit for bit, and it keeps the arm off obstacles that the plan runs through.
//!
//! Reference values: the QP against Dykstra's alternating projections (which converge
//! to the projection on an intersection of convex sets); the clearance's acceleration
//! against second differences of parry's exact clearance along `q + q̇t + ½q̈t²`, with
//! `q̈` from the analytic dynamics of `src/arm.rs`; the closed-loop cases against the
//! same run with the filter off.

use nalgebra::{Point2, Vector2};
use trajred::control::safety::{project, Constraint, SafetyFilter, SafetySettings};
use trajred::geometry::clearance::ArmClearance;
use trajred::geometry::obstacle::Obstacle;
use trajred::model::arm::Robot;
use trajred::run::{self as episode, Episode, Outcome};
use trajred::scenario::{Scenario, BUILT_IN};

use crate::common;
use common::Rng;

fn half_plane(a: Vector2<f64>, b: f64) -> Constraint {
    Constraint {
        a,
        b,
        link: 0,
        obstacle: 0,
        distance: 0.0,
    }
}

/// Dykstra's alternating projections onto the half-planes, from `x0`.
fn dykstra(x0: &Vector2<f64>, cs: &[Constraint]) -> Vector2<f64> {
    let mut x = *x0;
    let mut p = vec![Vector2::zeros(); cs.len()];
    for _ in 0..200_000 {
        for (c, pi) in cs.iter().zip(p.iter_mut()) {
            let y = x + *pi;
            let slack = c.a.dot(&y) - c.b;
            let xn = if slack >= 0.0 {
                y
            } else {
                y - c.a * (slack / c.a.norm_squared())
            };
            *pi = y - xn;
            x = xn;
        }
    }
    x
}

#[test]
fn the_small_qp_is_the_exact_least_change() {
    let mut rng = Rng::new(11);
    for case in 0..300 {
        let m = 1 + (rng.next_u64() % 4) as usize;
        // Feasible by construction: every half-plane holds at z with some slack.
        let z = Vector2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
        let cs: Vec<Constraint> = (0..m)
            .map(|_| {
                let ang = rng.uniform(0.0, std::f64::consts::TAU);
                let a = rng.uniform(0.1, 3.0) * Vector2::new(ang.cos(), ang.sin());
                half_plane(a, a.dot(&z) - rng.uniform(0.0, 2.0))
            })
            .collect();
        let nu = Vector2::new(rng.uniform(-8.0, 8.0), rng.uniform(-8.0, 8.0));
        let p = project(&nu, &cs);
        assert!(p.feasible, "case {case}");
        for c in &cs {
            assert!(c.a.dot(&p.nu) - c.b >= -1e-9, "case {case}: violates {c:?}");
        }
        let reference = dykstra(&nu, &cs);
        assert!(
            (p.nu - reference).norm() < 1e-6 * (1.0 + (reference - nu).norm()),
            "case {case}: {} vs Dykstra {}",
            p.nu,
            reference
        );
        if cs.iter().all(|c| c.a.dot(&nu) >= c.b) {
            assert_eq!(
                p.nu, nu,
                "case {case}: a feasible command must pass unchanged"
            );
        }
    }
}

#[test]
fn an_infeasible_qp_is_reported_and_takes_the_least_violation() {
    // ν_x ≥ 1 and ν_x ≤ −1: no ν meets both; the best violates each by 1.
    let cs = [
        half_plane(Vector2::new(1.0, 0.0), 1.0),
        half_plane(Vector2::new(-1.0, 0.0), 1.0),
    ];
    let p = project(&Vector2::new(0.0, 3.0), &cs);
    assert!(!p.feasible);
    assert!(
        p.nu.x.abs() < 1e-12 && (p.nu.y - 3.0).abs() < 1e-12,
        "{}",
        p.nu
    );
}

/// An obstacle of kind `k` placed `gap` (m) off the surface of link `i` at `q`, beside
/// the point at fraction `s` of the link.
fn obstacle_near(robot: &Robot, q: &Vector2<f64>, i: usize, s: f64, gap: f64, k: u64) -> Obstacle {
    let (a, b) = robot.link_segment(i, q);
    let axis = (b - a).normalize();
    let side = Vector2::new(-axis.y, axis.x);
    let on = a + s * (b - a);
    let r_link = robot.links[i].radius;
    let size = 0.03;
    let c = on + side * (r_link + gap + size);
    match k % 4 {
        0 => Obstacle::Ball {
            center: c,
            radius: size,
        },
        1 => Obstacle::Cuboid {
            center: c,
            half_extents: Vector2::new(size, size),
            angle: 0.3,
        },
        // At 60° to the link: a capsule parallel to the link has no unique closest
        // points, and its clearance a kink (no second derivative) when the link turns.
        2 => {
            let dir = 0.5 * axis + 0.75f64.sqrt() * side;
            Obstacle::Capsule {
                a: c - 0.03 * dir,
                b: c + 0.03 * dir,
                radius: size - 0.02,
            }
        }
        _ => Obstacle::Polygon {
            vertices: [(-1.0, -0.9), (1.0, -1.0), (0.7, 0.9), (-0.8, 1.0)]
                .iter()
                .map(|&(x, y)| Point2::new(c.x + size * x, c.y + size * y))
                .collect(),
        },
    }
}

#[test]
fn the_barrier_sees_the_true_acceleration_of_the_clearance() {
    let robot = Robot::default();
    let settings = SafetySettings::default();
    let filter = SafetyFilter::new(settings, 2, 1e-3);
    let mut rng = Rng::new(23);
    let mut checked = 0;
    for case in 0..200 {
        let q = Vector2::new(rng.uniform(-1.0, 2.5), rng.uniform(0.4, 2.6));
        let qd = Vector2::new(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5));
        let nu = Vector2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
        let i = (rng.next_u64() % 2) as usize;
        let o = obstacle_near(
            &robot,
            &q,
            i,
            rng.uniform(0.3, 0.9),
            rng.uniform(0.005, 0.03),
            rng.next_u64(),
        );
        let kind = o.kind();
        let clearance = ArmClearance::new(&robot, &[o]).unwrap();
        let Some(pair) = clearance.pair(i, 0, &q, 1.0) else {
            continue;
        };
        let grad = clearance.gradient(&pair, &q);
        let c = filter
            .constraint(&clearance, &pair, &grad, &q, &qd)
            .unwrap();
        let d_dot = grad.dot(&qd);
        // d̈ = aᵀν + c, with c recovered from b = −c − k₁ḋ − k₀(d − d_s).
        let c0 = -c.b - settings.k1 * d_dot - settings.k0 * (pair.distance - settings.distance);
        let predicted = c.a.dot(&nu) + c0;
        // Reference: the second difference of the exact clearance along the motion that
        // operational space control gives for ν under the same (exact) model.
        let j_inv = robot.jacobian(&q).try_inverse().unwrap();
        let qdd = j_inv * (nu - robot.jacobian_dot_qdot(&q, &qd));
        let d_at = |t: f64| {
            let qt = q + qd * t + 0.5 * qdd * t * t;
            clearance.pair(i, 0, &qt, 1.0).unwrap().distance
        };
        let dt = 2e-4;
        let reference = (d_at(dt) - 2.0 * d_at(0.0) + d_at(-dt)) / (dt * dt);
        // The quadratic term is a central difference over ε = 1 ms (eq. B4): O(ε²).
        let tol = 2e-2 + 1e-2 * reference.abs();
        assert!(
            (predicted - reference).abs() < tol,
            "case {case} (link {i}, {kind}): predicted {predicted} vs {reference} m/s²"
        );
        checked += 1;
    }
    assert!(checked > 150, "{checked} cases checked");
}

fn run(s: &Scenario) -> Episode {
    episode::run(s).expect("run")
}

fn with_filter(s: &Scenario, on: bool) -> Scenario {
    let mut s = s.clone();
    s.controller.safety.enabled = on;
    s
}

#[test]
fn built_in_scenarios_run_bit_for_bit_as_without_the_filter() {
    for (name, text) in BUILT_IN {
        let s = common::parse(name, text);
        // A moving obstacle may need the filter (tests/moving.rs); the static scenes
        // never do.
        if s.has_moving_obstacles() {
            continue;
        }
        let on = run(&s);
        assert_eq!(on.filter_interventions, 0, "{name}");
        let off = run(&with_filter(&s, false));
        assert_eq!(on.rows, off.rows, "{name}: the filter changed the run");
        assert_eq!(on.outcome, off.outcome);
        assert_eq!(on.contact_steps, 0, "{name}");
        let wanted = if name == "fig1f" {
            Outcome::Blocked
        } else {
            Outcome::Reached
        };
        assert_eq!(on.outcome, wanted, "{name}");
        assert!(on.final_speed <= 1e-2, "{name}: not at rest");
    }
}

fn scenario(extra: &str) -> Scenario {
    let text = format!("name = \"t\"\n[target]\noffset_m = [0.25, 0.0]\n{extra}");
    common::parse("t.toml", &text)
}

const BALL_ON_PATH: &str =
    "[[obstacles]]\nshape = \"ball\"\npath_fraction = 0.5\npath_offset_m = 0.0\nradius_m = 0.05\n";

/// The smallest clearance after the start, and at the start, in m.
fn clearances(e: &Episode) -> (f64, f64) {
    let after = e.rows[1..]
        .iter()
        .map(|r| r.clearance)
        .fold(f64::INFINITY, f64::min);
    (after, e.rows[0].clearance)
}

#[test]
fn a_plan_straight_through_the_ball_is_driven_around_it() {
    // Learning off: the plan stays the straight line through the ball's centre.
    for offset in [0.0, 0.02, -0.02] {
        let ball =
            BALL_ON_PATH.replace("path_offset_m = 0.0", &format!("path_offset_m = {offset}"));
        let s = scenario(&format!(
            "{ball}[controller]\niterations_per_sample = 0\npre_iterations_max = 0\n[outcome]\nhold_s = 0.5\n"
        ));
        let off = run(&with_filter(&s, false));
        assert!(
            off.contact_steps > 0,
            "offset {offset}: the unfiltered arm must hit the ball"
        );
        let on = run(&s);
        assert_eq!(on.contact_steps, 0, "offset {offset}");
        let (min, _) = clearances(&on);
        assert!(min > 0.0018, "offset {offset}: came within {min} m");
        assert!(on.filter_interventions > 0);
        // Sliding along the barrier, the arm gets past and reaches the target.
        assert_eq!(
            on.outcome,
            Outcome::Reached,
            "offset {offset}: {:?}",
            on.outcome
        );
    }
}

#[test]
fn the_paper_schedule_with_a_plan_still_crossing_never_touches() {
    // The paper's schedule (r = 1, no pre-iterations, K = 50) with a small gradient
    // step: the plan still crosses the ball when the arm gets there.
    let s = scenario(&format!(
        "{BALL_ON_PATH}[controller]\npreset = \"paper\"\nstep_scale = 0.02\n[outcome]\nhold_s = 2.0\n"
    ));
    let off = run(&with_filter(&s, false));
    assert!(
        off.contact_steps > 0,
        "the unfiltered arm must hit the ball"
    );
    let on = run(&s);
    assert_eq!(on.contact_steps, 0);
    assert!(clearances(&on).0 > 0.0018);
    assert!(on.filter_interventions > 0);
}

#[test]
fn model_error_and_noise_do_not_break_the_barrier() {
    for extra in [
        "[estimate]\nmass_scale = 0.8\ninertia_scale = 0.8\n",
        "[estimate]\nmass_scale = 1.2\ninertia_scale = 1.2\n",
        "[estimate]\nmass_scale = 1.2\ninertia_scale = 0.8\n",
        "[stress]\nq_noise_rad = 1e-4\nqd_noise_rad_per_s = 1e-3\nseed = 5\n",
        "[stress]\ntorque_noise_nm = 0.05\nseed = 6\n",
    ] {
        let s = scenario(&format!(
            "{BALL_ON_PATH}[controller]\niterations_per_sample = 0\npre_iterations_max = 0\n{extra}"
        ));
        let e = run(&s);
        assert_eq!(e.contact_steps, 0, "{extra}");
        // Noise and model error cost part of the 2 mm safety distance, not all of it.
        assert!(clearances(&e).0 > 0.001, "{extra}: {}", clearances(&e).0);
    }
}

#[test]
fn an_arm_the_filter_must_hold_back_ends_stopped_at_rest() {
    // A 2 cm ball that link 2 would sweep over on the way (found by the sweep): the
    // clear objective finds no way past, and only stopping keeps the arm clear. (The
    // global route finds one; with fewer iterations before motion than the route waits
    // for, `ROUTE_AFTER_ITERATIONS`, the plan stays the learning's.)
    let ball = "[[obstacles]]\nshape = \"ball\"\npath_fraction = 0.95\npath_offset_m = -0.15\nradius_m = 0.02\n";
    // The least-effort objective (the default) does find one, unfiltered and clear.
    let effort = run(&with_filter(
        &scenario(&format!("{ball}[outcome]\nhold_s = 0.5\n")),
        false,
    ));
    assert_eq!(effort.outcome, Outcome::Reached);
    assert_eq!(effort.contact_steps, 0);
    let s = scenario(&format!(
        "{ball}[controller]\nobjective = \"clear\"\npre_iterations_max = 400\n[outcome]\nhold_s = 0.5\n"
    ));
    let off = run(&with_filter(&s, false));
    assert!(
        off.contact_steps > 0,
        "the unfiltered arm must hit the ball"
    );
    let on = run(&s);
    assert_eq!(on.outcome, Outcome::Stopped);
    assert_eq!(on.contact_steps, 0);
    assert!(on.final_speed <= s.speed_tolerance);
    let why = on.stopped.as_ref().expect("a reason");
    assert_eq!((why.obstacle, why.link), (0, 1));
    assert!(why.final_clearance > 0.0015, "{}", why.final_clearance);
    assert!(why.goal_error > 0.05);
}

/// The scenario with one ball, under the paper's schedule and gains, judged `hold` s
/// after `T`.
fn paper_with_ball(center: [f64; 2], radius: f64, hold: f64) -> Scenario {
    scenario(&format!(
        "[[obstacles]]\nshape = \"ball\"\ncenter_m = [{}, {}]\nradius_m = {radius}\n\
         [controller]\npreset = \"paper\"\n[outcome]\nhold_s = {hold}\n",
        center[0], center[1]
    ))
}

#[test]
fn an_arm_left_behind_at_t_gets_a_new_motion_in_a_long_hold() {
    // Found by the paper-schedule sweep: with r = 1, no iterations before motion and
    // K = 50, the plan still crosses this ball when the arm gets there; the filter holds
    // the arm, and at T it is 11 cm short. Pure feedback drags it along the barrier for
    // seconds (still 113 mm short and moving 5 s later); a new point-to-point motion
    // from where it is learns a way around and reaches.
    let center = [0.45991378028648466, 2.364518395093589];
    let e = run(&paper_with_ball(center, 0.05, 5.0));
    assert!(e.replans >= 1);
    assert_eq!(e.contact_steps, 0);
    assert_eq!(e.outcome, Outcome::Reached, "{:?}", e.outcome);
    // A hold shorter than 2T keeps feedback only: no new motion.
    let e = run(&paper_with_ball(center, 0.05, 1.0));
    assert_eq!(e.replans, 0);
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn an_arm_still_off_its_goal_after_a_new_motion_gets_another() {
    // Found by the paper-schedule sweep (a 2 cm ball). The first new motion, planned
    // while the arm held still next to the ball from T on, still swings wide round
    // the ball (at up to 1.8 m/s), and K = 50 tracks it so loosely that the arm ends it
    // 9 mm short; a second new motion, clear of the ball, takes it to the goal.
    let e = run(&paper_with_ball(
        [0.48241378028648463, 2.364518395093589],
        0.02,
        5.0,
    ));
    assert!(e.replans >= 2, "{}", e.replans);
    assert_eq!(e.contact_steps, 0);
    assert_eq!(e.outcome, Outcome::Reached, "{:?}", e.outcome);
}
