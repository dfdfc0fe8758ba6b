//! Scenario files: TOML, every key with its unit in its name, validated once.
//!
//! The schema (every key, unit and default) is in the README. Every problem is a
//! [`ScenarioError`] that names the file, the key and what is allowed; nothing here
//! panics on any input.

use crate::control::controller::ControllerSettings;
use crate::geometry::clearance::ArmClearance;
use crate::geometry::motion::{MovingScene, ObstacleMotion, ObstacleState, Prediction};
use crate::geometry::obstacle::Obstacle;
use crate::model::arm::Robot;
use crate::model::task::{Target, Task};
use crate::plan::cost::{CostKind, Objective};
use crate::sim::stress::StressSettings;
use nalgebra::{Point2, Vector2};
use validate::Cx;

mod chain;
mod chain_moving;
mod chain_run;
mod locate;
mod motion;

pub mod presets;
mod raw;
pub mod schema;
pub mod template;
mod validate;

pub use chain::{ChainScenario, N_LINK_RUNS, SINGULAR_START_M};
pub use chain_run::{ChainRun, CHAIN_BUILT_IN, NEEDS_TWO_LINKS};

/// The built-in scenarios, compiled into the binary: `(name, TOML text)`.
pub const BUILT_IN: [(&str, &str); 10] = [
    ("free", include_str!("../../assets/free.toml")),
    ("fig1a", include_str!("../../assets/fig1a.toml")),
    ("fig1b", include_str!("../../assets/fig1b.toml")),
    ("fig1c", include_str!("../../assets/fig1c.toml")),
    ("fig1d", include_str!("../../assets/fig1d.toml")),
    ("fig1e", include_str!("../../assets/fig1e.toml")),
    ("fig1f", include_str!("../../assets/fig1f.toml")),
    ("cross", include_str!("../../assets/cross.toml")),
    ("appear", include_str!("../../assets/appear.toml")),
    ("orbit", include_str!("../../assets/orbit.toml")),
];

/// The largest seed a scenario may give (`2^53`: every seed prints exactly in JSON).
pub const MAX_SEED: u64 = 1 << 53;

/// The longest horizon `N = T/h` a scenario may ask for. Each control sample runs
/// learning iterations over the whole horizon (O(N) each), so a run costs O(N²): at this
/// limit, minutes.
pub const MAX_SAMPLES: usize = 100_000;

/// The objective of the `default` preset (`controller.objective`): the least-effort
/// plan at the margin. It keeps the clear plan's safety (every planned sample clears
/// every obstacle by the margin, to 0.01 mm) and costs up to a quarter less effort
/// (`fig1e`), in tens of iterations; the `paper` preset keeps [`Objective::Clear`].
pub const DEFAULT_OBJECTIVE: Objective = Objective::Effort;

