//! `trajred fuzz`: random but well-formed scenes, as a new user might write them, each
//! run end to end in the engine, in parallel.
//!
//! # A scene
//!
//! Scene `i` of a fuzz seeded with `S` draws every number from SplitMix64 seeded with
//! `s_i = mix(S ⊕ mix(i)) >> 11` ([`crate::report::sweep::run_seed`], 53 bits). It is
//! written as the text of a scenario file ([`scene`]), so `trajred fuzz --show i --seed S`
//! prints it again, byte for byte, and `trajred run` runs it. The text is parsed by
//! [`Scenario::from_toml`], the same entry point as any user's file, and run by
//! [`crate::run::run`]. A scene that the parser rejects is counted `rejected`
//! with the parser's one-line reason: the generator aims to write only well-formed
//! scenes, so a rejection is a bug of the generator (or of the parser). A scene whose
//! generation or run panics is counted `panicked`, with the panic's place and message
//! as its reason ([`crate::report::panics::catch`]): an internal error, which the other
//! scenes outlive.
//!
//! The arm is the default (Table I, link capsules of 1.5 cm), the controller the
//! default. With `U(a, b)` uniform, every draw redrawn until it meets the conditions in
//! brackets (at most [`MAX_DRAWS`] times):
//!
//! - start `q = (U(−π, π), ±U(0.35, π − 0.35))` rad, either elbow branch with equal
//!   odds (so `|sin q2| ≥ 0.34`);
//! - target at `S + d·(cos θ, sin θ)`, `d = U(0.05, 0.60)` m, `θ = U(−π, π)`
//!   [in reach on the start's elbow branch with `|sin q2| ≥ 0.2` there, and
//!   `|sin q2| ≥ 0.15` along the straight path (and via the via point, below), so
//!   neither the target nor the way to it is at the workspace edge];
//! - `T` a whole number of ms from 300 to 1500 (`dt_s` = 1 ms), gravity 9.81 m/s²
//!   or 0 with equal odds;
//! - with odds 1/3 a via point: at path fraction `f = U(0.3, 0.7)` and `U(−0.3, 0.3)·d`
//!   to the path's left, at time `clamp(f + U(−0.1, 0.1), 0.2, 0.8)·T` (at least 60
//!   samples from the start and the end, far beyond Remark 1's two), with a velocity
//!   of `U(0.3, 1.2)·1.5·d/T` (1.5 d/T is the peak speed of the least-norm motion) in
//!   the path's direction turned by `U(−0.6, 0.6)` rad;
//! - 1 to 3 obstacles, each shape (ball, cuboid, capsule, polygon) with equal odds,
//!   centred at path fraction `U(0.15, 0.95)` and `U(−0.10, 0.10)` m to the path's
//!   left: a ball of radius `U(0.02, 0.07)` m; a cuboid of half extents
//!   `U(0.015, 0.06)` m at angle `U(0, π)`; a capsule of half length `U(0.01, 0.06)` m
//!   and radius `U(0.01, 0.04)` m at angle `U(0, π)`; a polygon of 3 to 6 vertices at
//!   parameter angles `2πk/n + U(−0.4, 0.4)·π/n` on an ellipse of semi-axes
//!   `U(0.02, 0.06)` m turned by `U(0, π)` (an affine image of points on a circle in
//!   order: strictly convex and counter-clockwise) [clear of the arm at its start pose
//!   by at least [`START_CLEARANCE_M`]; in four scenes of five, drawn with those odds
//!   before the obstacles, also clear of the arm at the target and at the via point by
//!   as much, as a user would place obstacles to be avoided; the fifth scene's
//!   obstacles may block the target or the via point].
//!
//! Positions are written to 0.1 mm and angles to 0.1 mrad; every check above is made
//! on the written numbers. Obstacles may overlap each other or a via point (no check).
//!
//! # Determinism
//!
//! A scene and its run depend only on `S` and `i`, never on the thread that ran it;
//! runs are collected in scene order, so `fuzz.csv` is the same bytes between runs and
//! thread counts.

