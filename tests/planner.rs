//! The null-space learning planner: descent, targets kept, convergence.

use trajred::plan::cost::Objective;
use trajred::run::build_controller;

use crate::common;
use common::built_in;

#[test]
fn every_iterate_keeps_the_targets_and_the_cost_never_rises() {
    for name in ["fig1b", "fig1c", "fig1d", "fig1e"] {
        let s = built_in(name);
        let (controller, _, goal) = build_controller(&s).unwrap();
        // Eq. (25)'s descent property is the clear objective's (the default is effort).
        let mut planner = controller
            .planner()
            .clone()
            .with_objective(Objective::Clear);
        let n = s.samples;
        let mut last = f64::INFINITY;
        let mut first = None;
        for k in 0..400 {
            planner.iterate();
            let c = planner.cost_value();
            first.get_or_insert(c);
            // Gradient descent with α below eq. (25)'s bound never increases the cost
            // (up to round-off).
            assert!(
                c <= last * (1.0 + 1e-12) + 1e-18,
                "{name}: iteration {k}: {c} > {last}"
            );
            last = c;
            let (x, v) = planner.state(n);
            assert!(
                (x - goal).norm() < 1e-9 && v.norm() < 1e-9,
                "{name}: target moved at {k}"
            );
        }
        let first = first.unwrap();
        assert!(
            first > 0.0,
            "{name}: the straight line should cost something"
        );
        assert!(
            last < 1e-6 * first,
            "{name}: cost {last} from {first} after 400 iterations"
        );
        assert!(planner.is_converged(1e-7), "{name}: not converged");
    }
}

#[test]
fn the_step_size_follows_the_bound_of_eq_25() {
    let s = built_in("fig1c");
    let (controller, _, _) = build_controller(&s).unwrap();
    let p = controller.planner();
    let l = p.null_space_gain_sq() * p.curvature_bound();
    assert!((p.step_size() * l - s.step_scale).abs() < 1e-12);
    assert!(p.step_size() * l < 2.0);
    // σ̄²(PGΞ) from power iteration against the dense oracle, at a small horizon.
    let small = common::parse(
        "small.toml",
        "duration_s = 0.04\ndt_s = 0.001\n[target]\noffset_m = [0.01, 0.0]\n",
    );
    let (controller, _, _) = build_controller(&small).unwrap();
    let model = *controller.planner().model();
    let task = small.task_to(&small.target).unwrap();
    let g = trajred::model::dense::lifted_g(&model);
    let phi_g = trajred::model::dense::selection(&model, &task) * &g;
    let xi = trajred::model::dense::null_projector(&phi_g);
    let mut pos = nalgebra::DMatrix::zeros(2 * model.samples(), 4 * model.samples());
    for j in 0..model.samples() {
        pos[(2 * j, 4 * j)] = 1.0;
        pos[(2 * j + 1, 4 * j + 1)] = 1.0;
    }
    let sigma = (pos * g * xi).singular_values().max();
    let est = controller.planner().null_space_gain_sq();
    assert!(
        est >= sigma * sigma && est <= 1.02 * sigma * sigma,
        "{est} vs {}",
        sigma * sigma
    );
}

#[test]
fn a_moved_start_keeps_the_learned_null_space_input_and_meets_the_target() {
    let s = built_in("fig1c");
    let (controller, _, goal) = build_controller(&s).unwrap();
    let task = s.task_to(&goal).unwrap();
    let mut fixed = controller
        .planner()
        .clone()
        .with_objective(Objective::Clear);
    for _ in 0..100 {
        fixed.iterate();
    }
    // Without `with_restart` the start cannot move.
    let before = fixed.plan().to_vec();
    assert!(!fixed.restart_from([0.3, 2.4, 0.0, 0.0]));
    assert_eq!(fixed.plan(), &before[..]);

    let mut moved = fixed.clone().with_restart(&task);
    let (x0, _) = fixed.state(0);
    let z0 = [x0.x + 0.01, x0.y - 0.02, 0.1, 0.05];
    assert!(moved.restart_from(z0));
    // ν_N is untouched (eq. 23 does not involve z(0)); the plan starts at the new state
    // and still ends at the goal, at rest.
    assert_eq!(moved.null_space_input(), fixed.null_space_input());
    let (x, v) = moved.state(0);
    assert_eq!([x.x, x.y, v.x, v.y], z0);
    let (x, v) = moved.state(s.samples);
    assert!((x - goal).norm() < 1e-9 && v.norm() < 1e-9, "{x} {v}");
    // ν_R* from the affine map equals ν_R* solved afresh from the new start (eq. 21).
    let fresh = trajred::plan::planner::Planner::new(
        *fixed.model(),
        &task,
        fixed.cost().clone(),
        z0,
        s.step_scale,
    )
    .unwrap();
    let scale = fresh
        .tracking_input()
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    for (a, b) in moved.tracking_input().iter().zip(fresh.tracking_input()) {
        assert!((a - b).abs() <= 1e-9 * scale, "{a} vs {b}");
    }
    // Learning goes on from the moved plan.
    let c0 = {
        moved.iterate();
        moved.cost_value()
    };
    for _ in 0..50 {
        moved.iterate();
    }
    assert!(moved.cost_value() <= c0 * (1.0 + 1e-12) + 1e-18);
}