/// A scenario file that cannot be used, with the file, key and what is allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {}{message}", key_part(key))]
pub struct ScenarioError {
    /// The file (or built-in scenario) name.
    pub file: String,
    /// The offending key as a path (`obstacles[1].radius_m`), empty for the whole file.
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

/// `key: `, or nothing for the whole file.
fn key_part(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}

/// A via point of the task: the state wanted at a time before the end.
#[derive(Clone, Debug, PartialEq)]
pub struct Via {
    /// Time, in s (a multiple of `dt_s`).
    pub time: f64,
    /// Wanted end-effector position, in m.
    pub position: Point2<f64>,
    /// Wanted end-effector velocity, in m/s.
    pub velocity: Vector2<f64>,
}

/// The end-effector task of `samples` samples of `dt` (s): through `vias` at their
/// times, and at `goal` at rest at the last sample: the target points `z_ref` and the
/// task matrix `Φ` of eqs. 15–17.
pub fn task_through(
    vias: &[Via],
    dt: f64,
    samples: usize,
    goal: &Point2<f64>,
) -> Result<Task, crate::model::task::TaskError> {
    let mut targets: Vec<Target> = vias
        .iter()
        .map(|v| Target {
            sample: (v.time / dt).round() as usize,
            position: vec![v.position.x, v.position.y],
            velocity: vec![v.velocity.x, v.velocity.y],
        })
        .collect();
    targets.push(Target {
        sample: samples,
        position: vec![goal.x, goal.y],
        velocity: vec![0.0, 0.0],
    });
    Task::new(samples, 2, targets)
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name, used for output files.
    pub name: String,
    /// One line on what the scenario shows.
    pub description: String,
    /// Duration `T`, in s.
    pub duration: f64,
    /// Control sample and engine step `h`, in s.
    pub dt: f64,
    /// Number of samples `N = T/h`.
    pub samples: usize,
    /// When the plan over `duration` breaks a torque, joint or speed limit, run over the
    /// shortest horizon whose plan keeps half its margin inside the limits (`stretch`;
    /// the run layer finds it by bisection from the least duration: `stretched_to_s`).
    pub stretch: bool,
    /// Gravity along −y, in m/s² (0: a horizontal plane).
    pub gravity: f64,
    /// The true arm, simulated by the engine.
    pub robot: Robot,
    /// Per link, the torque limit of the joint that drives it, in N·m
    /// (`robot.links[i].torque_limit_nm`; `None`: no limit given). Hard: the engine's
    /// motor applies at most it (it saturates), and a limit below the holding torque at
    /// the target blocks the run before it moves.
    pub torque_limits: [Option<f64>; 2],
    /// Per link, the end stops `[lo, hi]` of the joint that drives it, in rad (its own
    /// angle: `q2` relative to link 1; `robot.links[i].joint_limits_rad`; `None`: none).
    pub joint_limits: [Option<[f64; 2]>; 2],
    /// Per link, the speed limit of the joint that drives it, in rad/s
    /// (`robot.links[i].velocity_limit_radps`; `None`: none). Checked and counted.
    pub velocity_limits: [Option<f64>; 2],
    /// Scale of the controller's estimated masses (1 = exact).
    pub mass_scale: f64,
    /// Scale of the controller's estimated inertias (1 = exact).
    pub inertia_scale: f64,
    /// Start joint angles, in rad (at rest).
    pub start_q: Vector2<f64>,
    /// Target end-effector position, reached at rest at `T`, in m.
    pub target: Point2<f64>,
    /// Via points before `T`.
    pub vias: Vec<Via>,
    /// Obstacles, in world coordinates, at their reference pose (the motion's `c₀`:
    /// `center_m`, or the first waypoint).
    pub obstacles: Vec<Obstacle>,
    /// Per obstacle, its motion and when it exists (`static`, always, by default).
    pub motions: Vec<ObstacleMotion>,
    /// Per obstacle read from the file, its centre as described there (`center_m`,
    /// the path placement, or the first waypoint): for a polygon the point its
    /// `vertices_m` are offsets from, not their mean. Obstacles added in code past the
    /// end of this list are described by [`Obstacle::center`].
    pub described_centers: Vec<Point2<f64>>,
    /// What the planner and the filter assume about the obstacles' future
    /// (`[controller] obstacle_prediction`).
    pub obstacle_prediction: Prediction,
    /// Controller gains and schedule.
    pub controller: ControllerSettings,
    /// Obstacle cost.
    pub cost: CostKind,
    /// What the planner optimises (`controller.objective`): the first clear plan, or
    /// the least effort at the margin.
    pub objective: Objective,
    /// Clearance margin of the whole-arm cost, in m.
    pub margin: f64,
    /// Edge width `σ` of the paper's potential, in m.
    pub paper_sigma: f64,
    /// Scale of the gradient step relative to eq. (25)'s bound (the bound is 2).
    pub step_scale: f64,
    /// Final position error within which the target counts as reached, in m.
    pub position_tolerance: f64,
    /// Final speed below which the arm counts as at rest, in m/s.
    pub speed_tolerance: f64,
    /// Time the controller keeps holding the goal after `T` before the outcome is
    /// judged, in s (a multiple of `dt`; 0: judged at `T`).
    pub hold: f64,
    /// Number of hold samples, `hold / dt`.
    pub hold_samples: usize,
    /// Sensor noise and torque disturbance.
    pub stress: StressSettings,
    /// Engine substeps per control sample (`[engine] substeps_per_sample`, count), see
    /// [`crate::sim::engine::Engine::with_substeps`].
    pub engine_substeps: usize,
    /// Learning across trials (`[learning]`, see the run layer's `trials` module).
    pub learning: Learning,
}

/// Most trials a scenario may ask for (`[learning] trials`, count).
pub const MAX_TRIALS: usize = 100;

/// The default learning gain `β` (dimensionless), the model-exact step; the same
/// number as the run layer's `trials::DEFAULT_GAIN`.
pub const DEFAULT_LEARNING_GAIN: f64 = 1.0;

/// `[learning]`: how often a scene is run and how strongly each trial's target errors
/// correct the next (the run layer's `trials` module).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Learning {
    /// Trials run (count, ≥ 1; 1: run once, no learning).
    pub trials: usize,
    /// The gain `β` of `ν_R ← ν_R + β (ΦG)† e` (dimensionless, in (0, 2)).
    pub gain: f64,
}

