//! The effort objective: converged plans are KKT points of
//! `min h·Σ|ν|²  s.t.  c(j, i) = d_i(x(j)) − δ ≥ 0`, they cost what IPOPT's least
//! effort costs, and an independent dense solver at a small horizon agrees.

use nalgebra::{DMatrix, DVector, Point2};
use trajred::model::dense;
use trajred::model::redundancy::Decomposition;
use trajred::plan::cost::{Objective, ObstacleCost};
use trajred::plan::planner::Planner;
use trajred::report::fuzz;
use trajred::report::REFERENCE_EFFORT;
use trajred::run::build_controller;
use trajred::scenario::presets::{clear_objective, fig1c};
use trajred::scenario::Scenario;

use crate::common;

/// Stationarity tolerance of the test: `‖2hν_N − ΞGᵀPᵀΣλ∇c‖₂ ≤ 2e-3 · 2h‖ν‖₂` (the
/// planner stops at 1e-3).
const STATIONARITY: f64 = 2e-3;

/// Complementarity: `Σ λ|c| ≤ 1e-4 · effort` (the planner's own tolerance).
const COMPLEMENTARITY: f64 = 1e-4;

/// Feasibility: every planned sample clears every obstacle by the margin less 0.01 mm.
const FEASIBILITY: f64 = 1e-5;

fn converged(s: &Scenario) -> (Planner, trajred::model::task::Task) {
    let (controller, _, goal) = build_controller(s).unwrap();
    let task = s.task_to(&goal).unwrap();
    let mut p = controller
        .planner()
        .clone()
        .with_objective(Objective::Effort);
    p.converge(5000, s.controller.convergence);
    assert!(p.is_converged(0.0), "{}: not converged", s.name);
    (p, task)
}

/// The planned tip position of sample `j` (1..=N).
fn tip(p: &Planner, j: usize) -> Point2<f64> {
    p.state(j).0
}

