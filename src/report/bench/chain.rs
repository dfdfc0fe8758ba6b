//! The n-link rows of `trajred bench` (issue 19): the [`ChainController`] step in
//! closed loop with the Rapier [`ChainEngine`], at `n` = 3 (the built-in `elbow`) and
//! `n` = 6 ([`six_link_scene`]), both with the clearance joint task working against a
//! ball the arm passes within its activation distance, so every step evaluates the
//! whole-arm clearance gradient as well as `Λ`, `J̄` and `N`; and the n-link planner
//! ([`crate::plan::chain::ChainPlanner`]) on `three_link` with fig1c's ball on its
//! straight path ([`three_link_ball`]): its wall time per evaluation (one rollout of the
//! predicted arm, and after an accepted step its adjoint gradient), to set beside one
//! two-link learning iteration at the same `N`; and the controller step followed by
//! the safety filter on joint torques where it acts (the scenes without their joint
//! task, the ball moved onto the straight plan's path: [`ChainStepTiming::filtered_step`]).
//!
//! [`ChainController`]: crate::control::chain::ChainController

use super::{BenchError, Timing};
use crate::control::chain::JointTask;
use crate::geometry::obstacle::Obstacle;
use crate::run::{chain_controller, chain_filter, planned_controller, EpisodeError};
use crate::scenario::{ChainRun, CHAIN_BUILT_IN};
use crate::sim::engine::ChainEngine;
use std::time::Instant;

/// The six-link scene of the n = 6 row ([`six_link_scene`]) up to its second link.
const SIX_LINK_HEAD: &str = r#"name = "six_link"
description = "elbow's motion and ball on a six-link arm of the same reach"
duration_s = 0.6
dt_s = 0.001
gravity_mps2 = 0.0

[[robot.links]]
length_m = 1.93
com_m = 0.165
mass_kg = 0.31
inertia_kgm2 = 0.0141
"#;

/// Each of its five short links.
const SIX_LINK_SHORT: &str = r#"
[[robot.links]]
length_m = 0.304
com_m = 0.038
mass_kg = 0.068
inertia_kgm2 = 0.0005237
"#;

/// Its start, target and ball.
const SIX_LINK_TAIL: &str = r#"
[start]
q_rad = [0.7853981633974483, 1.5707963267948966, 0.0, 0.0, 0.0, 0.0]

[target]
offset_m = [0.25, 0.0]

[[obstacles]]
shape = "ball"
center_m = [0.92, 1.72]
radius_m = 0.03
"#;

/// The six-link scene of the n = 6 row, as a scenario file: `elbow`'s first link,
/// motion and ball, its other two links (1.52 m) split into five equal links of 0.304 m
/// (a fifth of their mass, 0.068 kg; the centre of mass at 1/8 of the length, as
/// theirs; the inertia of a uniform rod, `m l²/12`), the last five straight at the
/// start: the same tip, the same reach, the ball 18 mm from the links at the start.
pub fn six_link_scene() -> String {
    format!("{SIX_LINK_HEAD}{}{SIX_LINK_TAIL}", SIX_LINK_SHORT.repeat(5))
}

/// The scenes of the n-link rows: `elbow` (3 links) and [`six_link_scene`].
pub fn chain_scenes() -> Result<Vec<ChainRun>, BenchError> {
    let elbow = ChainRun::built_in("elbow")
        .ok_or_else(|| BenchError::Measurement("no built-in elbow".into()))??;
    Ok(vec![
        elbow,
        ChainRun::from_toml("six_link.toml", &six_link_scene())?,
    ])
}

/// The n-link controller step of one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainStepTiming {
    /// Scenario name.
    pub scenario: String,
    /// Links `n` (count).
    pub links: usize,
    /// Samples `N` of the motion (count).
    pub samples: usize,
    /// One controller step ([`crate::control::chain::ChainController::step`]).
    pub step: Timing,
    /// One engine step per control sample, same runs.
    pub engine_step: Timing,
    /// The controller step and the safety filter on its torque
    /// ([`crate::control::safety::ChainSafetyFilter`]) at the samples where the filter
    /// changed it, on the same arm and plan without a joint task with the ball (3 cm)
    /// moved onto the middle of link `n/2` (from 0) of the straight plan's predicted arm
    /// at mid-motion, so that the plan runs into it and the filter acts.
    pub filtered_step: Timing,
}

