//! The null-space learning planner: descent, targets kept, convergence.

use trajred::episode::build_controller;
use trajred::scenario::Scenario;

#[test]
fn every_iterate_keeps_the_targets_and_the_cost_never_rises() {
    for name in ["fig1b", "fig1c", "fig1d", "fig1e"] {
        let s = Scenario::built_in(name).unwrap().unwrap();
        let (controller, _, goal) = build_controller(&s).unwrap();
        let mut planner = controller.planner().clone();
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
    let s = Scenario::built_in("fig1c").unwrap().unwrap();
    let (controller, _, _) = build_controller(&s).unwrap();
    let p = controller.planner();
    let l = p.null_space_gain_sq() * p.curvature_bound();
    assert!((p.step_size() * l - s.step_scale).abs() < 1e-12);
    assert!(p.step_size() * l < 2.0);
    // σ̄²(PGΞ) from power iteration against the dense oracle, at a small horizon.
    let small = Scenario::from_toml(
        "small.toml",
        "duration_s = 0.04\ndt_s = 0.001\n[target]\noffset_m = [0.01, 0.0]\n",
    )
    .unwrap();
    let (controller, _, _) = build_controller(&small).unwrap();
    let model = *controller.planner().model();
    let task = small.task_to(&small.target).unwrap();
    let g = trajred::dense::lifted_g(&model);
    let phi_g = trajred::dense::selection(&model, &task) * &g;
    let xi = trajred::dense::null_projector(&phi_g);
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