use crate::geometry::clearance::ArmClearance;
use crate::geometry::obstacle::{is_strictly_convex_ccw, Obstacle};
use crate::model::arm::{ElbowBranch, Robot};
use crate::report::panics::catch;
use crate::report::sweep::{self, Counts, Setting, SettingError, SweepOutcome};
use crate::rng::SplitMix64;
use crate::run::{self as episode, TrialCampaign, TrialRow};
use crate::scenario::{Scenario, MAX_SEED};
use nalgebra::{Point2, Vector2};
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};
use std::fmt::Write;
use std::time::Instant;

pub mod chain;
pub mod chain_limits;
pub mod chain_moving;
pub mod limits;
pub mod moving;

/// The number of scenes `trajred fuzz` runs unless `--count` says otherwise.
pub const DEFAULT_COUNT: usize = 200;

/// The most scenes one fuzz may run.
pub const MAX_COUNT: usize = 1_000_000;

/// Draws allowed for one quantity before the generator gives up on it (then a scene
/// keeps the obstacles it has; a motion that never passes its checks keeps its last
/// draw, and the parser then judges it).
pub const MAX_DRAWS: usize = 200;

/// The least clearance of the start arm from every generated obstacle, in m (twice
/// the whole-arm cost's default 1 cm margin).
pub const START_CLEARANCE_M: f64 = 0.02;

/// The whole-arm cost's margin the scenes run with (the scenario default
/// `controller.margin_m`), in m; the table counts via points whose arm pose lies within
/// it of an obstacle.
pub const MARGIN_M: f64 = 0.01;

/// Least `|sin q2|` of the arm at the target (away from the workspace edge).
const MIN_SIN_TARGET: f64 = 0.2;
/// Least `|sin q2|` of the arm along the straight path through the via point.
const MIN_SIN_PATH: f64 = 0.15;

/// The scenes of a fuzz.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FuzzSettings {
    /// Number of scenes (1 to [`MAX_COUNT`]).
    pub count: usize,
    /// Seed from which every scene's seed is derived (0 to 2⁵³).
    pub seed: u64,
    /// Whether the safety filter runs (`--no-filter` turns it off in every scene, so
    /// the filter-vs-no-filter property can be measured on the same scenes).
    pub filter: bool,
    /// Learning across trials, with model error and noise (`--trials`,
    /// `--model-error`, `--q-noise`; the default: one run of each scene as written).
    pub trials: TrialCampaign,
}

impl Default for FuzzSettings {
    /// [`DEFAULT_COUNT`] scenes, seed 0.
    fn default() -> Self {
        Self {
            count: DEFAULT_COUNT,
            seed: 0,
            filter: true,
            trials: TrialCampaign::default(),
        }
    }
}

impl FuzzSettings {
    /// Checks the settings; the error names the setting and what is allowed.
    pub fn check(&self) -> Result<(), SettingError> {
        if self.count == 0 || self.count > MAX_COUNT {
            let why = format!("{} must be from 1 to {MAX_COUNT}", self.count);
            return sweep::setting_error(Setting::Count, why);
        }
        if self.seed > MAX_SEED {
            let why = format!("{} must be at most {MAX_SEED}", self.seed);
            return sweep::setting_error(Setting::Seed, why);
        }
        let f = self.trials.model_error;
        if !(f.is_finite() && (0.0..1.0).contains(&f)) {
            let why = format!("{f} must be a fraction from 0 to below 1 (0.2: ±20 %)");
            return sweep::setting_error(Setting::ModelError, why);
        }
        if let Some(q) = self
            .trials
            .q_noise
            .filter(|q| !(q.is_finite() && *q >= 0.0))
        {
            let why = format!("{q} must be a finite number ≥ 0");
            return sweep::setting_error(Setting::QNoise, why);
        }
        sweep::check_trials(self.trials.learning.trials)
    }
}

