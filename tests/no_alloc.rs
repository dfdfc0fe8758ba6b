//! After set-up, a controller step allocates nothing on the heap (nor does the n-link
//! safety filter on joint torques while it acts).
//!
//! A counting global allocator counts every allocation, reallocation and free made by
//! the thread under watch. Each test builds a controller (set-up may allocate), then
//! closes the loop on the analytic arm (semi-implicit Euler on eq. 1; the engine is not
//! part of the claim) and counts what `Controller::step` does over a whole run.
#![allow(unsafe_code)]

use nalgebra::{Point2, Vector2};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use trajred::geometry::clearance::{ArmClearance, ArmPoints};
use trajred::geometry::obstacle::Obstacle;
use trajred::model::arm::{ElbowBranch, Robot};
use trajred::run::build_controller;
use trajred::scenario::presets::paper_schedule;
use trajred::scenario::{Scenario, BUILT_IN};

mod common;
use common::{built_in, Rng};

struct Counting;

thread_local! {
    static WATCHING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    let _ = WATCHING.try_with(|w| {
        if w.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to the system allocator; the bookkeeping
// touches only const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` and returns its result with the heap operations this thread made in it.
fn heap_operations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|c| c.set(0));
    WATCHING.with(|w| w.set(true));
    let r = f();
    WATCHING.with(|w| w.set(false));
    (r, COUNT.with(|c| c.get()))
}

/// Set-up (allowed to allocate), then every control sample of a run on the analytic
/// arm; returns the heap operations of all `step` calls, the iterations they ran and
/// the largest cost they saw.
fn run_steps(scenario: &Scenario) -> (usize, usize, f64) {
    let (mut controller, _, _) = build_controller(scenario).unwrap();
    controller.prepare();
    let before = controller.planner().iterations();
    let robot = scenario.robot;
    let (mut q, mut qd) = (scenario.start_q, Vector2::zeros());
    let mut operations = 0;
    let mut worst_cost: f64 = 0.0;
    for j in 0..=scenario.samples {
        let (cmd, ops) = heap_operations(|| controller.step(j, &q, &qd));
        operations += ops;
        worst_cost = worst_cost.max(controller.planner().cost_value());
        let qdd = robot.forward_dynamics(&q, &qd, &cmd.torque, scenario.gravity);
        qd += scenario.dt * qdd;
        q += scenario.dt * qd;
    }
    let iterations = controller.planner().iterations() - before;
    (operations, iterations, worst_cost)
}

#[test]
fn the_counter_sees_an_allocation() {
    let (v, ops) = heap_operations(|| vec![1.0f64; 16]);
    assert_eq!(v.len(), 16);
    assert!(ops >= 1, "the counting allocator missed a Vec");
    let (_, ops) = heap_operations(|| drop(v));
    assert_eq!(ops, 1, "the counting allocator missed a free");
}

#[test]
fn controller_step_allocates_nothing_after_set_up() {
    for (name, _) in BUILT_IN {
        let default = built_in(name);
        for scenario in [paper_schedule(&default), default] {
            let (ops, iterations, _) = run_steps(&scenario);
            assert_eq!(
                iterations,
                scenario.samples * scenario.controller.iterations_per_sample,
                "{name}: every sample before N runs r iterations"
            );
            assert_eq!(ops, 0, "{name}: {ops} heap operations in controller steps");
        }
    }
}

#[test]
fn controller_step_allocates_nothing_through_obstacles_of_every_shape() {
    // The least-norm path of fig1c runs through its ball; put a cuboid, a capsule and a
    // polygon there instead, so the exact query needs parry's GJK and, while a link
    // overlaps the obstacle, its EPA (whose working memory the clearance keeps).
    let fig1c = paper_schedule(&built_in("fig1c"));
    let Obstacle::Ball { center: c, .. } = fig1c.obstacles[0] else {
        panic!("fig1c has one ball");
    };
    let shapes = [
        Obstacle::Cuboid {
            center: c,
            half_extents: Vector2::new(0.04, 0.03),
            angle: 0.3,
        },
        Obstacle::Capsule {
            a: c + Vector2::new(-0.02, -0.03),
            b: c + Vector2::new(0.02, 0.03),
            radius: 0.02,
        },
        Obstacle::Polygon {
            vertices: [(-0.04, -0.03), (0.04, -0.03), (0.03, 0.04), (-0.03, 0.04)]
                .iter()
                .map(|&(x, y)| Point2::new(c.x + x, c.y + y))
                .collect(),
        },
    ];
    for shape in shapes {
        let mut s = fig1c.clone();
        s.obstacles = vec![shape.clone()];
        let (ops, iterations, worst_cost) = run_steps(&s);
        assert_eq!(iterations, s.samples);
        // A sample inside the obstacle costs more than ½δ²: EPA ran.
        assert!(
            worst_cost > 0.5 * s.margin * s.margin,
            "{}: the plan never overlapped the obstacle",
            shape.kind()
        );
        assert_eq!(ops, 0, "{}: {ops} heap operations", shape.kind());
    }
}

#[test]
fn holding_still_while_a_new_motion_is_planned_allocates_nothing() {
    // What a long hold does between motions (`trajred::run`): each sample moves the
    // new plan's start to the measured state, runs its iterations, and commands the arm
    // to hold still.
    let s = paper_schedule(&built_in("fig1c"));
    let (mut controller, _, goal) = build_controller(&s).unwrap();
    let task = s.task_to(&goal).unwrap();
    let mut planner = controller.planner().clone().with_restart(&task);
    let robot = s.robot;
    // Half-way along, moving: the plan's start moves every sample.
    let mut q = robot
        .inverse_kinematics(
            &controller.planner().state(300).0,
            ElbowBranch::of(&s.start_q),
            s.start_q[0],
        )
        .unwrap();
    let mut qd = Vector2::new(0.3, -0.2);
    let x_hold = robot.tip(&q);
    let first_speed = (robot.jacobian(&q) * qd).norm();
    let mut operations = 0;
    for _ in 0..300 {
        let (cmd, ops) = heap_operations(|| {
            let x = robot.tip(&q);
            let v = robot.jacobian(&q) * qd;
            assert!(planner.restart_from([x.x, x.y, v.x, v.y]));
            for _ in 0..trajred::control::controller::REPLAN_ITERATIONS_PER_SAMPLE {
                planner.iterate();
            }
            controller.hold(&x_hold, &q, &qd)
        });
        operations += ops;
        let qdd = robot.forward_dynamics(&q, &qd, &cmd.torque, s.gravity);
        qd += s.dt * qdd;
        q += s.dt * qd;
    }
    assert_eq!(operations, 0, "{operations} heap operations while holding");
    // The hold brakes the arm: its tip moves at under a tenth of its first speed.
    let speed = |q: &Vector2<f64>, qd: &Vector2<f64>| (robot.jacobian(q) * qd).norm();
    assert!(speed(&q, &qd) < 0.1 * first_speed, "{}", speed(&q, &qd));
}

#[test]
fn overlapping_queries_allocate_nothing_once_built() {
    // Links laid at random through random cuboids, capsules and polygons: the EPA
    // working memory sized when the clearance was built is never outgrown.
    let mut rng = Rng::new(42);
    let robot = Robot::default();
    for round in 0..60 {
        let c = Point2::new(rng.signed(), rng.signed());
        let s = 0.05 + 0.1 * (rng.signed() + 1.0);
        let obstacle = match round % 3 {
            0 => Obstacle::Cuboid {
                center: c,
                half_extents: Vector2::new(s, 0.3 * s + 0.01),
                angle: 3.0 * rng.signed(),
            },
            1 => Obstacle::Capsule {
                a: c,
                b: c + s * Vector2::new(rng.signed(), rng.signed()),
                radius: 0.2 * s,
            },
            _ => Obstacle::Polygon {
                vertices: (0..7)
                    .map(|k| {
                        let a = k as f64 * std::f64::consts::TAU / 7.0;
                        c + s * Vector2::new(a.cos(), a.sin())
                    })
                    .collect(),
            },
        };
        let clearance = ArmClearance::new(&robot, &[obstacle]).unwrap();
        let mut overlaps = 0;
        let ((), ops) = heap_operations(|| {
            for _ in 0..50 {
                let a = c + 0.5 * s * Vector2::new(rng.signed(), rng.signed());
                let d = Vector2::new(rng.signed(), rng.signed());
                let arm = ArmPoints {
                    base: a - d,
                    elbow: a - d,
                    tip: a + d,
                };
                clearance.for_each_pair_within_at(&arm, 1.0, |p| {
                    if p.distance < 0.0 {
                        overlaps += 1;
                    }
                });
            }
        });
        assert!(overlaps > 0, "round {round}: no query overlapped");
        assert_eq!(ops, 0, "round {round}: {ops} heap operations");
    }
}

#[test]
fn controller_step_with_moving_obstacles_allocates_nothing_after_set_up() {
    // Each sample measures the obstacles (the planner's predicted scene, the filter's
    // obstacle velocities) and steps, as a run does.
    for name in ["cross", "appear", "orbit"] {
        let scenario = built_in(name);
        let scene = scenario.moving_scene().expect("a moving scene");
        let mut states = scenario.obstacle_states(0.0);
        let (mut controller, _, _) = build_controller(&scenario).unwrap();
        controller.prepare();
        let robot = scenario.robot;
        let (mut q, mut qd) = (scenario.start_q, Vector2::zeros());
        let mut operations = 0;
        for j in 0..=scenario.samples {
            let t = j as f64 * scenario.dt;
            let (cmd, ops) = heap_operations(|| {
                scene.truth(t, &mut states);
                controller.observe(t, 0.0, &states);
                controller.step(j, &q, &qd)
            });
            operations += ops;
            let qdd = robot.forward_dynamics(&q, &qd, &cmd.torque, scenario.gravity);
            qd += scenario.dt * qdd;
            q += scenario.dt * qd;
        }
        assert_eq!(operations, 0, "{name}: {operations} heap operations");
    }
}

#[test]
fn chain_dynamics_and_operational_space_allocate_nothing() {
    use trajred::model::chain::{Chain, JointVector};
    let r = Robot::default();
    let links = [
        r.links[0], r.links[1], r.links[1], r.links[0], r.links[1], r.links[1],
    ];
    for n in 3..=6 {
        let chain = Chain::new(r.base, &links[..n]).unwrap();
        let q = Chain::joint_vector(&[0.4, 0.7, -0.3, 0.5, 0.2, -0.6][..n]);
        let qd = Chain::joint_vector(&[1.0, -0.5, 0.3, 0.2, -0.1, 0.4][..n]);
        let tau = Chain::joint_vector(&[0.1, -0.2, 0.3, 0.0, 0.1, 0.2][..n]);
        let nu = Vector2::new(0.5, -1.0);
        let (out, ops) = heap_operations(|| {
            let gamma = chain.operational_space_torque(&q, &qd, &nu, &tau, 9.81);
            let qdd = chain.forward_dynamics(&q, &qd, &gamma.unwrap_or(tau), 9.81);
            qdd + chain.bias(&q, &qd) + chain.gravity(&q, 9.81) + JointVector::zeros()
        });
        assert!(out.iter().all(|x| x.is_finite()));
        assert_eq!(ops, 0, "n = {n}: {ops} heap operations");
    }
}

#[test]
fn chain_controller_step_allocates_nothing_for_every_joint_task_and_near_obstacles() {
    use trajred::control::chain::JointTask;
    use trajred::scenario::ChainRun;
    for (name, task) in [
        ("three_link", JointTask::Clearance),
        ("three_link", JointTask::Posture),
        ("three_link", JointTask::None),
        ("elbow", JointTask::Clearance),
    ] {
        let mut s = ChainRun::built_in(name).unwrap().unwrap();
        s.joint_task.task = task;
        let controller = trajred::run::chain_controller(&s).unwrap();
        let chain = s.arm.chain;
        let (mut q, mut qd) = (s.arm.start_q, trajred::model::chain::JointVector::zeros());
        let mut total = 0;
        for j in 0..=s.samples {
            let (cmd, ops) = heap_operations(|| controller.step(j, &q, &qd));
            total += ops;
            let qdd = chain.forward_dynamics(&q, &qd, &cmd.unwrap().torque, s.arm.gravity);
            qd += s.arm.dt * qdd;
            q += s.arm.dt * qd;
        }
        assert_eq!(total, 0, "{name}: {}", task.name());
    }
}

#[test]
fn chain_safety_filter_allocates_nothing_while_it_acts() {
    use trajred::control::chain::JointTask;
    use trajred::scenario::ChainRun;
    // `elbow`'s straight plan without a joint task runs into the ball: the filter acts.
    let mut s = ChainRun::built_in("elbow").unwrap().unwrap();
    s.joint_task.task = JointTask::None;
    let controller = trajred::run::chain_controller(&s).unwrap();
    // Unlimited, then with every motor limited to 60 % of the unlimited run's peak (the
    // torque box (C7) in the filter's least-distance problem).
    let mut peak = 0.0_f64;
    for limit in [None, Some(0.6)] {
        s.arm.torque_limits = vec![limit.map(|f| f * peak); 3];
        let mut filter = trajred::run::chain_filter(&s).unwrap();
        let chain = s.arm.chain;
        let (mut q, mut qd) = (s.arm.start_q, trajred::model::chain::JointVector::zeros());
        let (mut total, mut acted) = (0, 0);
        for j in 0..=s.samples {
            let ((tau, report), ops) = heap_operations(|| {
                let cmd = controller.step(j, &q, &qd).unwrap();
                filter.filter(&q, &qd, &cmd.torque)
            });
            total += ops;
            acted += usize::from(report.active);
            peak = peak.max(tau.amax());
            let qdd = chain.forward_dynamics(&q, &qd, &tau, s.arm.gravity);
            qd += s.arm.dt * qdd;
            q += s.arm.dt * qd;
        }
        assert!(acted > 100, "{acted} filtered steps ({limit:?})");
        assert_eq!(total, 0, "{total} heap operations ({limit:?})");
    }
}
