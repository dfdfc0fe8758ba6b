//! `trajred fuzz --moving`: random well-formed scenes with moving obstacles, each run
//! end to end, split into *passable* and *threat* scenes (issue 18).
//!
//! # A scene
//!
//! Scene `i` of `fuzz --moving --seed S` draws from SplitMix64 seeded with the same
//! `s_i` as the static fuzz ([`super::scene_seed`]); `trajred fuzz --moving --show i
//! --seed S` prints its file. The start, target, `T`, gravity and via point are drawn
//! exactly as the static fuzz draws them ([`super`], with its checks). Then, with
//! `U(a, b)` uniform and "near the path" meaning at path fraction `U(0.15, 0.95)` and
//! `U(−0.10, 0.10)` m to the path's left:
//!
//! - `[outcome] hold_s` 0, 0.3 or 0.6 s and `[controller] obstacle_prediction`
//!   `frozen`, `constant_velocity` or `known`, each with equal odds;
//! - 1 to 3 obstacles, each shape drawn as the static fuzz draws it, each motion with
//!   equal odds: `static` near the path; `constant_velocity` at `U(0.05, 0.6)` m/s in a
//!   direction `U(−π, π)`, through a point near the path at `U(0, T)`; `sinusoid`
//!   about a centre near the path, amplitude `U(0.02, 0.15)` m in a direction
//!   `U(−π, π)`, period `U(P₀, P₀ + 1.5)` s with `P₀ = max(0.1, 2π|A|/0.6)` (peak speed
//!   ≤ 0.6 m/s), phase `U(0, 2π)`; `waypoints`, 2 to 4 of them, the first near the path
//!   at `U(0, 0.5)·T`, each next `U(0.1, 0.5)·T` later, moved at `U(0, 0.6)` m/s in a
//!   direction `U(−π, π)` (positions written to 0.1 mm, so a leg's speed may exceed
//!   0.6 m/s by 0.1 mm over its time);
//! - with odds 1/3 `appear_s = U(0.05, 1)·T`, and independently with odds 1/3
//!   `vanish_s = appear_s + U(0.1, 1.2)·T`;
//! - an obstacle present at `t = 0` clears the start arm there by
//!   [`super::START_CLEARANCE_M`] (else the parser rejects the scene); one that appears
//!   later may appear anywhere, on the arm too.
//!
//! # Passable and threat
//!
//! A scene is *passable* when no obstacle, at any sample of `[0, T + hold]` while it
//! is present, comes within [`PASSABLE_POSE_M`] (3 cm) of the arm at its start pose
//! or at its target pose (on the start's elbow branch), none, while present, within
//! 3 cm of the arm at a via point's pose at a sample of the via's time ±
//! [`PASSABLE_VIA_WINDOW_S`] (0.1 s; a via point in an obstacle is a legitimate
//! block, so a scene with an obstacle at its via point is a threat), and no obstacle appearing
//! after `t = 0` appears within [`PASSABLE_APPEAR_M`] (5 cm) of the arm on the
//! straight-line plan (the tip on the start–target line at
//! `s(τ) = 3τ² − 2τ³`, `τ = t/T`, the least-norm motion's profile, at rest at the
//! target after `T`); every other scene is a *threat*.
//!
//! # Contacts
//!
//! A contact is counted *appearing on the arm* (the scene's, AGREEMENTS 7) when the
//! obstacle closest to the arm at the run's first contact sample appeared after
//! `t = 0`, within its *braking distance* of the arm at the sample it appeared:
//!
//! ```text
//! d_b = d_s + (v_a + v_o)(h + t_s) + v_o² / (2 β q̈̄ σ_min(J)),   t_s = ‖q̇‖∞ / (β q̈̄),
//! ```
//!
//! with `d_s` the filter's safety distance, `v_a` the faster of the elbow's and the
//! tip's speeds, `v_o` the obstacle's speed, `h` the sample, `t_s` the filter's stop
//! (S2: every joint run down at `β q̈̄`, [`crate::control::safety::BRAKING_SHARE`] of
//! the joint-acceleration bound) and the last term the distance the obstacle gains
//! while the arm, at the tip acceleration `β q̈̄ σ_min(J)` that bound gives at least,
//! gets up to its speed. Every other contact is counted *other*.