/// `ΞGᵀPᵀ Σ λ ∇ₓc` from the multipliers and the constraint gradients, recomputed
/// here from the geometry (not the planner's own gradient), and `Σ λ|c|`.
fn lagrangian_terms(
    p: &Planner,
    task: &trajred::model::task::Task,
    lambda: &[f64],
) -> (Vec<f64>, f64) {
    let n = p.model().samples();
    let mut gz = vec![0.0; p.model().output_len()];
    let mut complementarity = 0.0;
    let cost: &ObstacleCost = p.cost();
    for j in 1..=n {
        for link in 0..2 {
            let l = lambda[2 * (j - 1) + link];
            if l == 0.0 {
                continue;
            }
            let (c, g) = cost
                .constraint_gradient(&tip(p, j), link, 1.0)
                .expect("a positive multiplier on a pair out of range");
            gz[4 * (j - 1)] += l * g.x;
            gz[4 * (j - 1) + 1] += l * g.y;
            complementarity += l * c.abs();
        }
    }
    let mut out = vec![0.0; p.model().input_len()];
    Decomposition::new(*p.model(), task)
        .unwrap()
        .projected_adjoint(&gz, &mut out);
    (out, complementarity)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The first-order residuals of a converged plan, recomputed here: stationarity
/// `‖2hν_N − ΞGᵀPᵀΣλ∇c‖₂ / 2h‖ν‖₂`, the same without the multipliers, complementarity
/// `Σλ|c| / E`, and the smallest clearance of any planned sample. Asserts `λ ≥ 0`.
fn residuals(p: &Planner, task: &trajred::model::task::Task, name: &str) -> [f64; 4] {
    let h = p.model().sample_time();
    let n = p.model().samples();
    let mut lambda = vec![0.0; 2 * n];
    assert!(p.multipliers(&mut lambda));
    assert!(
        lambda.iter().all(|l| *l >= 0.0),
        "{name}: negative multiplier"
    );
    // Stationarity: 2hν_N = ΞGᵀPᵀΣλ∇c (∇c of the clearance, so the sign is +).
    let (pulled, complementarity) = lagrangian_terms(p, task, &lambda);
    let residual: Vec<f64> = p
        .null_space_input()
        .iter()
        .zip(&pulled)
        .map(|(nn, a)| 2.0 * h * nn - a)
        .collect();
    let scale = 2.0
        * h
        * norm(
            &(0..n)
                .flat_map(|j| p.input(j).data.0[0])
                .collect::<Vec<_>>(),
        );
    let clearance = p.cost().clearance();
    let closest = (0..=n)
        .map(|j| clearance.min_distance(&p.cost().planned_q(j)))
        .fold(f64::INFINITY, f64::min);
    [
        norm(&residual) / scale,
        2.0 * h * norm(p.null_space_input()) / scale,
        complementarity / p.effort(),
        closest,
    ]
}

#[test]
fn converged_effort_plans_meet_the_kkt_conditions() {
    for (name, reference) in REFERENCE_EFFORT {
        let s = common::built_in(name);
        let (p, task) = converged(&s);
        let n = s.samples;
        // Some constraint is active (the obstacle shapes the plan).
        let mut lambda = vec![0.0; 2 * n];
        assert!(p.multipliers(&mut lambda));
        let active = lambda.iter().filter(|l| **l > 0.0).count();
        assert!(active > 0, "{name}: no active constraint");
        let [stationarity, objective_only, complementarity, closest] = residuals(&p, &task, name);
        assert!(
            stationarity <= STATIONARITY,
            "{name}: stationarity {stationarity:e}"
        );
        // Without the multipliers the residual is large: the test can fail.
        assert!(
            objective_only > 100.0 * STATIONARITY,
            "{name}: {objective_only}"
        );
        // Complementarity and feasibility.
        assert!(
            complementarity <= COMPLEMENTARITY,
            "{name}: Σλ|c| / E = {complementarity:e}"
        );
        assert!(closest >= s.margin - FEASIBILITY, "{name}: {closest}");
        // Within 1 % of IPOPT's least effort at the same margin (issue 10).
        let effort = p.effort();
        assert!(
            (effort - reference).abs() <= 0.01 * reference,
            "{name}: effort {effort} against {reference}"
        );
        // The targets hold by construction.
        let (x, v) = p.state(n);
        assert!((x - s.target).norm() < 1e-9 && v.norm() < 1e-9, "{name}");
    }
}

/// Scenes nobody here wrote: the fuzz generator's (seed 11). Every scene whose plan
/// takes the effort objective (not blocked, start arm clear by the margin) but one in
/// thirty converges within 5000 iterations, and every converged plan is a KKT point by
/// the checks above
/// (but for a plan held at the edge of the arm's reach, which these checks do not
/// cover: at most two).
#[test]
fn random_scenes_converge_to_kkt_points() {
    let (mut eligible, mut shaped) = (0, 0);
    let mut iterations = Vec::new();
    let mut unconverged = Vec::new();
    let mut at_reach = Vec::new();
    let mut at_regime = Vec::new();
    for i in 0..120 {
        let scene = fuzz::scene(11, i);
        let s = common::parse("fuzz scene", &scene.text);
        let (controller, blocked, goal) = build_controller(&s).unwrap();
        let mut p = controller.planner().clone();
        if blocked.is_some() || p.objective() != Objective::Effort {
            continue;
        }
        eligible += 1;
        let k = p.converge(5000, s.controller.convergence);
        // A plan stopped by its evaluation budget is not a KKT point: unconverged.
        if !p.is_converged(0.0) || p.budget_exhausted() {
            unconverged.push(i);
            continue;
        }
        iterations.push(k);
        if regime_active(&p) {
            // A plan held by a regime bound (the singularity margin or the joint
            // speed): its stationarity carries those multipliers, which the clearance-only
            // residuals below do not; tests/plan_limits.rs checks such KKT points.
            at_regime.push(i);
            continue;
        }
        if p.cost().reach_violation() > 0.0 {
            // A tip held at the edge of the arm's reach by the reach penalty, whose
            // multiplier `multipliers` does not report: not checked here.
            at_reach.push(i);
            continue;
        }
        let task = s.task_to(&goal).unwrap();
        let name = format!("scene {i}");
        let [stationarity, objective_only, complementarity, closest] = residuals(&p, &task, &name);
        assert!(
            stationarity <= STATIONARITY,
            "{name}: stationarity {stationarity:e}"
        );
        assert!(
            complementarity <= COMPLEMENTARITY,
            "{name}: Σλ|c| / E = {complementarity:e}"
        );
        assert!(closest >= s.margin - FEASIBILITY, "{name}: {closest}");
        if objective_only > 100.0 * STATIONARITY {
            shaped += 1;
        }
    }
    iterations.sort_unstable();
    let at = |q: f64| iterations[((iterations.len() - 1) as f64 * q) as usize];
    println!(
        "{eligible} effort plans of 120 scenes, {} converged ({shaped} shaped by an obstacle); \
         iterations median {}, p90 {}, max {}; not converged: {unconverged:?}; \
         at the reach limit: {at_reach:?}; held by a regime bound: {at_regime:?}",
        iterations.len(),
        at(0.5),
        at(0.9),
        at(1.0)
    );
    assert!(eligible >= 60, "{eligible} effort plans");
    assert!(shaped >= 20, "{shaped} plans shaped by an obstacle");
    // A few plans may still need more than 5000 iterations (nonsmooth whole-arm
    // clearance against polygons' corners); the online loop goes on learning them.
    assert!(
        unconverged.len() * 30 <= eligible,
        "not converged: {unconverged:?}"
    );
    assert!(at_reach.len() <= 2, "at the reach limit: {at_reach:?}");
    // The regime bounds are margins, not the rule: few random plans lean on them.
    assert!(
        at_regime.len() * 20 <= eligible,
        "held by a regime bound: {at_regime:?}"
    );
}

/// Some regime constraint of the plan of `p` carries a multiplier.
fn regime_active(p: &Planner) -> bool {
    let Some(regime) = p.cost().regime() else {
        return false;
    };
    let n = regime.per_sample() * (p.model().samples() + 1);
    let (mut lambda, mut c) = (vec![0.0; n], vec![0.0; n]);
    p.regime_multipliers(&mut lambda, &mut c) && lambda.iter().any(|&l| l > 0.0)
}

/// An independent solver: the exterior penalty `h|ν_N|² + μ/2 Σ min(0, c)²` in dense
/// nalgebra (`G`, `H`, `Ξ`, `(ΦG)†` from `model::dense`), minimised by Gauss–Newton
/// steps `(2hI + μ Σ a aᵀ) Δ = −∇` with `a = ΞGᵀPᵀ∇ₓc` and a backtracking line search,
/// for `μ` = 10⁴ … 10¹² (×10), each from the last. Its optimum tends to the
/// constrained one from below as `μ → ∞` (violation O(1/μ)). Only the clearance
/// geometry (`ObstacleCost::constraint_gradient`) is shared with the planner.
fn dense_penalty_effort(
    p: &Planner,
    task: &trajred::model::task::Task,
    start: &[f64],
) -> (f64, f64) {
    let model = *p.model();
    let (n, h) = (model.samples(), model.sample_time());
    let g = dense::lifted_g(&model);
    let phi = dense::selection(&model, task);
    let phi_g = &phi * &g;
    let xi = dense::null_projector(&phi_g);
    let pinv = dense::phi_g_pinv(&phi_g);
    let (x0, v0) = p.state(0);
    let hz0 = dense::lifted_h(&model) * DVector::from_vec(vec![x0.x, x0.y, v0.x, v0.y]);
    let nu_r = &pinv * (DVector::from_vec(task.reference()) - &phi * &hz0);
    let cost = p.cost();
    // Constraints of every sample and link: values and ν_N-gradients.
    let constraints = |nn: &DVector<f64>| {
        let z = &g * (&nu_r + nn) + &hz0;
        let mut out = Vec::new();
        for j in 0..n {
            let x = Point2::new(z[4 * j], z[4 * j + 1]);
            for link in 0..2 {
                if let Some((c, gx)) = cost.constraint_gradient(&x, link, 0.05) {
                    let mut gz = DVector::zeros(4 * n);
                    gz[4 * j] = gx.x;
                    gz[4 * j + 1] = gx.y;
                    out.push((c, &xi * (g.transpose() * gz)));
                }
            }
        }
        out
    };
    let value = |nn: &DVector<f64>, mu: f64| {
        h * nn.norm_squared()
            + constraints(nn)
                .iter()
                .map(|(c, _)| 0.5 * mu * c.min(0.0).powi(2))
                .sum::<f64>()
    };
    let mut nn = DVector::from_column_slice(start);
    let mut mu = 1e4;
    while mu <= 1e12 {
        for _ in 0..30 {
            let cs = constraints(&nn);
            let mut hess = DMatrix::<f64>::identity(2 * n, 2 * n) * (2.0 * h);
            let mut grad = &nn * (2.0 * h);
            for (c, a) in &cs {
                if *c < 0.0 {
                    hess += mu * a * a.transpose();
                    grad += mu * *c * a;
                }
            }
            let grad = &xi * grad;
            if grad.norm() < 1e-13 {
                break;
            }
            let step = -hess.lu().solve(&grad).unwrap();
            let step = &xi * step;
            let f0 = value(&nn, mu);
            let mut t = 1.0;
            while t > 1e-8 && value(&(&nn + t * &step), mu) > f0 + 1e-4 * t * grad.dot(&step) {
                t *= 0.5;
            }
            nn += t * &step;
            if (t * &step).amax() < 1e-12 {
                break;
            }
        }
        mu *= 10.0;
    }
    let nu = &nu_r + &nn;
    let violation = constraints(&nn)
        .iter()
        .map(|(c, _)| (-c).max(0.0))
        .fold(0.0, f64::max);
    (h * nu.norm_squared(), violation)
}

#[test]
fn the_effort_equals_a_dense_penalty_solve_at_small_n() {
    // fig1c over 0.6 s at N = 60 (h = 10 ms). The dense solver starts from the clear
    // objective's converged plan (as the IPOPT reference started from trajred's path),
    // so both solve in the same homotopy class, below the ball.
    let s = fig1c(60, 0.6).unwrap();
    let (p, task) = converged(&s);
    let (clear_controller, _, _) = build_controller(&clear_objective(&s)).unwrap();
    let mut clear = clear_controller.planner().clone();
    clear.converge(5000, 1e-9);
    let (oracle, violation) = dense_penalty_effort(&p, &task, clear.null_space_input());
    assert!(violation < 1e-7, "dense violation {violation}");
    let effort = p.effort();
    assert!(
        (effort - oracle).abs() <= 1e-3 * oracle,
        "planner {effort} against the dense penalty solve {oracle}"
    );
    // And both beat the first clear plan.
    assert!(effort < clear.effort() && oracle < clear.effort());
}