/// What a scene holds, as the generator wrote it (known even when the parser rejects
/// the text).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneInfo {
    /// Index `i` of the scene in its fuzz.
    pub index: usize,
    /// The scene's own seed `s_i` (53 bits).
    pub seed: u64,
    /// `T`, in s.
    pub duration: f64,
    /// Distance from the start tip to the target, in m.
    pub distance: f64,
    /// Gravity along −y, in m/s².
    pub gravity: f64,
    /// True when the scene has a via point.
    pub via: bool,
    /// The obstacles' shapes, in file order.
    pub shapes: Vec<&'static str>,
    /// Clearance of the arm at the target (on the start's elbow branch) from every
    /// obstacle, in m (negative: overlapping).
    pub target_clearance: f64,
    /// Clearance of the arm at the via point from every obstacle, in m (NaN: no via
    /// point).
    pub via_clearance: f64,
}

impl SceneInfo {
    /// Scene `index` of seed `seed` before anything of it is known: every number NaN,
    /// no via point, no shapes.
    pub fn unknown(index: usize, seed: u64) -> Self {
        SceneInfo {
            index,
            seed,
            duration: f64::NAN,
            distance: f64::NAN,
            gravity: f64::NAN,
            via: false,
            shapes: Vec::new(),
            target_clearance: f64::NAN,
            via_clearance: f64::NAN,
        }
    }
}

/// A generated scene: what it holds, and its scenario file's text.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// What the scene holds.
    pub info: SceneInfo,
    /// The scenario file (TOML).
    pub text: String,
}

/// The seed of scene `index` of a fuzz seeded with `seed` (53 bits).
pub fn scene_seed(seed: u64, index: usize) -> u64 {
    sweep::run_seed(seed, index)
}

/// A number written to `decimals` places, and its value as the parser reads it.
pub(crate) fn fixed(x: f64, decimals: usize) -> (f64, String) {
    let text = format!("{x:.decimals$}");
    (text.parse().unwrap_or(x), text)
}

/// A point written to 0.1 mm, and the point as the parser reads it.
pub(crate) fn point(p: Point2<f64>) -> (Point2<f64>, String) {
    let (x, xs) = fixed(p.x, 4);
    let (y, ys) = fixed(p.y, 4);
    (Point2::new(x, y), format!("[{xs}, {ys}]"))
}

/// The start, target, timing and via point of a scene.
struct Motion {
    q: Vector2<f64>,
    q_text: String,
    /// The arm at the target, on the start's elbow branch.
    target_q: Vector2<f64>,
    /// The arm at the via point, on the start's elbow branch.
    via_q: Option<Vector2<f64>>,
    start: Point2<f64>,
    target: Point2<f64>,
    target_text: String,
    heading: f64,
    distance: f64,
    duration_ms: u64,
    gravity: bool,
    via: Option<ViaDraw>,
}

/// A drawn via point: its time (ms), position (as the parser reads it) and text.
struct ViaDraw {
    time_ms: u64,
    at: Point2<f64>,
    at_text: String,
    velocity_text: String,
}

impl Motion {
    /// Unit vector along the straight path and the unit normal to its left.
    fn frame(&self) -> (Vector2<f64>, Vector2<f64>) {
        let e = (self.target - self.start) / (self.target - self.start).norm();
        (e, Vector2::new(-e.y, e.x))
    }
}

/// True when every point of the polyline through `points` (24 steps per leg) is in
/// reach on `branch` with `|sin q2| ≥ MIN_SIN_PATH`.
fn path_clear_of_edge(robot: &Robot, branch: ElbowBranch, q1: f64, points: &[Point2<f64>]) -> bool {
    points.windows(2).all(|w| {
        (0..=24).all(|k| {
            let x = w[0] + (w[1] - w[0]) * (k as f64 / 24.0);
            robot
                .inverse_kinematics(&x, branch, q1)
                .is_some_and(|q| q[1].sin().abs() >= MIN_SIN_PATH)
        })
    })
}

