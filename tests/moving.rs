//! Moving obstacles: the built-in `cross`, `appear` and `orbit` reach their targets
//! without contact; the clearance, recomputed here from the CSV's joint angles and
//! obstacle columns alone (forward kinematics and capsule–disc distance written out
//! again), never falls under 1 mm; in a reduced `trajred compare`, learning during the
//! motion with the constant-velocity prediction needs fewer filter interventions than
//! the plan converged at `t = 0` with the filter only, and reaches at least as many
//! targets; an obstacle that appears on the arm is not bad input.

use nalgebra::{Point2, Vector2};
use trajred::geometry::obstacle::Obstacle;
use trajred::report::output;
use trajred::report::{compare, CompareSettings, Mode};
use trajred::run::{self as episode, Episode, Outcome};

use crate::common;
use common::built_in;

/// Distance from `p` to the segment `a`–`b`, in m.
fn to_segment(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let s = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + s * ab)).norm()
}

/// The smallest arm–ball clearance over the rows of the run's CSV, from the joint
/// angles and the `o{i}_*` columns only (rows where the ball is present), in m.
fn csv_clearance(e: &Episode) -> f64 {
    let s = &e.scenario;
    let text = output::csv::render(e);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (q1, q2) = (col("q1"), col("q2"));
    let [l1, l2] = [s.robot.links[0].length, s.robot.links[1].length];
    let [r1, r2] = [s.robot.links[0].radius, s.robot.links[1].radius];
    let base = s.robot.base;
    let mut least = f64::INFINITY;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (a, b) = (v[q1], v[q2]);
        let elbow = base + l1 * Vector2::new(a.cos(), a.sin());
        let tip = elbow + l2 * Vector2::new((a + b).cos(), (a + b).sin());
        for (k, o) in s.obstacles.iter().enumerate() {
            let Obstacle::Ball { radius, .. } = o else {
                panic!("{}: obstacle {k} is not a ball", s.name);
            };
            if v[col(&format!("o{k}_present"))] == 0.0 {
                continue;
            }
            let c = Point2::new(v[col(&format!("o{k}_x"))], v[col(&format!("o{k}_y"))]);
            let d = (to_segment(c, base, elbow) - r1).min(to_segment(c, elbow, tip) - r2) - radius;
            least = least.min(d);
        }
    }
    least
}

#[test]
fn the_moving_built_ins_reach_without_contact_and_keep_a_millimetre() {
    for name in ["cross", "appear", "orbit"] {
        let s = built_in(name);
        assert!(s.has_moving_obstacles(), "{name}");
        let e = episode::run(&s).unwrap();
        assert_eq!(e.outcome, Outcome::Reached, "{name}");
        assert_eq!(e.contact_steps, 0, "{name}");
        assert_eq!(e.max_penetration, 0.0, "{name}");
        let d = csv_clearance(&e);
        assert!(d >= 1e-3, "{name}: clearance {d} m from the CSV");
        // The run's own clearance column agrees with the recomputation (to round-off).
        assert!(
            (e.min_clearance - d).abs() < 1e-9,
            "{name}: {} vs {d}",
            e.min_clearance
        );
    }
}

#[test]
fn the_csv_has_obstacle_columns_that_follow_the_motion() {
    let e = episode::run(&built_in("cross")).unwrap();
    let text = output::csv::render(&e);
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(",o0_x,o0_y,o0_present"), "{header}");
    // The ball moves at −0.4 m/s along y (assets/cross.toml): 0.6 s later, 0.24 m lower.
    let y = |line: &str| -> f64 {
        let v: Vec<&str> = line.split(',').collect();
        v[v.len() - 2].parse().unwrap()
    };
    let rows: Vec<&str> = text.lines().skip(1).collect();
    let drop = y(rows[0]) - y(rows[600]);
    assert!((drop - 0.24).abs() < 1e-12, "{drop}");
}