/// Controller and engine steps of `runs` closed-loop runs of `s` over its motion
/// (`0..=N`), each from a new controller and engine as [`crate::run::run_chain`] builds
/// them. A singular step (no operational space control) is an error: the scenes are
/// chosen clear of singular poses.
pub(super) fn measure_chain_steps(
    s: &ChainRun,
    runs: usize,
) -> Result<ChainStepTiming, BenchError> {
    let (mut control, mut physics) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let controller = chain_controller(s)?;
        let mut engine = engine_for(s)?;
        for j in 0..=s.samples {
            let (q, qd) = engine.state();
            let t = Instant::now();
            let cmd = controller.step(j, &q, &qd);
            control.push(t.elapsed().as_secs_f64());
            let Some(cmd) = cmd else {
                return Err(BenchError::Measurement(format!(
                    "{}: a singular step at sample {j}",
                    s.arm.name
                )));
            };
            let t = Instant::now();
            engine.step(&cmd.torque);
            physics.push(t.elapsed().as_secs_f64());
        }
    }
    Ok(ChainStepTiming {
        scenario: s.arm.name.clone(),
        links: s.arm.chain.n(),
        samples: s.samples,
        step: Timing::of(&control),
        engine_step: Timing::of(&physics),
        filtered_step: measure_filtered_steps(s, runs)?,
    })
}

/// `three_link` with fig1c's ball (5 cm, dead centre of the end effector's straight
/// path, `path_fraction` 0.5): the scene of the n-link planner row.
pub fn three_link_ball() -> Result<ChainRun, BenchError> {
    let text = CHAIN_BUILT_IN
        .iter()
        .find(|(n, _)| *n == "three_link")
        .ok_or_else(|| BenchError::Measurement("no built-in three_link".into()))?
        .1;
    let text = format!(
        "{text}\n[[obstacles]]\nshape = \"ball\"\npath_fraction = 0.5\npath_offset_m = 0.0\nradius_m = 0.05\n"
    );
    Ok(ChainRun::from_toml("three_link_ball.toml", &text)?)
}

/// The n-link planner on one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainPlannerTiming {
    /// Scenario name.
    pub scenario: String,
    /// Links `n` (count).
    pub links: usize,
    /// Samples `N` of the motion (count).
    pub samples: usize,
    /// Evaluations of the search (count; the same in every run).
    pub evaluations: usize,
    /// Accepted steps, each with one adjoint gradient (count).
    pub steps: usize,
    /// The whole choice of the plan (least-norm check, set-up, search), per run.
    pub total: Timing,
    /// Median wall time per evaluation (`total` over `evaluations`), in s.
    pub per_evaluation: f64,
}

/// Times [`planned_controller`] (the plan an n-link run follows) on `s`, `runs` times.
pub(super) fn measure_chain_planner(
    s: &ChainRun,
    runs: usize,
) -> Result<ChainPlannerTiming, BenchError> {
    let mut walls = Vec::with_capacity(runs);
    let mut planning = None;
    for _ in 0..runs {
        let t = Instant::now();
        let (_, p) = planned_controller(s)?;
        walls.push(t.elapsed().as_secs_f64());
        planning = Some(p);
    }
    let p = planning.ok_or_else(|| BenchError::Measurement("no planner runs".into()))?;
    let total = Timing::of(&walls);
    Ok(ChainPlannerTiming {
        scenario: s.arm.name.clone(),
        links: s.arm.chain.n(),
        samples: s.samples,
        evaluations: p.evaluations,
        steps: p.steps,
        per_evaluation: total.median / p.evaluations.max(1) as f64,
        total,
    })
}