/// Draws the start pose, the target, `T`, gravity and the via point (module doc),
/// until they pass the checks or [`MAX_DRAWS`] draws were made.
fn draw_motion(rng: &mut SplitMix64, robot: &Robot) -> Motion {
    let (mut motion, mut ok) = draw_motion_once(rng, robot);
    for _ in 1..MAX_DRAWS {
        if ok {
            break;
        }
        (motion, ok) = draw_motion_once(rng, robot);
    }
    motion
}

/// One draw of a motion, and whether it passes the checks of the module doc.
fn draw_motion_once(rng: &mut SplitMix64, robot: &Robot) -> (Motion, bool) {
    let sign = if rng.uniform(0.0, 1.0) < 0.5 {
        1.0
    } else {
        -1.0
    };
    let (q1, q1s) = fixed(rng.uniform(-PI, PI), 4);
    let (q2, q2s) = fixed(sign * rng.uniform(0.35, PI - 0.35), 4);
    let q = Vector2::new(q1, q2);
    let start = robot.tip(&q);
    let distance = rng.uniform(0.05, 0.60);
    let heading = rng.uniform(-PI, PI);
    let (target, target_text) =
        point(start + distance * Vector2::new(heading.cos(), heading.sin()));
    let duration_ms = 300 + rng.next_u64() % 1201;
    let gravity = rng.uniform(0.0, 1.0) < 0.5;
    let mut motion = Motion {
        q,
        q_text: format!("[{q1s}, {q2s}]"),
        target_q: q,
        via_q: None,
        start,
        target,
        target_text,
        heading,
        distance: (target - start).norm(),
        duration_ms,
        gravity,
        via: None,
    };
    let mut path = vec![start, target];
    if rng.uniform(0.0, 3.0) < 1.0 {
        let (e, n) = motion.frame();
        let f = rng.uniform(0.3, 0.7);
        let offset = rng.uniform(-0.3, 0.3) * motion.distance;
        let (at, at_text) = point(start + f * (target - start) + offset * n);
        let tf = (f + rng.uniform(-0.1, 0.1)).clamp(0.2, 0.8);
        let time_ms = (tf * duration_ms as f64).round() as u64;
        let speed = rng.uniform(0.3, 1.2) * 1.5 * motion.distance / (duration_ms as f64 * 1e-3);
        let turn = rng.uniform(-0.6, 0.6);
        let dir = nalgebra::Rotation2::new(turn) * e;
        let (_, v_text) = point(Point2::from(speed * dir));
        motion.via = Some(ViaDraw {
            time_ms,
            at,
            at_text,
            velocity_text: v_text,
        });
        path.insert(1, at);
    }
    let branch = ElbowBranch::of(&q);
    let target_q = robot.inverse_kinematics(&target, branch, q1);
    let ok = target_q.is_some_and(|qt| qt[1].sin().abs() >= MIN_SIN_TARGET)
        && path_clear_of_edge(robot, branch, q1, &path);
    motion.target_q = target_q.unwrap_or(q);
    motion.via_q = motion
        .via
        .as_ref()
        .and_then(|v| robot.inverse_kinematics(&v.at, branch, q1));
    (motion, ok)
}

/// One obstacle as written (its TOML lines after `shape`) and as the parser builds it.
struct DrawnObstacle {
    shape: &'static str,
    lines: Vec<String>,
    obstacle: Obstacle,
}