use super::{draw_motion, draw_shape, head, info_of, DrawnObstacle, FuzzRun, Motion as Drawn};
use super::{fixed, point, FuzzSettings, Scene, SceneInfo, MAX_DRAWS, START_CLEARANCE_M};
use crate::control::safety::BRAKING_SHARE;
use crate::geometry::clearance::ArmClearance;
use crate::geometry::motion::{Motion, ObstacleMotion};
use crate::geometry::obstacle::Obstacle;
use crate::model::arm::{ElbowBranch, Robot};
use crate::report::sweep::SweepOutcome;
use crate::rng::SplitMix64;
use crate::run::{Episode, Outcome};
use crate::scenario::Scenario;
use nalgebra::{Point2, Vector2};
use std::f64::consts::{PI, TAU};
use std::fmt::Write;

/// The fastest an obstacle moves, in m/s.
pub const MAX_SPEED_MPS: f64 = 0.6;

/// How close (m) an obstacle may come to the arm at its start or target pose in a
/// passable scene.
pub const PASSABLE_POSE_M: f64 = 0.03;

/// A via point's window in the passable rule, either side of its time, in s: the arm
/// at the via pose is judged like the start and target poses (within
/// [`PASSABLE_POSE_M`]) over the via's time ± this.
pub const PASSABLE_VIA_WINDOW_S: f64 = 0.1;

/// How close (m) an obstacle may appear to the arm on the straight-line plan in a
/// passable scene.
pub const PASSABLE_APPEAR_M: f64 = 0.05;

/// The hold times drawn, in s.
const HOLDS_S: [&str; 3] = ["0.0", "0.3", "0.6"];

/// The predictions drawn.
const PREDICTIONS: [&str; 3] = ["frozen", "constant_velocity", "known"];

/// The class of a scene (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// Nothing comes near the arm's start or target pose, nothing appears near the
    /// straight-line plan.
    Passable,
    /// The rest.
    Threat,
}

impl Class {
    /// `passable` or `threat`.
    pub fn name(&self) -> &'static str {
        match self {
            Class::Passable => "passable",
            Class::Threat => "threat",
        }
    }
}

/// Whose a contact is (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKind {
    /// The closest obstacle at the first contact appeared within its braking distance
    /// of the arm.
    AppearedOnArm,
    /// Any other.
    Other,
}

/// What a moving scene's run showed beyond a [`FuzzRun`].
#[derive(Clone, Debug, PartialEq)]
pub struct MovingRun {
    /// The run, as the static fuzz records it.
    pub run: FuzzRun,
    /// Its class (`None`: the scene was not run).
    pub class: Option<Class>,
    /// Whose its contact was (`None`: no contact).
    pub contact: Option<ContactKind>,
    /// The arm at the target stays clear of every obstacle by the margin over
    /// `[T, T + hold]`, where they truly are.
    pub target_clear: bool,
    /// The arm's end speed, the smaller of the last sample's and the mean over the
    /// last 100 ms, in m/s (NaN when not run).
    pub end_speed: f64,
    /// Evasions in the hold (count).
    pub evasions: usize,
    /// The prediction, hold (s) and each obstacle's motion, as the file says.
    pub prediction: &'static str,
    /// `hold_s`, in s.
    pub hold: f64,
    /// Each obstacle's motion.
    pub motions: Vec<&'static str>,
}

impl From<FuzzRun> for MovingRun {
    fn from(run: FuzzRun) -> Self {
        Self {
            run,
            class: None,
            contact: None,
            target_clear: false,
            end_speed: f64::NAN,
            evasions: 0,
            prediction: "",
            hold: f64::NAN,
            motions: Vec::new(),
        }
    }
}

