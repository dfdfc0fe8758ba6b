//! `trajred run` for arms of more than two links (issue 19): the built-in `three_link`
//! reaches its target, the CSV's end effector (the engine's link poses) equals the
//! forward kinematics of its joint angles, the end effector tracks its plan with a
//! perfect model whatever the joint task, and the null-space torque does not disturb
//! the end effector (the same plan with and without the joint task).

use trajred::control::chain::{ChainController, JointTask};
use trajred::run::{chain_controller, run_chain, run_chain_with, ChainEpisode, Outcome};
use trajred::scenario::ChainRun;

fn three_link() -> ChainRun {
    ChainRun::built_in("three_link").unwrap().unwrap()
}

/// `three_link` with joint task `task`.
fn with_task(task: JointTask) -> ChainRun {
    let mut s = three_link();
    s.joint_task.task = task;
    s
}

fn run(s: &ChainRun) -> ChainEpisode {
    run_chain(s).unwrap()
}

#[test]
fn three_link_reaches_its_target() {
    let e = run(&three_link());
    assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
    assert_eq!(
        e.rows.len(),
        e.scenario.samples + e.scenario.hold_samples + 1
    );
    assert_eq!(e.singular_steps, 0);
    assert!(
        e.plan_min_singular_value > 0.1,
        "{}",
        e.plan_min_singular_value
    );
}

#[test]
fn the_engine_tip_is_the_forward_kinematics_of_the_joint_angles() {
    let e = run(&three_link());
    let chain = e.scenario.arm.chain;
    let worst = e
        .rows
        .iter()
        .map(|r| (chain.tip(&r.q) - r.x).norm())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-6, "{worst:.3e} m");
}

#[test]
fn with_a_perfect_model_the_end_effector_tracks_its_plan_whatever_the_joint_task() {
    for task in [JointTask::Clearance, JointTask::Posture, JointTask::None] {
        let e = run(&with_task(task));
        println!("{}: {:.3e} m", task.name(), e.max_tracking_error);
        assert!(
            e.max_tracking_error <= 2e-5,
            "{}: {:.3e} m",
            task.name(),
            e.max_tracking_error
        );
        assert_eq!(e.outcome, Outcome::Reached, "{}", task.name());
    }
}

#[test]
fn the_null_space_torque_does_not_disturb_the_end_effector() {
    // A posture far from the start, so the joint task works hard along the motion.
    let mut s = with_task(JointTask::Posture);
    s.joint_task.posture[1] -= 0.4;
    s.joint_task.posture[2] += 0.8;
    let with: ChainController = chain_controller(&s).unwrap();
    let mut none = s.clone();
    none.joint_task.task = JointTask::None;
    none.joint_task.kd = 0.0;
    let without = chain_controller(&none).unwrap();
    assert_eq!(with.plan(), without.plan(), "the same ν");
    let (a, b) = (
        run_chain_with(&s, with).unwrap(),
        run_chain_with(&none, without).unwrap(),
    );
    let null_work = a.rows.iter().map(|r| r.tau_null.amax()).fold(0.0, f64::max);
    let internal = a
        .rows
        .iter()
        .zip(&b.rows)
        .map(|(r, o)| (r.q - o.q).amax())
        .fold(0.0, f64::max);
    let tip = a
        .rows
        .iter()
        .zip(&b.rows)
        .map(|(r, o)| (r.x - o.x).norm())
        .fold(0.0, f64::max);
    println!(
        "null torque {null_work:.3} N·m, joints apart {internal:.3} rad, tips apart {tip:.3e} m"
    );
    assert!(null_work > 0.1 && internal > 0.1, "the joint task acts");
    assert!(tip <= 2e-5, "{tip:.3e} m");
}
