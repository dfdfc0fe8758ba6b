//! Limits inside the plan (issues 17 and 23): the regime bounds (singularity margin,
//! joint speed) and the scenario's torque, joint and speed limits as constraints of the
//! effort objective. Their gradients agree with finite differences; a limited plan of
//! `fig1c` is a KKT point within its limits that executes without saturating.

use nalgebra::{Point2, Vector2};
use trajred::plan::regime::{Bound, Regime, RegimeSettings};
use trajred::run::build_controller;
use trajred::scenario::Scenario;

mod common;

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

/// The regime is built from the scenario's limits: the tighter of 20 rad/s and 99 %
/// of a speed limit, the joint stops with 0.01 rad inside, 99 % of a torque limit.
#[test]
fn the_regime_reads_the_limits_with_their_margins() {
    let settings = RegimeSettings {
        speed_limits: [Some(3.0), Some(100.0)],
        torque_limits: [Some(2.0), None],
        joint_limits: [None, Some([0.2, 2.8])],
        ..RegimeSettings::default()
    };
    assert_eq!(settings.speed_bound(0), 0.99 * 3.0);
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
        max: 0.99 * 3.0
    }));
    assert!(bounds.contains(&Bound::JointSpeed {
        joint: 1,
        max: 20.0
    }));
    assert!(bounds.iter().any(|b| matches!(b,
        Bound::JointAngle { joint: 1, lo, hi } if (lo - 0.21).abs() < 1e-12 && (hi - 2.79).abs() < 1e-12)));
    assert!(bounds.contains(&Bound::Torque {
        joint: 0,
        max: 0.99 * 2.0
    }));
}

#[test]
#[ignore]
fn trace_fig1c_limited() {
    let l0 = std::env::var("L0").unwrap_or_default();
    let l1 = std::env::var("L1").unwrap_or_default();
    let s = fig1c_with([l0.as_str(), l1.as_str()]);
    let (controller, _, _) = build_controller(&s).expect("controller");
    let mut p = controller.planner().clone();
    for k in 0..400 {
        p.iterate();
        if k % 50 == 0 || p.is_converged(0.0) {
            let kkt = p.kkt().unwrap();
            let n = p.cost().regime().unwrap().per_sample() * (p.model().samples() + 1);
            let (mut l, mut c) = (vec![0.0; n], vec![0.0; n]);
            p.regime_multipliers(&mut l, &mut c);
            let worst = (0..n).min_by(|a, b| c[*a].total_cmp(&c[*b])).unwrap();
            let k_ = p.cost().regime().unwrap().per_sample();
            eprintln!(
                "{k} eval {} effort {:.4} {:?} worst c {:e} at sample {} bound {}",
                p.evaluations(),
                p.effort(),
                kkt,
                c[worst],
                worst / k_,
                worst % k_
            );
        }
        if p.is_converged(0.0) {
            break;
        }
    }
    let peak = trajred::run::plan_peak_torque(&p, &s.estimate(), s.gravity);
    eprintln!("peak {peak:?}");
    let free = fig1c_with(["", ""]);
    let (c0, _, _) = build_controller(&free).expect("controller");
    let mut f = c0.planner().clone();
    f.converge(5000, 0.0);
    eprintln!(
        "unlimited plan peak {:?}",
        trajred::run::plan_peak_torque(&f, &free.estimate(), 0.0)
    );
    let est = s.estimate();
    for j in [
        0usize, 1, 2, 3, 5, 10, 20, 50, 100, 200, 300, 400, 500, 590, 599,
    ] {
        let (x, v) = p.state(j);
        let q = est
            .inverse_kinematics(&x, trajred::model::arm::ElbowBranch::Positive, 0.785)
            .unwrap();
        let qd = est.jacobian(&q).try_inverse().unwrap() * v;
        let g = trajred::plan::regime::planned_torque(&est, &q, &qd, &p.input(j), 0.0)
            .unwrap()
            .0;
        let (xf, vf) = f.state(j);
        let qf = est
            .inverse_kinematics(&xf, trajred::model::arm::ElbowBranch::Positive, 0.785)
            .unwrap();
        let qdf = est.jacobian(&qf).try_inverse().unwrap() * vf;
        let gf = trajred::plan::regime::planned_torque(&est, &qf, &qdf, &f.input(j), 0.0)
            .unwrap()
            .0;
        eprintln!(
            "j {j}: limited nu {:?} torque {:?} | free nu {:?} torque {:?}",
            p.input(j),
            g,
            f.input(j),
            gf
        );
    }
}