impl AsMut<FuzzRun> for MovingRun {
    fn as_mut(&mut self) -> &mut FuzzRun {
        &mut self.run
    }
}

/// One obstacle as drawn: its shape at its reference centre, its motion and the lines
/// of its table after the shape's.
struct MovingDraw {
    shape: DrawnObstacle,
    motion: ObstacleMotion,
    lines: Vec<String>,
    waypoints: Vec<String>,
}

/// A point near the path (module doc).
fn near_path(rng: &mut SplitMix64, m: &PathFrame) -> Point2<f64> {
    let e = (m.target - m.start) / (m.target - m.start).norm();
    let n = Vector2::new(-e.y, e.x);
    let f = rng.uniform(0.15, 0.95);
    let o = rng.uniform(-0.10, 0.10);
    m.start + f * (m.target - m.start) + o * n
}

/// What an obstacle's path is drawn about: the straight path from `start` to `target`
/// (m) over `duration_ms` (ms).
#[derive(Clone, Copy, Debug)]
pub(super) struct PathFrame {
    /// The start of the end effector, in m.
    pub start: Point2<f64>,
    /// Its target, in m.
    pub target: Point2<f64>,
    /// `T`, in ms.
    pub duration_ms: u64,
}

impl PathFrame {
    fn of(m: &Drawn) -> Self {
        PathFrame {
            start: m.start,
            target: m.target,
            duration_ms: m.duration_ms,
        }
    }
}

/// A unit vector at an angle `U(−π, π)`.
fn heading(rng: &mut SplitMix64) -> Vector2<f64> {
    let a = rng.uniform(-PI, PI);
    Vector2::new(a.cos(), a.sin())
}

/// A vector written to 4 decimals, as the parser reads it, and its text.
fn vector(v: Vector2<f64>) -> (Vector2<f64>, String) {
    let (p, text) = point(Point2::from(v));
    (p.coords, text)
}

/// Draws one obstacle's motion (module doc): its motion, reference centre, the motion's
/// lines and (for waypoints) the waypoint tables.
#[allow(clippy::type_complexity)]
pub(super) fn draw_path(
    rng: &mut SplitMix64,
    m: &PathFrame,
) -> (Motion, Point2<f64>, Vec<String>, Vec<String>) {
    let t_end = m.duration_ms as f64 * 1e-3;
    match rng.next_u64() % 4 {
        0 => (
            Motion::Static,
            near_path(rng, m),
            vec!["motion = \"static\"".into()],
            vec![],
        ),
        1 => {
            let speed = rng.uniform(0.05, MAX_SPEED_MPS);
            let (velocity, text) = vector(speed * heading(rng));
            let through = near_path(rng, m);
            let at = rng.uniform(0.0, t_end);
            let lines = vec![
                "motion = \"constant_velocity\"".into(),
                format!("velocity_mps = {text}"),
            ];
            (
                Motion::ConstantVelocity { velocity },
                through - at * velocity,
                lines,
                vec![],
            )
        }
        2 => {
            let center = near_path(rng, m);
            let (amplitude, a_text) = vector(rng.uniform(0.02, 0.15) * heading(rng));
            let p0 = (TAU * amplitude.norm() / MAX_SPEED_MPS).max(0.1);
            let (period, p_text) = fixed(rng.uniform(p0, p0 + 1.5), 3);
            let (phase, f_text) = fixed(rng.uniform(0.0, TAU), 4);
            let lines = vec![
                "motion = \"sinusoid\"".into(),
                format!("amplitude_m = {a_text}"),
                format!("period_s = {p_text}"),
                format!("phase_rad = {f_text}"),
            ];
            let motion = Motion::Sinusoid {
                amplitude,
                period,
                phase,
            };
            (motion, center, lines, vec![])
        }
        _ => {
            let count = 2 + (rng.next_u64() % 3) as usize;
            let mut t_ms = (rng.uniform(0.0, 0.5) * m.duration_ms as f64).round() as u64;
            let (first, _) = point(near_path(rng, m));
            let mut at = first;
            let (mut points, mut tables) = (Vec::new(), Vec::new());
            for k in 0..count {
                if k > 0 {
                    let step = (rng.uniform(0.1, 0.5) * m.duration_ms as f64)
                        .round()
                        .max(1.0);
                    let travel = rng.uniform(0.0, MAX_SPEED_MPS) * step * 1e-3;
                    at = point(at + travel * heading(rng)).0;
                    t_ms += step as u64;
                }
                let (_, text) = point(at);
                let t = t_ms as f64 * 1e-3;
                points.push((t, at - first));
                tables.push(format!(
                    "\n[[obstacles.waypoints]]\ntime_s = {t:.3}\ncenter_m = {text}"
                ));
            }
            let lines = vec!["motion = \"waypoints\"".into()];
            (Motion::Waypoints { points }, first, lines, tables)
        }
    }
}

