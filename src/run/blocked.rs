//! The blocked-target and blocked-via checks, and the stop point a blocked run comes to
//! rest at (the paper's Fig. 1f).

use super::outcome::{BlockReason, Blocked};
use crate::geometry::clearance::ArmClearance;
use crate::geometry::motion::MovingScene;
use crate::model::arm::ElbowBranch;
use crate::scenario::Scenario;
use nalgebra::{Point2, Vector2};

/// Finds whether the target is blocked and, if so, where to stop instead. `clearance`
/// holds the obstacles as measured at `t = 0`. The target is blocked when the arm
/// there comes within the margin of an obstacle at some sample of `[T, T + hold]`
/// where the scenario's prediction from that measurement puts the obstacles
/// (`occupied_in_hold`; a static scene: where they are); the stop point is walked
/// against the obstacles at the first such time.
pub fn blocked_target(scenario: &Scenario, clearance: &ArmClearance) -> Option<Blocked> {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    let qt = robot.inverse_kinematics(&scenario.target, branch, scenario.start_q[0])?;
    let scene = scenario.moving_scene();
    let predicted = occupied_in_hold(scenario, clearance, &qt, |c, j| {
        if let Some(scene) = &scene {
            scene.place(c, j);
        }
    })?;
    let (obstacle, clearance_at_target, obstacles) =
        within_margin(&predicted, &qt, scenario.margin)?;
    // The walk stops short of every obstacle on the line, not only the blocking one:
    // the plan to the stop point then starts clear.
    let all: Vec<usize> = (0..clearance.obstacle_count()).collect();
    Some(Blocked {
        reason: BlockReason::TargetInObstacle,
        stop: stop_point(scenario, &predicted, &all),
        obstacle,
        obstacles,
        clearance_at_target,
    })
}

/// True when the arm at the target truly came within the margin of an obstacle at
/// some sample of `[T, T + hold]` (the obstacles where their motion put them): the
/// check of a `target in obstacle` block judged from a prediction
/// ([`blocked_target`]). True for a static scene.
pub fn target_occupied(scenario: &Scenario) -> bool {
    if !scenario.has_moving_obstacles() {
        return true;
    }
    let robot = scenario.estimate();
    let branch = ElbowBranch::of(&scenario.start_q);
    let (Some(qt), Ok(clearance)) = (
        robot.inverse_kinematics(&scenario.target, branch, scenario.start_q[0]),
        scenario.clearance_at(&robot, 0.0),
    ) else {
        return true;
    };
    occupied_in_hold(scenario, &clearance, &qt, |c, j| place_true(scenario, c, j)).is_some()
}

/// The obstacles at the first sample `j` of `[T, T + hold]` (`j = N … N + hold
/// samples`) at which the arm at `qt` comes within the margin of one, placed there
/// by `place(clearance, j)` in a copy of `clearance`; `None` when it never does. A
/// static scene is judged once, as it is.
fn occupied_in_hold(
    scenario: &Scenario,
    clearance: &ArmClearance,
    qt: &Vector2<f64>,
    place: impl FnMut(&mut ArmClearance, usize),
) -> Option<ArmClearance> {
    let n = scenario.samples;
    occupied_over(
        scenario,
        clearance,
        qt,
        n..=n + scenario.hold_samples,
        place,
    )
}

/// [`occupied_in_hold`] over the samples `window`.
fn occupied_over(
    scenario: &Scenario,
    clearance: &ArmClearance,
    q: &Vector2<f64>,
    window: std::ops::RangeInclusive<usize>,
    mut place: impl FnMut(&mut ArmClearance, usize),
) -> Option<ArmClearance> {
    let close = |c: &ArmClearance| within_margin(c, q, scenario.margin).is_some();
    if !scenario.has_moving_obstacles() {
        return close(clearance).then(|| clearance.clone());
    }
    let mut at = clearance.clone();
    window.into_iter().find_map(|j| {
        place(&mut at, j);
        close(&at).then(|| at.clone())
    })
}

/// Re-judges a `target in obstacle` or `via in obstacle` block of a moving scene as the
/// obstacles are observed: true when, with the obstacles where `scene`'s prediction
/// from its latest measurement puts them (its plan starting at `t = 0`), the arm at the
/// target clears every obstacle by the margin over `[T, T + hold]` and the arm at each
/// via point over the via's window, every window starting after sample `now`.
/// `clearance` holds the obstacles as measured at `t = 0` (movable).
pub fn block_cleared(
    scenario: &Scenario,
    scene: &MovingScene,
    clearance: &ArmClearance,
    now: usize,
) -> bool {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    let pose = |x: &Point2<f64>| robot.inverse_kinematics(x, branch, scenario.start_q[0]);
    let place = |c: &mut ArmClearance, j: usize| scene.place(c, j);
    let Some(qt) = pose(&scenario.target) else {
        return false;
    };
    occupied_in_hold(scenario, clearance, &qt, place).is_none()
        && (0..scenario.vias.len()).all(|via| {
            let window = via_window(scenario, via);
            *window.start() > now
                && pose(&scenario.vias[via].position).is_some_and(|q| {
                    occupied_over(scenario, clearance, &q, window, place).is_none()
                })
        })
}