impl Default for Learning {
    fn default() -> Self {
        Learning {
            trials: 1,
            gain: DEFAULT_LEARNING_GAIN,
        }
    }
}

impl Scenario {
    /// The controller's estimated arm model (the true one with its scales applied).
    pub fn estimate(&self) -> Robot {
        self.robot.scaled(self.mass_scale, self.inertia_scale)
    }

    /// Whether some link gives a torque, joint or speed limit. Without any, every
    /// output is what it was before limits existed (no new CSV column or JSON key).
    pub fn has_limits(&self) -> bool {
        (0..2).any(|i| {
            self.torque_limits[i].is_some()
                || self.joint_limits[i].is_some()
                || self.velocity_limits[i].is_some()
        })
    }

    /// The start end-effector position, in m.
    pub fn start_position(&self) -> Point2<f64> {
        self.robot.tip(&self.start_q)
    }

    /// The task for a final target `goal` (at rest at `T`) and the via points.
    pub fn task_to(&self, goal: &Point2<f64>) -> Result<Task, crate::model::task::TaskError> {
        task_through(&self.vias, self.dt, self.samples, goal)
    }

    /// Parses and validates a scenario; `file` names it in errors. serde reads the
    /// file's shape (unknown keys, types, finite numbers, with key path, line and
    /// column); the checks here give the defaults and check ranges, reachability and
    /// geometry. An error of those checks gets the line and column of its key's value
    /// in the text, as the parser's errors do.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ScenarioError> {
        Self::read(file, text).map_err(|e| locate::located(e, text))
    }

    /// [`Scenario::from_toml`] before its error is given a line.
    fn read(file: &str, text: &str) -> Result<Self, ScenarioError> {
        let cx = Cx { file };
        let raw = raw::parse(file, text)?;
        let links = raw.robot.links.as_ref().map_or(2, Vec::len);
        if links != 2 {
            // Only the n-link dynamics reads these: check the arm, then refuse the run.
            ChainScenario::read(&cx, &raw)?;
            return Err(cx.err("robot.links", format!("{N_LINK_RUNS} ({links} given)")));
        }
        cx.no_joint_task(&raw.controller)?;
        let name = cx.name(&raw)?;
        let (duration, dt, samples) = cx.horizon(&raw)?;
        let gravity = cx.non_negative("gravity_mps2", raw.gravity_mps2, 0.0)?;
        let (robot, torque_limits) = cx.robot(&raw.robot)?;
        let start_q = cx.start_q(&raw)?;
        let (joint_limits, velocity_limits) = cx.link_limits(&raw.robot, &start_q)?;
        let target = cx.target(&raw, &robot, &start_q)?;
        let vias = cx.vias(&raw, &robot, &start_q, dt, duration)?;
        let (obstacles, motions, described_centers) =
            cx.obstacles(&raw, (robot.tip(&start_q), target))?;
        let obstacle_prediction = cx.prediction(&raw.controller)?;
        let (controller, cost, margin, paper_sigma, step_scale) =
            cx.controller(&raw.controller, dt)?;
        let objective = cx.objective(&raw.controller)?;
        let e = &raw.estimate;
        let mass_scale = cx.positive("estimate.mass_scale", e.mass_scale, 1.0)?;
        let inertia_scale = cx.positive("estimate.inertia_scale", e.inertia_scale, 1.0)?;
        let o = &raw.outcome;
        let position_tolerance =
            cx.positive("outcome.position_tolerance_m", o.position_tolerance_m, 1e-3)?;
        let speed_tolerance =
            cx.positive("outcome.speed_tolerance_mps", o.speed_tolerance_mps, 1e-2)?;
        let (hold, hold_samples) = cx.hold(o.hold_s, dt, samples)?;
        let stress = cx.stress(&raw)?;
        let engine_substeps = cx.engine_substeps(raw.engine.substeps_per_sample)?;
        let learning = cx.learning(&raw.learning)?;

        let scenario = Scenario {
            name,
            description: raw.description.unwrap_or_default(),
            duration,
            dt,
            samples,
            stretch: raw.stretch.unwrap_or(false),
            gravity,
            robot,
            torque_limits,
            joint_limits,
            velocity_limits,
            mass_scale,
            inertia_scale,
            start_q,
            target,
            vias,
            obstacles,
            motions,
            described_centers,
            obstacle_prediction,
            controller,
            cost,
            objective,
            margin,
            paper_sigma,
            step_scale,
            position_tolerance,
            speed_tolerance,
            hold,
            hold_samples,
            stress,
            engine_substeps,
            learning,
        };
        scenario.check(file)?;
        Ok(scenario)
    }

    /// True when some obstacle moves, appears or vanishes.
    pub fn has_moving_obstacles(&self) -> bool {
        self.motions.iter().any(ObstacleMotion::is_dynamic)
    }

    /// The true state of every obstacle at `t` (s).
    pub fn obstacle_states(&self, t: f64) -> Vec<ObstacleState> {
        self.obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| self.motion_of(k).state(&o.center(), t))
            .collect()
    }

    /// Where obstacle `k`'s described centre is at `t` (s), in m: the file's centre
    /// ([`Scenario::described_centers`]) moved by the motion, exactly the motion the
    /// file describes (the CSV's `o{i}_x, o{i}_y`, the viewer's tracks).
    pub fn described_position(&self, k: usize, t: f64) -> Point2<f64> {
        let c0 = self
            .described_centers
            .get(k)
            .copied()
            .unwrap_or_else(|| self.obstacles[k].center());
        c0 + self.motion_of(k).motion.offset(t)
    }

    /// Obstacle `k`'s motion (static for an obstacle added in code without one).
    pub fn motion_of(&self, k: usize) -> ObstacleMotion {
        self.motions.get(k).cloned().unwrap_or_default()
    }

    /// Obstacle `k` where it is at `t` (s), whether or not it exists then.
    pub fn obstacle_at(&self, k: usize, t: f64) -> Obstacle {
        self.obstacles[k].translated(&self.motion_of(k).motion.offset(t))
    }

    /// The clearance queries of `robot` against the obstacles as they are at `t` (s):
    /// the moving ones placed, those that do not exist then absent (static scenes: the
    /// obstacles as given, exactly).
    pub fn clearance_at(
        &self,
        robot: &Robot,
        t: f64,
    ) -> Result<ArmClearance, crate::geometry::clearance::GeometryError> {
        let mut clearance = ArmClearance::new(robot, &self.obstacles)?;
        if self.has_moving_obstacles() {
            clearance.make_movable();
            for (k, s) in self.obstacle_states(t).iter().enumerate() {
                if self.motion_of(k).is_dynamic() {
                    clearance.place(k, s.center, s.present);
                }
            }
        }
        Ok(clearance)
    }

    /// The moving scene the controller plans against, `None` for a static scene.
    pub fn moving_scene(&self) -> Option<MovingScene> {
        MovingScene::new(
            &self.obstacles,
            &self.motions,
            self.obstacle_prediction,
            self.dt,
        )
    }

    /// The text of the scenario file `file`, or one line, `FILE: why`, for a file that
    /// cannot be read or is not UTF-8 (the binary's and the Python binding's words).
    pub fn read_text(file: &str) -> Result<String, String> {
        std::fs::read_to_string(file).map_err(|e| {
            let why = if e.kind() == std::io::ErrorKind::InvalidData {
                "is not UTF-8 text; a scenario file is TOML in UTF-8".to_string()
            } else {
                format!("cannot read the file: {e}")
            };
            format!("{file}: {why}")
        })
    }

    /// The built-in scenario called `name`.
    pub fn built_in(name: &str) -> Option<Result<Self, ScenarioError>> {
        BUILT_IN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| Self::from_toml(&format!("{n}.toml"), text))
    }
}