/// Draws when an obstacle exists (module doc): with odds 1/3 `appear_s = U(0.05, 1)·T`,
/// independently with odds 1/3 `vanish_s = appear_s + U(0.1, 1.2)·T` (`T` =
/// `duration_ms`, ms); their lines pushed onto `lines`. `(appear, vanish)` in s.
pub(super) fn draw_presence(
    rng: &mut SplitMix64,
    duration_ms: u64,
    lines: &mut Vec<String>,
) -> (f64, f64) {
    let t_end = duration_ms as f64 * 1e-3;
    let appear = if rng.uniform(0.0, 3.0) < 1.0 {
        fixed(rng.uniform(0.05, 1.0) * t_end, 3)
    } else {
        (0.0, String::new())
    };
    let vanish = if rng.uniform(0.0, 3.0) < 1.0 {
        fixed(appear.0 + rng.uniform(0.1, 1.2) * t_end, 3)
    } else {
        (f64::INFINITY, String::new())
    };
    if !appear.1.is_empty() {
        lines.push(format!("appear_s = {}", appear.1));
    }
    if !vanish.1.is_empty() {
        lines.push(format!("vanish_s = {}", vanish.1));
    }
    (appear.0, vanish.0)
}

/// Draws one moving obstacle (module doc), present at `t = 0` only clear of the start
/// arm; `None` after [`MAX_DRAWS`] failed draws.
fn draw_moving(rng: &mut SplitMix64, robot: &Robot, m: &Drawn) -> Option<MovingDraw> {
    for _ in 0..MAX_DRAWS {
        let (motion, center, mut lines, waypoints) = draw_path(rng, &PathFrame::of(m));
        let Some(mut shape) = draw_shape(rng, center) else {
            continue;
        };
        let (appear, vanish) = draw_presence(rng, m.duration_ms, &mut lines);
        if !waypoints.is_empty() {
            // A waypoints obstacle takes its centre from its waypoints.
            shape.lines.remove(0);
        }
        let motion = ObstacleMotion {
            motion,
            appear,
            vanish,
        };
        let at_start = shape.obstacle.translated(&motion.motion.offset(0.0));
        let clear = !motion.present(0.0)
            || ArmClearance::new(robot, std::slice::from_ref(&at_start))
                .is_ok_and(|c| c.min_distance(&m.q) >= START_CLEARANCE_M);
        if clear {
            return Some(MovingDraw {
                shape,
                motion,
                lines,
                waypoints,
            });
        }
    }
    None
}