/// Draws one obstacle centred at `center` (module doc).
fn draw_shape(rng: &mut SplitMix64, center: Point2<f64>) -> Option<DrawnObstacle> {
    let (center, center_text) = point(center);
    let mut lines = vec![format!("center_m = {center_text}")];
    let (shape, obstacle) = match rng.next_u64() % 4 {
        0 => {
            let (r, rs) = fixed(rng.uniform(0.02, 0.07), 4);
            lines.push(format!("radius_m = {rs}"));
            ("ball", Obstacle::Ball { center, radius: r })
        }
        1 => {
            let (hx, hxs) = fixed(rng.uniform(0.015, 0.06), 4);
            let (hy, hys) = fixed(rng.uniform(0.015, 0.06), 4);
            let (angle, angle_text) = fixed(rng.uniform(0.0, PI), 4);
            lines.push(format!("half_extents_m = [{hxs}, {hys}]"));
            lines.push(format!("angle_rad = {angle_text}"));
            let half_extents = Vector2::new(hx, hy);
            (
                "cuboid",
                Obstacle::Cuboid {
                    center,
                    half_extents,
                    angle,
                },
            )
        }
        2 => {
            let (half, half_text) = fixed(rng.uniform(0.01, 0.06), 4);
            let (radius, rs) = fixed(rng.uniform(0.01, 0.04), 4);
            let (angle, angle_text) = fixed(rng.uniform(0.0, PI), 4);
            lines.push(format!("half_length_m = {half_text}"));
            lines.push(format!("radius_m = {rs}"));
            lines.push(format!("angle_rad = {angle_text}"));
            // As the parser builds it.
            let axis = half * Vector2::new(angle.cos(), angle.sin());
            let (a, b) = (center - axis, center + axis);
            ("capsule", Obstacle::Capsule { a, b, radius })
        }
        _ => {
            let n = 3 + (rng.next_u64() % 4) as usize;
            let (a, b) = (rng.uniform(0.02, 0.06), rng.uniform(0.02, 0.06));
            let turn = nalgebra::Rotation2::new(rng.uniform(0.0, PI));
            let phase = rng.uniform(0.0, TAU);
            let mut offsets = Vec::with_capacity(n);
            let mut vertices = Vec::with_capacity(n);
            for k in 0..n {
                let step = TAU / n as f64;
                let t = phase + step * k as f64 + rng.uniform(-0.2, 0.2) * step;
                let (p, text) = point(Point2::from(turn * Vector2::new(a * t.cos(), b * t.sin())));
                offsets.push(text);
                vertices.push(center + p.coords);
            }
            if !is_strictly_convex_ccw(&vertices) {
                return None;
            }
            lines.push(format!("vertices_m = [{}]", offsets.join(", ")));
            ("polygon", Obstacle::Polygon { vertices })
        }
    };
    Some(DrawnObstacle {
        shape,
        lines,
        obstacle,
    })
}

/// Draws 1 to 3 obstacles near the path, each clear of the start arm by
/// [`START_CLEARANCE_M`], and in four scenes of five also of the arm at the target and
/// at the via point.
fn draw_obstacles(rng: &mut SplitMix64, robot: &Robot, motion: &Motion) -> Vec<DrawnObstacle> {
    let count = 1 + (rng.next_u64() % 3) as usize;
    let keep_clear = rng.uniform(0.0, 5.0) < 4.0;
    let (_, n) = motion.frame();
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        for _ in 0..MAX_DRAWS {
            let f = rng.uniform(0.15, 0.95);
            let o = rng.uniform(-0.10, 0.10);
            let center = motion.start + f * (motion.target - motion.start) + o * n;
            let Some(d) = draw_shape(rng, center) else {
                continue;
            };
            let clear = ArmClearance::new(robot, std::slice::from_ref(&d.obstacle))
                .map(|c| {
                    let clear = |q: &Vector2<f64>| c.min_distance(q) >= START_CLEARANCE_M;
                    clear(&motion.q)
                        && (!keep_clear
                            || (clear(&motion.target_q) && motion.via_q.as_ref().is_none_or(clear)))
                })
                .unwrap_or(false);
            if clear {
                out.push(d);
                break;
            }
        }
    }
    out
}

/// Scene `index` of a fuzz seeded with `seed`: what it holds and its scenario file.
/// The same arguments give the same text, byte for byte.
pub fn scene(seed: u64, index: usize) -> Scene {
    scene_flagged(seed, index, "")
}

