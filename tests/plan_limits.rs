//! Limits inside the plan (issues 17 and 23): the regime bounds (singularity margin,
//! joint speed) and the scenario's torque, joint and speed limits as constraints of the
//! effort objective. Their gradients agree with finite differences; a limited plan of
//! `fig1c` is a KKT point within its limits that executes without saturating.

use nalgebra::{Point2, Vector2};
use trajred::plan::regime::{Bound, Regime, RegimeSettings, LIMIT_MARGIN, SEARCH_MARGIN};
use trajred::run::build_controller;
use trajred::scenario::Scenario;

use crate::common;

/// The built-in `fig1c` with `[[robot.links]]` lines `links` (one string per link).
fn fig1c_with(links: [&str; 2]) -> Scenario {
    let mut text = common::built_in_text("fig1c").to_string();
    for l in links {
        text.push_str(&format!("\n[[robot.links]]\n{l}\n"));
    }
    common::parse("fig1c.toml", &text)
}

/// Every bound's value at `(x, v, ν)` and its gradients against central differences
/// in the tip position (through the inverse kinematics), velocity and input.
#[test]
fn every_bound_gradient_matches_finite_differences() {
    let s = fig1c_with([
        "torque_limit_nm = 2.0\njoint_limits_rad = [-1.0, 2.0]\nvelocity_limit_radps = 3.0",
        "torque_limit_nm = 0.1\njoint_limits_rad = [0.2, 2.8]",
    ]);
    let (controller, _, _) = build_controller(&s).expect("controller");
    let cost = controller.planner().cost();
    let regime = cost.regime().expect("regime on").clone();
    let kinds: Vec<Bound> = regime.bounds().iter().map(|b| b.0).collect();
    assert_eq!(kinds.len(), 7, "{kinds:?}");
    let mut rng = common::Rng::new(17);
    let start = controller.planner().state(0).0;
    let mut checked = vec![0usize; kinds.len()];
    for _ in 0..40 {
        let x = start + Vector2::new(rng.uniform(-0.05, 0.3), rng.uniform(-0.2, 0.2));
        let v = Vector2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
        let nu = Vector2::new(rng.uniform(-40.0, 40.0), rng.uniform(-40.0, 40.0));
        for (b, n) in checked.iter_mut().enumerate() {
            *n += check_bound(cost, b, (x, v, nu));
        }
    }
    // Every bound had most of its six partial derivatives checked.
    assert!(checked.iter().all(|&n| n >= 100), "{kinds:?}: {checked:?}");
}

fn check_bound(
    cost: &trajred::plan::cost::ObstacleCost,
    b: usize,
    (x, v, nu): (Point2<f64>, Vector2<f64>, Vector2<f64>),
) -> usize {
    let value = |x: Point2<f64>, v: Vector2<f64>, nu: Vector2<f64>| {
        cost.regime_gradient((&x, &v, Some(nu)), b).map(|t| t.0)
    };
    let Some((c, gx, gv, gnu)) = cost.regime_gradient((&x, &v, Some(nu)), b) else {
        return 0;
    };
    let mut checks = Vec::new();
    for k in 0..2 {
        let mut e = Vector2::zeros();
        for (step, analytic, which) in
            [(1e-6, gx[k], "x"), (1e-5, gv[k], "v"), (1e-3, gnu[k], "nu")]
        {
            e[k] = step;
            let (p, m) = match which {
                "x" => (value(x + e, v, nu), value(x - e, v, nu)),
                "v" => (value(x, v + e, nu), value(x, v - e, nu)),
                _ => (value(x, v, nu + e), value(x, v, nu - e)),
            };
            let (Some(p), Some(m)) = (p, m) else {
                continue;
            };
            // A kink (|q̇| or |Γ| through zero, the nearer joint stop changing) makes
            // the difference meaningless: skip samples where the two sides disagree
            // with the centre's one-sided slopes.
            let fd = (p - m) / (2.0 * step);
            let (fp, fm) = ((p - c) / step, (c - m) / step);
            if (fp - fm).abs() > 1e-3 * (fp.abs() + fm.abs()) + 1e-9 {
                continue;
            }
            checks.push((which, k, analytic, fd));
        }
    }
    let n = checks.len();
    for (which, k, analytic, fd) in checks {
        assert!(
            (analytic - fd).abs() <= 1e-5 * analytic.abs().max(fd.abs()) + 1e-10,
            "bound {b}: d/d{which}[{k}] analytic {analytic:e}, finite difference {fd:e}"
        );
    }
    n
}