/// Scene `index` of `trajred fuzz --moving --seed seed`: what it holds and its
/// scenario file. The same arguments give the same text, byte for byte.
pub fn scene(seed: u64, index: usize) -> Scene {
    let mut rng = SplitMix64::new(super::scene_seed(seed, index));
    let robot = Robot::default();
    let m = draw_motion(&mut rng, &robot);
    let hold = HOLDS_S[(rng.next_u64() % 3) as usize];
    let prediction = PREDICTIONS[(rng.next_u64() % 3) as usize];
    let count = 1 + (rng.next_u64() % 3) as usize;
    let drawn: Vec<MovingDraw> = (0..count)
        .filter_map(|_| draw_moving(&mut rng, &robot, &m))
        .collect();
    let mut t = head(seed, index, " --moving", &m);
    let _ = writeln!(
        t,
        "\n[controller]\nobstacle_prediction = \"{prediction}\"\n\n[outcome]\nhold_s = {hold}"
    );
    for d in &drawn {
        let _ = writeln!(t, "\n[[obstacles]]\nshape = \"{}\"", d.shape.shape);
        for l in d.shape.lines.iter().chain(&d.lines) {
            let _ = writeln!(t, "{l}");
        }
        for w in &d.waypoints {
            let _ = writeln!(t, "{w}");
        }
    }
    let all: Vec<Obstacle> = drawn
        .iter()
        .map(|d| d.shape.obstacle.translated(&d.motion.motion.offset(0.0)))
        .collect();
    let shapes = drawn.iter().map(|d| d.shape.shape).collect();
    Scene {
        info: info_of(&robot, seed, index, &m, &all, shapes),
        text: t,
    }
}

/// Generates, parses and runs scene `index` of `trajred fuzz --moving --seed seed`
/// with the safety filter on or off (`filter`); a panic in any of it ends the scene as
/// `panicked`.
pub fn run_scene(seed: u64, index: usize, filter: bool) -> MovingRun {
    let settings = FuzzSettings {
        seed,
        filter,
        ..FuzzSettings::default()
    };
    super::guarded(
        seed,
        index,
        || {
            let scene = scene(seed, index);
            let file = format!("fuzz-moving-{seed}-{index}.toml");
            let (run, seen) =
                super::run_text(scene.info, &scene.text, &file, &settings, index, inspect);
            let mut out = MovingRun::from(run);
            if let Some(seen) = seen {
                out = MovingRun {
                    run: out.run,
                    ..seen
                };
            }
            out
        },
        || scene(seed, index).info,
    )
}

/// What a run showed beyond its [`FuzzRun`] (which the caller fills in).
fn inspect(s: &Scenario, e: &Episode) -> MovingRun {
    let info = SceneInfo {
        duration: s.duration,
        gravity: s.gravity,
        ..SceneInfo::unknown(0, 0)
    };
    MovingRun {
        class: Some(class(s)),
        contact: contact(s, e),
        target_clear: !crate::run::target_occupied(s),
        end_speed: crate::run::end_speed(s, &e.rows),
        evasions: e.evasions,
        prediction: s.obstacle_prediction.name(),
        hold: s.hold,
        motions: s.motions.iter().map(|m| m.motion.name()).collect(),
        ..MovingRun::from(FuzzRun::not_run(
            info,
            SweepOutcome::Rejected,
            String::new(),
        ))
    }
}

/// The arm's pose on the start's elbow branch with its tip at `x`.
fn pose(s: &Scenario, x: &Point2<f64>) -> Option<Vector2<f64>> {
    s.robot
        .inverse_kinematics(x, ElbowBranch::of(&s.start_q), s.start_q[0])
}

/// The arm's clearance at `q` from obstacle `k` alone, where it is at `t` (s).
fn clearance_of(s: &Scenario, k: usize, t: f64, q: &Vector2<f64>) -> f64 {
    ArmClearance::new(&s.robot, &[s.obstacle_at(k, t)]).map_or(f64::NAN, |c| c.min_distance(q))
}