/// [`scene`], its head naming the fuzz by its flags `flag` (e.g. ` --limits`).
pub(crate) fn scene_flagged(seed: u64, index: usize, flag: &str) -> Scene {
    let s = scene_seed(seed, index);
    let mut rng = SplitMix64::new(s);
    let robot = Robot::default();
    let motion = draw_motion(&mut rng, &robot);
    let obstacles = draw_obstacles(&mut rng, &robot, &motion);
    let mut t = head(seed, index, flag, &motion);
    for d in &obstacles {
        let _ = writeln!(t, "\n[[obstacles]]\nshape = \"{}\"", d.shape);
        for l in &d.lines {
            let _ = writeln!(t, "{l}");
        }
    }
    let all: Vec<Obstacle> = obstacles.iter().map(|d| d.obstacle.clone()).collect();
    let shapes = obstacles.iter().map(|d| d.shape).collect();
    Scene {
        info: info_of(&robot, seed, index, &motion, &all, shapes),
        text: t,
    }
}

/// The head of scene `index`'s file, up to its obstacles: the comment naming the
/// command that prints it (`flag`: the fuzz's flags after `fuzz`, e.g. ` --moving`),
/// name, `T`, gravity, start, target and via point.
fn head(seed: u64, index: usize, flag: &str, motion: &Motion) -> String {
    let s = scene_seed(seed, index);
    let gravity = if motion.gravity { 9.81 } else { 0.0 };
    let duration = motion.duration_ms as f64 / 1000.0;
    let name = format!("fuzz{}-{seed}-{index}", flag.replace(" --", "-"));
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Scene {index} of `trajred fuzz{flag} --seed {seed}` (scene seed {s}); \
         `trajred fuzz{flag} --show {index} --seed {seed}` prints it, `trajred run FILE` runs it."
    );
    let _ = writeln!(t, "name = \"{name}\"");
    let _ = writeln!(
        t,
        "description = \"random scene {index} of trajred fuzz{flag} --seed {seed}\""
    );
    let _ = writeln!(t, "duration_s = {duration:.3}");
    let _ = writeln!(t, "gravity_mps2 = {gravity}\n");
    let branch = if motion.q[1] > 0.0 {
        "positive"
    } else {
        "negative"
    };
    let _ = writeln!(t, "[start]\n# elbow branch: {branch} (sign of sin q2)");
    let _ = writeln!(t, "q_rad = {}\n", motion.q_text);
    let _ = writeln!(
        t,
        "[target]\n# {:.4} m from the start's tip, heading {:.1}°",
        motion.distance,
        motion.heading.to_degrees()
    );
    let _ = writeln!(t, "position_m = {}", motion.target_text);
    if let Some(v) = &motion.via {
        let _ = writeln!(
            t,
            "\n[[via]]\ntime_s = {:.3}\nposition_m = {}\nvelocity_mps = {}",
            v.time_ms as f64 / 1000.0,
            v.at_text,
            v.velocity_text
        );
    }
    t
}

/// What scene `index` holds: its motion and the obstacles `all` (as at `t = 0`) with
/// their `shapes`.
fn info_of(
    robot: &Robot,
    seed: u64,
    index: usize,
    motion: &Motion,
    all: &[Obstacle],
    shapes: Vec<&'static str>,
) -> SceneInfo {
    let clearance_at = |q: Option<Vector2<f64>>| match (q, ArmClearance::new(robot, all)) {
        (Some(q), Ok(c)) => c.min_distance(&q),
        _ => f64::NAN,
    };
    SceneInfo {
        target_clearance: clearance_at(Some(motion.target_q)),
        via_clearance: clearance_at(motion.via_q),
        index,
        seed: scene_seed(seed, index),
        duration: motion.duration_ms as f64 / 1000.0,
        distance: motion.distance,
        gravity: if motion.gravity { 9.81 } else { 0.0 },
        via: motion.via.is_some(),
        shapes,
    }
}