/// The engine of `s` at its start, as [`crate::run::run_chain`] builds it.
fn engine_for(s: &ChainRun) -> Result<ChainEngine, BenchError> {
    Ok(
        ChainEngine::new(&s.arm.chain, &s.arm.start_q, s.arm.dt, s.arm.gravity)
            .and_then(|e| e.with_substeps(s.engine_substeps))
            .and_then(|e| e.with_obstacles(&s.obstacles))
            .map_err(EpisodeError::Engine)?,
    )
}

/// The controller step plus the safety filter at the samples where the filter acts,
/// over `runs` closed-loop runs of `s` without its joint task (module doc).
fn measure_filtered_steps(s: &ChainRun, runs: usize) -> Result<Timing, BenchError> {
    let mut s = s.clone();
    s.joint_task.task = JointTask::None;
    // The ball moved onto the middle link of the straight plan's arm at mid-motion.
    let path = chain_controller(&s)?.predicted_motion(&s.arm.start_q);
    let (a, b) = s
        .arm
        .chain
        .link_segment(s.arm.chain.n() / 2, &path[path.len() / 2]);
    s.obstacles = vec![Obstacle::Ball {
        center: a + 0.5 * (b - a),
        radius: 0.03,
    }];
    let mut acting = Vec::new();
    for _ in 0..runs {
        let (controller, mut filter) = (chain_controller(&s)?, chain_filter(&s)?);
        let mut engine = engine_for(&s)?;
        for j in 0..=s.samples {
            let (q, qd) = engine.state();
            let t = Instant::now();
            let cmd = controller.step(j, &q, &qd);
            let filtered = cmd.map(|c| filter.filter(&q, &qd, &c.torque));
            let wall = t.elapsed().as_secs_f64();
            let Some((tau, report)) = filtered else {
                return Err(BenchError::Measurement(format!(
                    "{}: a singular step at sample {j}",
                    s.arm.name
                )));
            };
            if report.active {
                acting.push(wall);
            }
            engine.step(&tau);
        }
    }
    Ok(Timing::of(&acting))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::{run_chain, Outcome};

    #[test]
    fn the_six_link_scene_reaches_clear_of_its_ball() {
        let s = ChainRun::from_toml("six_link.toml", &six_link_scene()).unwrap();
        assert_eq!(s.arm.chain.n(), 6);
        let e = run_chain(&s).unwrap();
        assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
        assert_eq!((e.contact_steps, e.singular_steps), (0, 0));
        // The clearance task works: the ball is inside its 0.1 m activation distance.
        assert!(
            e.min_clearance > 1e-3 && e.min_clearance < 0.1,
            "{}",
            e.min_clearance
        );
    }

    #[test]
    fn the_planner_row_plans_around_the_ball() {
        let s = three_link_ball().unwrap();
        let t = measure_chain_planner(&s, 1).unwrap();
        assert_eq!((t.links, t.samples, t.total.count), (3, s.samples, 1));
        assert!(t.evaluations > 1 && t.steps >= 1, "{t:?}");
        assert!(t.per_evaluation > 0.0 && t.per_evaluation <= t.total.median);
    }

    #[test]
    fn every_step_of_both_scenes_is_timed() {
        for s in chain_scenes().unwrap() {
            let t = measure_chain_steps(&s, 3).unwrap();
            assert_eq!(t.step.count, 3 * (s.samples + 1));
            assert_eq!(t.engine_step.count, 3 * (s.samples + 1));
            assert!(t.step.median > 0.0 && t.step.p99 >= t.step.median);
            assert!(t.filtered_step.count > 0, "{}: the filter acts", s.arm.name);
            println!(
                "n = {}: step median {:.1} µs p99 {:.1} µs; with the filter acting ({} steps) \
                 median {:.1} µs p99 {:.1} µs",
                t.links,
                1e6 * t.step.median,
                1e6 * t.step.p99,
                t.filtered_step.count,
                1e6 * t.filtered_step.median,
                1e6 * t.filtered_step.p99
            );
        }
    }
}