/// The scene's class (module doc).
pub fn class(s: &Scenario) -> Class {
    let Some(qt) = pose(s, &s.target) else {
        return Class::Threat;
    };
    let last = s.samples + s.hold_samples;
    let poses_clear = (0..=last).all(|j| {
        let t = j as f64 * s.dt;
        s.clearance_at(&s.robot, t).is_ok_and(|c| {
            c.min_distance(&s.start_q) >= PASSABLE_POSE_M && c.min_distance(&qt) >= PASSABLE_POSE_M
        })
    });
    let vias_clear = s.vias.iter().all(|v| {
        let Some(qv) = pose(s, &v.position) else {
            return false;
        };
        let window = (PASSABLE_VIA_WINDOW_S / s.dt).round() as usize;
        let centre = (v.time / s.dt).round() as usize;
        (centre.saturating_sub(window)..=centre + window).all(|j| {
            s.clearance_at(&s.robot, j as f64 * s.dt)
                .is_ok_and(|c| c.min_distance(&qv) >= PASSABLE_POSE_M)
        })
    });
    let start = s.start_position();
    let appear_clear = (0..s.obstacles.len()).all(|k| {
        let m = s.motion_of(k);
        if m.appear <= 0.0 {
            return true;
        }
        let tau = (m.appear / s.duration).min(1.0);
        let x = start + (s.target - start) * (tau * tau * (3.0 - 2.0 * tau));
        pose(s, &x).is_some_and(|q| clearance_of(s, k, m.appear, &q) >= PASSABLE_APPEAR_M)
    });
    if poses_clear && vias_clear && appear_clear {
        Class::Passable
    } else {
        Class::Threat
    }
}

/// Obstacle `k`'s braking distance from the arm at row `j` (module doc), in m.
pub fn braking_distance(s: &Scenario, e: &Episode, k: usize, j: usize) -> f64 {
    let r = &e.rows[j];
    let h = s.dt;
    let accel = BRAKING_SHARE * s.controller.safety.joint_accel_max;
    let elbow = s.robot.links[0].length * r.qd[0].abs();
    let v_arm = elbow.max(r.v.norm());
    let v_obs = s.motion_of(k).motion.velocity(r.t).norm();
    let stop = r.qd.amax() / accel;
    let sigma = s.robot.jacobian(&r.q).singular_values().min();
    let escape = if sigma > 0.0 {
        v_obs * v_obs / (2.0 * accel * sigma)
    } else {
        f64::INFINITY
    };
    s.controller.safety.distance + (v_arm + v_obs) * (h + stop) + escape
}

/// Whose the run's contact was (module doc); `None` without contact.
fn contact(s: &Scenario, e: &Episode) -> Option<ContactKind> {
    let j = e.rows.iter().position(|r| r.contact)?;
    let r = &e.rows[j];
    let closest = (0..s.obstacles.len())
        .filter(|&k| s.motion_of(k).present(r.t))
        .map(|k| (k, clearance_of(s, k, r.t, &r.q)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)?;
    let m = s.motion_of(closest);
    if m.appear <= 0.0 {
        return Some(ContactKind::Other);
    }
    let ja = ((m.appear / s.dt).ceil() as usize).min(e.rows.len() - 1);
    let ra = &e.rows[ja];
    let on_arm = clearance_of(s, closest, ra.t, &ra.q) < braking_distance(s, e, closest, ja);
    Some(if on_arm {
        ContactKind::AppearedOnArm
    } else {
        ContactKind::Other
    })
}

/// Runs every scene of a moving fuzz in parallel on `threads` workers (`None`: one
/// per core), calling `progress` as each ends; the runs in scene order. The error says
/// why the pool could not start.
pub fn run_with_threads(
    settings: &FuzzSettings,
    threads: Option<usize>,
    progress: &(dyn Fn(&MovingRun) + Sync),
) -> Result<Vec<MovingRun>, String> {
    let (seed, filter) = (settings.seed, settings.filter);
    super::on_threads(threads, || {
        super::each(settings.count, |i| run_scene(seed, i, filter), progress)
    })
}

/// True when the run ended `outcome`.
pub fn ended(r: &MovingRun, outcome: Outcome) -> bool {
    r.run.outcome == SweepOutcome::Run(outcome)
}