/// A reduced comparison: three speeds crossing at 0.3 s.
fn reduced() -> Vec<compare::CompareRun> {
    let settings = CompareSettings {
        speeds: vec![0.1, 0.4, 1.0],
        times: vec![0.3],
        ..CompareSettings::default()
    };
    let (scenarios, _) = compare::scenarios(&settings);
    assert_eq!(scenarios.len(), 3);
    let mut runs = Vec::new();
    for (v, t, s) in &scenarios {
        for mode in [
            Mode::Plan,
            Mode::Online(trajred::geometry::motion::Prediction::ConstantVelocity),
        ] {
            let mut m = s.clone();
            mode.apply(&mut m);
            let e = episode::run(&m).unwrap();
            assert_eq!(e.contact_steps, 0, "{} {}", s.name, mode.name());
            let d = csv_clearance(&e);
            assert!(d >= 1e-3, "{} {}: clearance {d} m", s.name, mode.name());
            runs.push(compare::run_one(*v, *t, s, mode).unwrap());
        }
    }
    runs
}

#[test]
fn online_constant_velocity_needs_fewer_interventions_than_the_plan_alone() {
    let runs = reduced();
    let plan = compare::summarise(&runs, Mode::Plan);
    let online = compare::summarise(
        &runs,
        Mode::Online(trajred::geometry::motion::Prediction::ConstantVelocity),
    );
    assert_eq!(plan.contacts + online.contacts, 0);
    assert!(
        online.filter_share < plan.filter_share,
        "interventions: online {} vs plan {}",
        online.filter_share,
        plan.filter_share
    );
    assert!(
        online.reached >= plan.reached,
        "{} vs {}",
        online.reached,
        plan.reached
    );
}

#[test]
fn an_obstacle_that_appears_on_the_arm_is_the_hazard_not_bad_input() {
    // The straight-line plan of `free` has its tip here at t = 0.3 s; a ball appears
    // there then: nothing can keep it off, and the run says what happened.
    let free = built_in("free");
    let plan = episode::prepare(&free).unwrap();
    let tip = plan.controller.planner().state(300).0;
    let text = format!(
        "name = \"drop\"\n[target]\noffset_m = [0.25, 0.0]\n[[obstacles]]\nshape = \"ball\"\n\
         center_m = [{}, {}]\nradius_m = 0.02\nappear_s = 0.3\n",
        tip.x, tip.y
    );
    let s = common::parse("drop.toml", &text);
    let e = episode::run(&s).unwrap();
    assert!(
        e.contact_steps > 0,
        "a ball appearing on the arm is a contact"
    );
    assert!(e.max_penetration > 0.0);
    // Before it appears there is nothing to touch.
    assert!(e.rows[..300].iter().all(|r| !r.contact));
}

#[test]
fn an_arm_at_rest_is_protected_from_an_obstacle_approaching_it() {
    use trajred::control::safety::{ObstacleKinematics, SafetyFilter, SafetySettings};
    use trajred::geometry::clearance::ArmClearance;
    let s = built_in("free");
    let robot = s.robot;
    let q = s.start_q;
    let (elbow, tip) = (robot.elbow(&q), robot.tip(&q));
    let u = (tip - elbow).normalize();
    // A 2 cm ball 10 mm beyond the tip along link 2, closing at 0.5 m/s.
    let radius = 0.02;
    let center = tip + u * (robot.links[1].radius + radius + 0.010);
    let clearance = ArmClearance::new(&robot, &[Obstacle::Ball { center, radius }]).unwrap();
    assert!((clearance.min_distance(&q) - 0.010).abs() < 1e-9);
    let settings = SafetySettings::default();
    let mut filter = SafetyFilter::new(settings, 2, s.dt).with_moving_obstacles(1);
    let at_rest = Vector2::zeros();
    let nu_cmd = Vector2::zeros();
    // Standing still, 10 mm is beyond the 8 mm activation distance: nothing to do.
    let (nu, report) = filter.filter(&clearance, &q, &at_rest, &nu_cmd);
    assert!(!report.active && nu == nu_cmd);
    // Approaching at 2 m/s: the relative closing speed activates the pair (with the
    // default double pole at 300 1/s, h = 8 mm ≤ 6 mm + 2/300 m, (B5) with (B6)), and
    // (B1) asks for −ḧ ≥ k₁·2 − k₀·0.008 = 1200 − 720 = 480 m/s² away: the command
    // moves the tip back from the ball.
    filter.set_motion(
        0,
        ObstacleKinematics {
            velocity: -2.0 * u,
            ..ObstacleKinematics::default()
        },
    );
    let (nu, report) = filter.filter(&clearance, &q, &at_rest, &nu_cmd);
    assert!(
        report.active,
        "an approaching obstacle must activate the barrier"
    );
    assert!(
        nu.dot(&u) < -10.0,
        "the tip must be pushed away: ν = {nu:?}"
    );
}