/// The result of one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct FuzzRun {
    /// What the scene holds.
    pub scene: SceneInfo,
    /// How it ended (`rejected`: the parser refused its text).
    pub outcome: SweepOutcome,
    /// Why, in words ([`sweep::reason`]), or the parser's one-line error.
    pub reason: String,
    /// Final distance to the target, in m (NaN when not run).
    pub final_error: f64,
    /// Final end-effector speed, in m/s (NaN when not run).
    pub final_speed: f64,
    /// Smallest arm–obstacle clearance over the run, in m (NaN when not run).
    pub min_clearance: f64,
    /// Smallest whole-arm clearance of the last plan followed, in m (NaN when not run).
    pub plan_min_clearance: f64,
    /// Rows with an engine contact.
    pub contact_steps: usize,
    /// Rows where the safety filter changed the command.
    pub filter_interventions: usize,
    /// Largest |torque| of either joint, in N·m (NaN when not run).
    pub peak_torque: f64,
    /// Largest distance between the plan and the arm, in m (NaN when not run).
    pub peak_tracking_error: f64,
    /// New motions the hold gave the arm.
    pub replans: usize,
    /// Smallest `|sin q2|` of the arm over the run (0: the elbow singularity, where
    /// operational space control needs unbounded torque; NaN when not run).
    pub min_abs_sin_q2: f64,
    /// One row per trial when the scene learned across trials (empty otherwise); the
    /// other fields are the last trial's.
    pub trials: Vec<TrialRow>,
    /// Wall time of the scene, in s (not deterministic; kept out of `fuzz.csv`).
    pub wall: f64,
}

impl FuzzRun {
    /// True when the scene ran in the engine (it was not rejected, and set-up worked).
    pub fn started(&self) -> bool {
        matches!(self.outcome, SweepOutcome::Run(_))
    }

    /// A run of the scene `scene` that ended as `outcome` before any number was
    /// measured.
    pub(crate) fn not_run(scene: SceneInfo, outcome: SweepOutcome, reason: String) -> Self {
        Self {
            scene,
            outcome,
            reason,
            final_error: f64::NAN,
            final_speed: f64::NAN,
            min_clearance: f64::NAN,
            plan_min_clearance: f64::NAN,
            contact_steps: 0,
            filter_interventions: 0,
            peak_torque: f64::NAN,
            peak_tracking_error: f64::NAN,
            replans: 0,
            min_abs_sin_q2: f64::NAN,
            trials: Vec::new(),
            wall: 0.0,
        }
    }
}

/// Generates, parses and runs scene `index` of a fuzz seeded with `seed`; a panic in
/// any of it ends the scene as `panicked`.
pub fn run_scene(seed: u64, index: usize) -> FuzzRun {
    let settings = FuzzSettings {
        seed,
        ..FuzzSettings::default()
    };
    run_scene_with(&settings, index)
}

/// [`run_scene`] of a fuzz with `settings` (the filter on or off, the trials).
pub fn run_scene_with(settings: &FuzzSettings, index: usize) -> FuzzRun {
    let seed = settings.seed;
    guarded(
        seed,
        index,
        || {
            let scene = scene(seed, index);
            let file = format!("fuzz-{seed}-{index}.toml");
            run_text(scene.info, &scene.text, &file, settings, index, |_, _| ()).0
        },
        || scene(seed, index).info,
    )
}

/// Runs `body`, timed, a panic in it ending scene `index` as `panicked` with what
/// `info` says it holds (when that does not panic too).
pub(crate) fn guarded<R: From<FuzzRun> + AsMut<FuzzRun>>(
    seed: u64,
    index: usize,
    body: impl FnOnce() -> R,
    info: impl FnOnce() -> SceneInfo,
) -> R {
    let clock = Instant::now();
    let mut run = catch(body).unwrap_or_else(|p| {
        let info =
            catch(info).unwrap_or_else(|_| SceneInfo::unknown(index, scene_seed(seed, index)));
        R::from(FuzzRun::not_run(info, SweepOutcome::Panicked, p.message))
    });
    run.as_mut().wall = clock.elapsed().as_secs_f64();
    run
}

