//! Criterion benches of the hot paths, on the `fig1c` geometry (one ball, whole-arm
//! clearance, N = 600, h = 1 ms): one learning iteration of the clear objective
//! (structured, and the dense implementation of the same algorithm for comparison), a
//! converged least-effort plan (set-up included), one controller step (`r = 1`, clear
//! objective), one n-link controller step (n = 3 and 6), one engine step, and whole
//! closed-loop episodes.
//!
//! `cargo bench --bench hot_paths` (or `-- iteration` for one group). `trajred bench`
//! gives the side-by-side table over N; these are the per-path numbers criterion can
//! track from one change to the next.
//!
//! History (criterion's median estimate on the 2-core development machine; load
//! average about 4 from other builds and runs at the time):
//!
//! | change | least-norm iteration | after 600 iterations | dense iteration | controller step | engine step | fig1c episode, paper / default |
//! |---|---|---|---|---|---|---|
//! | first benches: trig-free cull, four-pass iteration, power iteration stopped early | 26.9 µs | 14.5 µs | 5.00 ms | 11.2 µs (converged plan) | 3.9 µs | 12.3 / 13.6 ms |
//! | link 0 culled by one comparison; controller step timed half-way through the motion | 31.4 µs | 15.5 µs | 4.38 ms | 13.6 µs | 3.2 µs | 11.9 / 14.6 ms |
//!
//! Before those changes (timed with `Instant` around each call, not with criterion):
//! median of the first 20 iterations from the least-norm plan 116 µs, of the first
//! 3000 iterations 69 µs; fig1c episode 48 / 66 ms.

// `criterion_group!` defines a public function that cannot carry a doc comment.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use nalgebra::Vector2;
use std::hint::black_box;
use trajred::model::chain::JointVector;
use trajred::plan::DensePlanner;
use trajred::report::bench::chain_scenes;
use trajred::report::planner_for;
use trajred::run as episode;
use trajred::run::chain_controller;
use trajred::scenario::presets::{built_in, clear_objective, paper_schedule};
use trajred::sim::engine::Engine;

fn iteration(c: &mut Criterion) {
    // The clear objective's iteration (eq. 24), as the dense oracle implements it.
    let s = clear_objective(&paper_schedule(&built_in("fig1c").unwrap()));
    let (start, task) = planner_for(&s).unwrap();
    let mut converged = start.clone();
    for _ in 0..s.samples {
        converged.iterate();
    }
    let mut g = c.benchmark_group("iteration");
    // The least-norm plan runs through the ball: the most samples within the margin.
    g.bench_function("least_norm_plan", |b| {
        b.iter_batched_ref(|| start.clone(), |p| p.iterate(), BatchSize::SmallInput)
    });
    // After an episode's worth of iterations (one per sample): the plan grazes the
    // margin around the ball.
    g.bench_function("after_600_iterations", |b| {
        b.iter_batched_ref(|| converged.clone(), |p| p.iterate(), BatchSize::SmallInput)
    });
    let mut dense = DensePlanner::new(&start, &task);
    g.bench_function("dense_least_norm_plan", |b| {
        b.iter(|| {
            dense.set_null_space_input(start.null_space_input());
            dense.iterate();
        })
    });
    g.finish();
}

fn controller_step(c: &mut Criterion) {
    let s = clear_objective(&paper_schedule(&built_in("fig1c").unwrap()));
    let (mut controller, _, _) = episode::build_controller(&s).unwrap();
    let (q, qd) = (s.start_q, Vector2::new(0.1, -0.1));
    // Half-way through the motion: 300 steps (one learning iteration each) taken.
    for j in 0..300 {
        controller.step(j, &q, &qd);
    }
    // One learning iteration (r = 1), then feedback and OSC, from that state each time.
    c.bench_function("controller_step", |b| {
        b.iter_batched_ref(
            || controller.clone(),
            |c| c.step(black_box(300), &q, &qd),
            BatchSize::SmallInput,
        )
    });
}

fn chain_controller_step(c: &mut Criterion) {
    // The n-link controller step (issue 19) at n = 3 (`elbow`) and n = 6 (the bench's
    // six-link scene), clearance joint task near a ball, from the start state at rest
    // half-way through the plan.
    let mut g = c.benchmark_group("chain_controller_step");
    for s in chain_scenes().unwrap() {
        let controller = chain_controller(&s).unwrap();
        let (q, qd) = (s.arm.start_q, JointVector::zeros());
        let j = s.samples / 2;
        g.bench_function(format!("n{}", s.arm.chain.n()), |b| {
            b.iter(|| controller.step(black_box(j), &q, &qd))
        });
    }
    g.finish();
}

fn effort(c: &mut Criterion) {
    // The least-effort objective (the default): set-up plus iterations until the KKT
    // test passes, from the scenario to a converged plan.
    let s = built_in("fig1c").unwrap();
    let mut g = c.benchmark_group("effort");
    g.bench_function("fig1c_converged_plan", |b| {
        b.iter(|| {
            let (mut p, _) = planner_for(&s).unwrap();
            p.converge(5000, 1e-7)
        })
    });
    g.finish();
}

fn engine_step(c: &mut Criterion) {
    let s = built_in("fig1c").unwrap();
    let mut engine = Engine::new(&s.robot, &s.obstacles, s.start_q, s.dt, s.gravity).unwrap();
    let mut k = 0u64;
    // A joint-space PD law keeps the arm swinging gently about its start.
    c.bench_function("engine_step", |b| {
        b.iter(|| {
            k += 1;
            let (q, qd) = (engine.q(), engine.qd());
            let target = s.start_q + Vector2::repeat(0.05 * (k as f64 * 2e-3).sin());
            engine.step(&(50.0 * (target - q) - 10.0 * qd));
        })
    });
}

fn closed_loop(c: &mut Criterion) {
    let default = built_in("fig1c").unwrap();
    let paper = paper_schedule(&default);
    let mut g = c.benchmark_group("episode");
    g.sample_size(10);
    g.bench_function("fig1c_paper_schedule", |b| {
        b.iter(|| episode::run(&paper).unwrap())
    });
    g.bench_function("fig1c_default", |b| {
        b.iter(|| episode::run(&default).unwrap())
    });
    g.finish();
}

criterion_group!(
    hot_paths,
    iteration,
    effort,
    controller_step,
    chain_controller_step,
    engine_step,
    closed_loop
);
criterion_main!(hot_paths);