/// A via point's own time window, either side of its time, in s: the arm passes
/// within about a centimetre of it at 1 m/s.
pub const VIA_WINDOW_S: f64 = 0.01;

/// The samples of via point `via`'s window (its time ± [`VIA_WINDOW_S`]).
fn via_window(scenario: &Scenario, via: usize) -> std::ops::RangeInclusive<usize> {
    let t = scenario.vias[via].time;
    let lo = ((t - VIA_WINDOW_S) / scenario.dt).round().max(0.0) as usize;
    let hi = ((t + VIA_WINDOW_S) / scenario.dt).round() as usize;
    lo..=hi.min(scenario.samples)
}

/// True when the arm at via point `via` truly came within the margin of an obstacle
/// in the via's window (the obstacles where their motion put them): the check of a
/// `via in obstacle` block judged from a prediction ([`blocked_via`]). True for a
/// static scene.
pub fn via_occupied(scenario: &Scenario, via: usize) -> bool {
    let robot = scenario.estimate();
    let branch = ElbowBranch::of(&scenario.start_q);
    let position = scenario.vias[via].position;
    let (Some(q), Ok(clearance)) = (
        robot.inverse_kinematics(&position, branch, scenario.start_q[0]),
        scenario.clearance_at(&robot, 0.0),
    ) else {
        return true;
    };
    if !scenario.has_moving_obstacles() {
        return true;
    }
    occupied_over(
        scenario,
        &clearance,
        &q,
        via_window(scenario, via),
        |c, j| place_true(scenario, c, j),
    )
    .is_some()
}

/// Places the moving obstacles of `clearance` where they truly are at sample `j`.
fn place_true(scenario: &Scenario, c: &mut ArmClearance, j: usize) {
    let t = j as f64 * scenario.dt;
    for (k, s) in scenario.obstacle_states(t).iter().enumerate() {
        if scenario.motion_of(k).is_dynamic() {
            c.place(k, s.center, s.present);
        }
    }
}

/// The closest obstacle within `margin` of the arm at `q`, its clearance, and every
/// obstacle within the margin.
fn within_margin(
    clearance: &ArmClearance,
    q: &Vector2<f64>,
    margin: f64,
) -> Option<(usize, f64, Vec<usize>)> {
    let mut blocking: Option<(usize, f64)> = None;
    let mut all = Vec::new();
    clearance.for_each_pair_within(q, margin, |p| {
        if blocking.is_none_or(|(_, d)| p.distance < d) {
            blocking = Some((p.obstacle, p.distance));
        }
        if !all.contains(&p.obstacle) {
            all.push(p.obstacle);
        }
    });
    blocking.map(|(k, d)| (k, d, all))
}

/// Finds the first via point whose arm pose (on the start's elbow branch, like the
/// route) clears some obstacle by less than the margin. `clearance` holds the
/// obstacles as measured at `t = 0`; in a moving scene the via is judged over its own
/// window (its time ± [`VIA_WINDOW_S`]) where the scenario's prediction from that
/// measurement puts the obstacles, like the target ([`blocked_target`]).
pub fn blocked_via(scenario: &Scenario, clearance: &ArmClearance) -> Option<Blocked> {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    let scene = scenario.moving_scene();
    scenario.vias.iter().enumerate().find_map(|(via, v)| {
        let q = robot.inverse_kinematics(&v.position, branch, scenario.start_q[0])?;
        let window = via_window(scenario, via);
        let predicted = occupied_over(scenario, clearance, &q, window, |c, j| {
            if let Some(scene) = &scene {
                scene.place(c, j);
            }
        })?;
        let (obstacle, d, obstacles) = within_margin(&predicted, &q, scenario.margin)?;
        Some(Blocked {
            reason: BlockReason::ViaInObstacle { via },
            stop: stop_point(
                scenario,
                &predicted,
                &(0..clearance.obstacle_count()).collect::<Vec<_>>(),
            ),
            obstacle,
            obstacles,
            clearance_at_target: d,
        })
    })
}

/// The last point of the straight start–target line, walked from the start in 0.5 mm
/// steps, before the first point where one of `obstacles` comes within twice the
/// margin of the arm (the paper's Fig. 1f).
pub(super) fn stop_point(
    scenario: &Scenario,
    clearance: &ArmClearance,
    obstacles: &[usize],
) -> Point2<f64> {
    let robot = clearance.robot();
    let branch = ElbowBranch::of(&scenario.start_q);
    let start = scenario.start_position();
    let q_at = |x: &Point2<f64>| robot.inverse_kinematics(x, branch, scenario.start_q[0]);
    let chord = scenario.target - start;
    let steps = (chord.norm() / 5e-4).ceil().max(1.0) as usize;
    let mut stop = start;
    for k in 1..=steps {
        let x = start + chord * (k as f64 / steps as f64);
        let close = q_at(&x).is_some_and(|q| {
            obstacles.iter().any(|&o| {
                [0, 1]
                    .iter()
                    .any(|&i| clearance.pair(i, o, &q, 2.0 * scenario.margin).is_some())
            })
        });
        if close {
            break;
        }
        stop = x;
    }
    stop
}