/// The regime is built from the scenario's limits: the tighter of 20 rad/s and 99.75 %
/// of a speed limit, the joint stops with 0.01 rad inside, 99.75 % of a torque limit;
/// with the least-duration search's margin, 99.9 % of each.
#[test]
fn the_regime_reads_the_limits_with_their_margins() {
    let settings = RegimeSettings {
        speed_limits: [Some(3.0), Some(100.0)],
        torque_limits: [Some(2.0), None],
        joint_limits: [None, Some([0.2, 2.8])],
        ..RegimeSettings::default()
    };
    assert_eq!(LIMIT_MARGIN, 0.0025);
    assert_eq!(settings.speed_bound(0), 0.9975 * 3.0);
    let search = RegimeSettings {
        limit_margin: SEARCH_MARGIN,
        ..settings
    };
    assert_eq!(search.speed_bound(0), 0.999 * 3.0);
    assert_eq!(settings.speed_bound(1), 20.0);
    let robot = trajred::model::arm::Robot::default();
    let q0 = Vector2::new(0.785, 1.57);
    let r = Regime::new(
        &settings,
        &robot,
        &q0,
        &[Vector2::new(0.5, 1.2)],
        &Vector2::zeros(),
    );
    let bounds: Vec<Bound> = r.bounds().iter().map(|b| b.0).collect();
    assert!(bounds.contains(&Bound::Singularity {
        min: 0.1,
        sign: 1.0
    }));
    assert!(bounds.contains(&Bound::JointSpeed {
        joint: 0,
        max: 0.9975 * 3.0
    }));
    assert!(bounds.contains(&Bound::JointSpeed {
        joint: 1,
        max: 20.0
    }));
    assert!(bounds.iter().any(|b| matches!(b,
        Bound::JointAngle { joint: 1, lo, hi } if (lo - 0.21).abs() < 1e-12 && (hi - 2.79).abs() < 1e-12)));
    assert!(bounds.contains(&Bound::Torque {
        joint: 0,
        max: 0.9975 * 2.0
    }));
}

/// The unlimited plan's peak torque of joint 1 of `fig1c` (N·m): 4.308
/// (`plan_peak_torque` of its converged effort plan).
const FIG1C_PEAK_JOINT1: f64 = 4.308;

/// `fig1c` with joint 1's torque limit at 50 % of its unlimited plan's peak: the plan
/// converges to a KKT point within the limit (multipliers ≥ 0, positive only on
/// active torque constraints), and it executes without saturating or touching.
#[test]
fn a_limited_fig1c_plan_is_a_kkt_point_within_its_limit_and_executes() {
    let limit = 0.5 * FIG1C_PEAK_JOINT1;
    let s = fig1c_with([&format!("torque_limit_nm = {limit}"), ""]);
    let (controller, _, _) = build_controller(&s).expect("controller");
    let mut p = controller.planner().clone();
    p.converge(5000, s.controller.convergence);
    assert!(
        p.is_converged(0.0) && !p.budget_exhausted(),
        "{:?}",
        p.kkt()
    );
    let kkt = p.kkt().expect("effort");
    assert!(kkt.violation <= 5e-6 && kkt.stationarity <= 1e-3, "{kkt:?}");
    let peak = trajred::run::plan_peak_torque(&p, &s.estimate(), s.gravity);
    assert!(peak[0] <= limit, "plan peak {peak:?} above {limit}");
    assert!(peak[0] >= 0.98 * limit, "the limit is active: {peak:?}");
    let regime = p.cost().regime().expect("regime").clone();
    let k = regime.per_sample();
    let n = k * (p.model().samples() + 1);
    let (mut lambda, mut c) = (vec![0.0; n], vec![0.0; n]);
    assert!(p.regime_multipliers(&mut lambda, &mut c));
    let mut active = 0;
    for (entry, (&l, &c)) in lambda.iter().zip(&c).enumerate() {
        assert!(l >= 0.0, "entry {entry}: multiplier {l}");
        if l > 0.0 {
            let bound = regime.bounds()[entry % k].0;
            assert!(
                matches!(bound, Bound::Torque { joint: 0, .. }),
                "{bound:?} carries {l}"
            );
            // Active: within 0.05 % of the limit (5 µm scaled).
            assert!(
                c.abs() <= 5e-6,
                "entry {entry}: multiplier {l} at c = {c} m"
            );
            active += 1;
        }
    }
    assert!(active > 0, "no torque constraint active");
    let e = trajred::run::run(&s).expect("run");
    assert_eq!(e.outcome, trajred::run::Outcome::Reached);
    assert_eq!(e.contact_steps, 0);
    let steps = trajred::run::limit_steps(&s, &e.rows);
    assert_eq!(steps[0].saturated, 0, "{steps:?}");
}