impl AsMut<FuzzRun> for FuzzRun {
    fn as_mut(&mut self) -> &mut FuzzRun {
        self
    }
}

/// Parses the text of scene `info` (as file `file`) and runs it as run `index` of a
/// fuzz with `settings` (the safety filter on or off, the trials, model error and
/// noise); `inspect` sees the scenario and the (last trial's) episode of a run that was
/// set up (its answer is `None` otherwise).
pub(crate) fn run_text<X>(
    info: SceneInfo,
    text: &str,
    file: &str,
    settings: &FuzzSettings,
    index: usize,
    inspect: impl FnOnce(&Scenario, &episode::Episode) -> X,
) -> (FuzzRun, Option<X>) {
    let filter = settings.filter;
    let mut run = FuzzRun::not_run(info, SweepOutcome::Rejected, String::new());
    let mut seen = None;
    match Scenario::from_toml(file, text).map(|mut s| {
        s.controller.safety.enabled &= filter;
        s
    }) {
        Err(e) => {
            run.reason = sweep::rejection(&e);
        }
        Ok(s) => match settings.trials.run(&s, index) {
            Err(e) => {
                run.outcome = SweepOutcome::Failed;
                run.reason = e.to_string();
            }
            Ok((e, trials)) => {
                run.trials = trials.unwrap_or_default();
                run.outcome = SweepOutcome::Run(e.outcome);
                run.reason = sweep::reason(&s, &e);
                run.final_error = e.final_error;
                run.final_speed = e.final_speed;
                run.min_clearance = e.min_clearance;
                run.plan_min_clearance = e.plan_min_clearance;
                run.contact_steps = e.contact_steps;
                run.filter_interventions = e.filter_interventions;
                run.peak_torque = e.peak_torque;
                run.peak_tracking_error = e.peak_tracking_error;
                run.replans = e.replans;
                run.min_abs_sin_q2 = e
                    .rows
                    .iter()
                    .map(|r| r.q[1].sin().abs())
                    .fold(f64::INFINITY, f64::min);
                seen = Some(inspect(&s, &e));
            }
        },
    }
    (run, seen)
}

/// Runs every scene of a fuzz in parallel on rayon's current thread pool, calling
/// `progress` as each ends (from its worker thread, in no set order). Returns the runs
/// in scene order.
pub fn run(settings: &FuzzSettings, progress: &(dyn Fn(&FuzzRun) + Sync)) -> Vec<FuzzRun> {
    each(settings.count, |i| run_scene_with(settings, i), progress)
}

/// `scene(i)` for `i` in `0..count`, in parallel on rayon's current thread pool,
/// calling `progress` as each ends; the results in scene order.
pub(crate) fn each<R: Send>(
    count: usize,
    scene: impl Fn(usize) -> R + Sync,
    progress: &(dyn Fn(&R) + Sync),
) -> Vec<R> {
    (0..count)
        .into_par_iter()
        .map(|i| {
            let r = scene(i);
            progress(&r);
            r
        })
        .collect()
}

/// [`run`] on a pool of `threads` workers (`None`: rayon's default, one per core).
/// The error says why the pool could not start.
pub fn run_with_threads(
    settings: &FuzzSettings,
    threads: Option<usize>,
    progress: &(dyn Fn(&FuzzRun) + Sync),
) -> Result<Vec<FuzzRun>, String> {
    on_threads(threads, || run(settings, progress))
}

/// `f` on a pool of `threads` workers (`None`: rayon's default, one per core). The
/// error says why the pool could not start.
pub(crate) fn on_threads<R: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> R + Send,
) -> Result<R, String> {
    match threads {
        None => Ok(f()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("cannot start {n} threads: {e}"))
            .map(|pool| pool.install(f)),
    }
}

/// The counts of fuzz runs by how they ended.
pub fn counts<'a>(runs: impl IntoIterator<Item = &'a FuzzRun>) -> Counts {
    let mut c = Counts::default();
    for r in runs {
        c.count(r.outcome, r.contact_steps, r.filter_interventions);
    }
    c
}