/// With both joints limited to 50 % of the unlimited plan's peaks (4.308 and 0.1276
/// N·m) the effort plan stays 15 % above joint 1's limit along the whole horizon (the
/// augmented Lagrangian spreads the violation over every sample: infeasible, not
/// stuck), and its fallback, the clear plan, needs 4.18 N·m: the run is blocked before
/// moving with reason `torque limit` on joint 1.
#[test]
fn fig1c_limited_to_half_of_both_peaks_is_blocked_by_its_torque_limit() {
    let s = fig1c_with(["torque_limit_nm = 2.154", "torque_limit_nm = 0.0638"]);
    let e = trajred::run::run(&s).expect("run");
    assert_eq!(e.outcome, trajred::run::Outcome::Blocked);
    let b = e.blocked.expect("blocked");
    assert_eq!(b.reason.name(), "torque limit");
    assert_eq!(b.reason.joint(), Some(0));
    assert_eq!(e.contact_steps, 0);
    assert!(trajred::run::limit_steps(&s, &e.rows)
        .iter()
        .all(|l| l.saturated == 0));
}

/// A scene kept as a file (the generator may change).
fn kept(name: &str) -> Scenario {
    let path = format!("{}/tests/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("scene file");
    Scenario::from_toml(name, &text).expect("parses")
}

/// The scenes of issue 23: no contact, and each reaches (or stops or is blocked, with
/// its reason). Scene 542 of seed 101 (its effort plan turned the elbow at 35 rad/s)
/// now keeps the regime and reaches; scene 907 of seed 303 (an effort plan ending
/// inside an obstacle after 10,848 iterations) spends its evaluation budget and falls
/// back to the route-seeded clear plan, which reaches.
#[test]
fn the_issue_scenes_reach_without_contact() {
    for name in ["fuzz-101-542.toml", "fuzz-303-907.toml"] {
        let e = trajred::run::run(&kept(name)).expect("run");
        assert_eq!(e.contact_steps, 0, "{name}");
        match e.outcome {
            trajred::run::Outcome::Reached => {}
            trajred::run::Outcome::Blocked => assert!(e.blocked.is_some(), "{name}"),
            trajred::run::Outcome::Stopped => assert!(e.stopped.is_some(), "{name}"),
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// The default built-ins (no limit keys) still reach without contact with the regime
/// bounds on (fig1f is blocked: its target is in the obstacle).
#[test]
fn the_default_built_ins_still_reach() {
    for s in common::built_ins() {
        let e = trajred::run::run(&s).expect("run");
        assert_eq!(e.contact_steps, 0, "{}", s.name);
        let want = if s.name == "fig1f" {
            "blocked"
        } else {
            "reached"
        };
        assert_eq!(e.outcome.name(), want, "{}", s.name);
    }
}
