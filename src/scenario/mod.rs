//! Scenario files: TOML, every key with its unit in its name, validated once.
//!
//! The schema (every key, unit and default) is in the README. Every problem is a
//! [`ScenarioError`] that names the file, the key and what is allowed; nothing here
//! panics on any input.

use crate::control::controller::ControllerSettings;
use crate::control::safety::SafetySettings;
use crate::geometry::clearance::ArmClearance;
use crate::geometry::obstacle::{is_strictly_convex_ccw, Obstacle};
use crate::model::arm::{ElbowBranch, Link, Robot};
use crate::model::task::{Target, Task};
use crate::plan::cost::CostKind;
use crate::sim::stress::StressSettings;
use nalgebra::{Point2, Vector2};
use toml::{Table, Value};

/// The built-in scenarios, compiled into the binary: `(name, TOML text)`.
pub const BUILT_IN: [(&str, &str); 7] = [
    ("free", include_str!("../../assets/free.toml")),
    ("fig1a", include_str!("../../assets/fig1a.toml")),
    ("fig1b", include_str!("../../assets/fig1b.toml")),
    ("fig1c", include_str!("../../assets/fig1c.toml")),
    ("fig1d", include_str!("../../assets/fig1d.toml")),
    ("fig1e", include_str!("../../assets/fig1e.toml")),
    ("fig1f", include_str!("../../assets/fig1f.toml")),
];

/// The largest seed a scenario may give (`2^53`: every seed prints exactly in JSON).
pub const MAX_SEED: u64 = 1 << 53;

/// The longest horizon `N = T/h` a scenario may ask for. Each control sample runs
/// learning iterations over the whole horizon (O(N) each), so a run costs O(N²): at this
/// limit, minutes.
pub const MAX_SAMPLES: usize = 100_000;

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
    /// Gravity along −y, in m/s² (0: a horizontal plane).
    pub gravity: f64,
    /// The true arm, simulated by the engine.
    pub robot: Robot,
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
    /// Obstacles, in world coordinates.
    pub obstacles: Vec<Obstacle>,
    /// Controller gains and schedule.
    pub controller: ControllerSettings,
    /// Obstacle cost.
    pub cost: CostKind,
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
}

impl Scenario {
    /// The controller's estimated arm model (the true one with its scales applied).
    pub fn estimate(&self) -> Robot {
        self.robot.scaled(self.mass_scale, self.inertia_scale)
    }

    /// The start end-effector position, in m.
    pub fn start_position(&self) -> Point2<f64> {
        self.robot.tip(&self.start_q)
    }

    /// The task for a final target `goal` (at rest at `T`) and the via points.
    pub fn task_to(&self, goal: &Point2<f64>) -> Result<Task, crate::model::task::TaskError> {
        let mut targets: Vec<Target> = self
            .vias
            .iter()
            .map(|v| Target {
                sample: (v.time / self.dt).round() as usize,
                position: vec![v.position.x, v.position.y],
                velocity: vec![v.velocity.x, v.velocity.y],
            })
            .collect();
        targets.push(Target {
            sample: self.samples,
            position: vec![goal.x, goal.y],
            velocity: vec![0.0, 0.0],
        });
        Task::new(self.samples, 2, targets)
    }

    /// Parses and validates a scenario; `file` names it in errors.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ScenarioError> {
        let cx = Cx { file };
        let root: Table = text.parse::<Table>().map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let msg = e.message().replace('\n', " ");
            cx.err(
                "",
                match line {
                    Some(l) => format!("TOML syntax error at line {l}: {msg}"),
                    None => format!("TOML syntax error: {msg}"),
                },
            )
        })?;
        if root.is_empty() {
            return Err(cx.err(
                "",
                "the file is empty; a scenario needs at least `[target]`",
            ));
        }
        cx.keys(
            &root,
            "",
            &[
                "name",
                "description",
                "duration_s",
                "dt_s",
                "gravity_mps2",
                "robot",
                "start",
                "target",
                "via",
                "obstacles",
                "controller",
                "estimate",
                "outcome",
                "stress",
            ],
        )?;
        let stem = file
            .rsplit(['/', '\\'])
            .next()
            .unwrap_or(file)
            .trim_end_matches(".toml")
            .to_string();
        let name = cx.string(&root, "", "name")?.unwrap_or(stem);
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(cx.err(
                "name",
                "must be non-empty ASCII letters, digits, '_' or '-'",
            ));
        }
        let description = cx.string(&root, "", "description")?.unwrap_or_default();
        let duration = cx.positive(&root, "", "duration_s", 0.6)?;
        let dt = cx.positive(&root, "", "dt_s", 0.001)?;
        let ratio = duration / dt;
        let samples = ratio.round();
        if (ratio - samples).abs() > 1e-6 * ratio.max(1.0) || samples < 1.0 {
            return Err(cx.err(
                "duration_s",
                format!("{duration} s is not a whole multiple of dt_s = {dt} s"),
            ));
        }
        if samples > MAX_SAMPLES as f64 {
            return Err(cx.err(
                "duration_s",
                format!(
                    "{samples} samples; at most {MAX_SAMPLES} (duration_s / dt_s) are allowed, \
                     since every control sample runs learning iterations over the whole horizon"
                ),
            ));
        }
        let samples = samples as usize;
        let gravity = cx.non_negative(&root, "", "gravity_mps2", 0.0)?;

        let robot = cx.robot(root.get("robot"))?;
        let start = cx.table(&root, "start")?;
        let start_q = match start {
            Some(t) => {
                cx.keys(t, "start", &["q_rad"])?;
                cx.vec2(t, "start", "q_rad")?
            }
            None => None,
        }
        .unwrap_or(Vector2::new(
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_2,
        ));
        if start_q[1].sin().abs() < 1e-3 {
            return Err(cx.err(
                "start.q_rad",
                "the start is at a kinematic singularity (q2 = 0 or π); operational space \
                 control needs sin(q2) ≠ 0",
            ));
        }
        let start_tip = robot.tip(&start_q);

        let target_table = cx
            .table(&root, "target")?
            .ok_or_else(|| cx.err("target", "missing; give `offset_m` or `position_m`"))?;
        cx.keys(target_table, "target", &["offset_m", "position_m"])?;
        let target = match (
            cx.vec2(target_table, "target", "offset_m")?,
            cx.vec2(target_table, "target", "position_m")?,
        ) {
            (Some(o), None) => start_tip + o,
            (None, Some(p)) => Point2::from(p),
            (None, None) => return Err(cx.err("target", "give one of `offset_m` or `position_m`")),
            (Some(_), Some(_)) => {
                return Err(cx.err("target", "give `offset_m` or `position_m`, not both"))
            }
        };
        let branch = ElbowBranch::of(&start_q);
        let target_q = robot
            .inverse_kinematics(&target, branch, start_q[0])
            .ok_or_else(|| {
                cx.err(
                    "target",
                    format!(
                        "({}, {}) m is out of the arm's reach ({:.3} m to {:.3} m from the base)",
                        target.x,
                        target.y,
                        (robot.links[0].length - robot.links[1].length).abs(),
                        robot.reach()
                    ),
                )
            })?;
        if target_q[1].sin().abs() < 1e-3 {
            return Err(cx.err(
                "target",
                "the target is at the edge of the workspace (a kinematic singularity)",
            ));
        }

        let mut vias = Vec::new();
        if let Some(v) = root.get("via") {
            let list = v
                .as_array()
                .ok_or_else(|| cx.err("via", "must be an array of tables `[[via]]`"))?;
            for (i, item) in list.iter().enumerate() {
                let key = format!("via[{i}]");
                let t = item
                    .as_table()
                    .ok_or_else(|| cx.err(&key, "must be a table"))?;
                cx.keys(t, &key, &["time_s", "position_m", "velocity_mps"])?;
                let time = cx.positive_required(t, &key, "time_s")?;
                let position = cx
                    .vec2(t, &key, "position_m")?
                    .ok_or_else(|| cx.err(&format!("{key}.position_m"), "missing"))?;
                let velocity = cx.vec2(t, &key, "velocity_mps")?.unwrap_or_default();
                let ratio = time / dt;
                if (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) || time >= duration {
                    return Err(cx.err(
                        &format!("{key}.time_s"),
                        format!(
                            "{time} s must be a multiple of dt_s = {dt} s and before duration_s"
                        ),
                    ));
                }
                if robot
                    .inverse_kinematics(&Point2::from(position), branch, start_q[0])
                    .is_none()
                {
                    return Err(cx.err(&format!("{key}.position_m"), "out of the arm's reach"));
                }
                vias.push(Via {
                    time,
                    position: Point2::from(position),
                    velocity,
                });
            }
            vias.sort_by(|a, b| a.time.total_cmp(&b.time));
        }

        let path = (start_tip, target);
        let mut obstacles = Vec::new();
        if let Some(v) = root.get("obstacles") {
            let list = v
                .as_array()
                .ok_or_else(|| cx.err("obstacles", "must be an array of tables `[[obstacles]]`"))?;
            for (i, item) in list.iter().enumerate() {
                obstacles.push(cx.obstacle(i, item, path)?);
            }
        }

        let (controller, cost, margin, paper_sigma, step_scale) =
            cx.controller(root.get("controller"))?;
        let (mass_scale, inertia_scale) = match cx.table(&root, "estimate")? {
            Some(t) => {
                cx.keys(t, "estimate", &["mass_scale", "inertia_scale"])?;
                (
                    cx.positive(t, "estimate", "mass_scale", 1.0)?,
                    cx.positive(t, "estimate", "inertia_scale", 1.0)?,
                )
            }
            None => (1.0, 1.0),
        };
        let (position_tolerance, speed_tolerance, hold) = match cx.table(&root, "outcome")? {
            Some(t) => {
                cx.keys(
                    t,
                    "outcome",
                    &["position_tolerance_m", "speed_tolerance_mps", "hold_s"],
                )?;
                (
                    cx.positive(t, "outcome", "position_tolerance_m", 1e-3)?,
                    cx.positive(t, "outcome", "speed_tolerance_mps", 1e-2)?,
                    cx.non_negative(t, "outcome", "hold_s", 0.0)?,
                )
            }
            None => (1e-3, 1e-2, 0.0),
        };
        let hold_ratio = hold / dt;
        if (hold_ratio - hold_ratio.round()).abs() > 1e-6 * hold_ratio.max(1.0)
            || samples as f64 + hold_ratio.round() > 1.0e6
        {
            return Err(cx.err(
                "outcome.hold_s",
                format!(
                    "{hold} s must be a whole multiple of dt_s = {dt} s, with at most 1000000 \
                     samples in all (duration_s + hold_s)"
                ),
            ));
        }
        let hold_samples = hold_ratio.round() as usize;
        let stress = cx.stress(root.get("stress"))?;

        let scenario = Scenario {
            name,
            description,
            duration,
            dt,
            samples,
            gravity,
            robot,
            mass_scale,
            inertia_scale,
            start_q,
            target,
            vias,
            obstacles,
            controller,
            cost,
            margin,
            paper_sigma,
            step_scale,
            position_tolerance,
            speed_tolerance,
            hold,
            hold_samples,
            stress,
        };
        scenario.check(file)?;
        Ok(scenario)
    }

    /// The checks of a whole scenario, after its keys were read: the safety filter's
    /// settings against `dt`, the obstacle geometry, an arm start pose clear of every
    /// obstacle, and trajectory redundancy of the task. [`Scenario::from_toml`] runs
    /// them; a scenario changed in code (the sweep adds an obstacle) runs them again.
    /// `file` names the scenario in errors.
    pub fn check(&self, file: &str) -> Result<(), ScenarioError> {
        let cx = Cx { file };
        let scenario = self;
        let start_q = self.start_q;
        self.controller
            .safety
            .check(self.dt)
            .map_err(|e| cx.err(&format!("controller.{}", e.key), e.message))?;
        let clearance = ArmClearance::new(&scenario.robot, &scenario.obstacles).map_err(|e| {
            cx.err(
                &format!("obstacles[{}].vertices_m", e.obstacle),
                e.to_string(),
            )
        })?;
        if let Some(p) = clearance.closest(&start_q) {
            if p.distance <= 0.0 {
                return Err(cx.err(
                    &format!("obstacles[{}]", p.obstacle),
                    format!(
                        "overlaps the arm at its start pose (link {}, by {:.1} mm); \
                         obstacles must leave the start arm clear",
                        p.link + 1,
                        -p.distance * 1e3
                    ),
                ));
            }
        }
        scenario.task_to(&scenario.target).map_err(|e| {
            let key = if scenario.vias.is_empty() {
                "duration_s"
            } else {
                "via"
            };
            cx.err(key, format!("no trajectory redundancy: {e}"))
        })?;
        Ok(())
    }

    /// The built-in scenario called `name`.
    pub fn built_in(name: &str) -> Option<Result<Self, ScenarioError>> {
        BUILT_IN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| Self::from_toml(&format!("{n}.toml"), text))
    }
}

/// Parsing context: the file name for errors, and typed getters.
struct Cx<'a> {
    file: &'a str,
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

impl Cx<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: self.file.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    fn keys(&self, t: &Table, prefix: &str, allowed: &[&str]) -> Result<(), ScenarioError> {
        for k in t.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(self.err(
                    &join(prefix, k),
                    format!("unknown key; allowed here: {}", allowed.join(", ")),
                ));
            }
        }
        Ok(())
    }

    fn table<'t>(&self, t: &'t Table, key: &str) -> Result<Option<&'t Table>, ScenarioError> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::Table(x)) => Ok(Some(x)),
            Some(_) => Err(self.err(key, "must be a table")),
        }
    }

    fn string(&self, t: &Table, prefix: &str, key: &str) -> Result<Option<String>, ScenarioError> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(_) => Err(self.err(&join(prefix, key), "must be a string")),
        }
    }

    fn number(&self, v: &Value, key: &str) -> Result<f64, ScenarioError> {
        let x = match v {
            Value::Float(f) => *f,
            Value::Integer(i) => *i as f64,
            _ => return Err(self.err(key, "must be a number")),
        };
        if !x.is_finite() {
            return Err(self.err(key, "must be a finite number (not nan or inf)"));
        }
        Ok(x)
    }

    fn boolean(&self, t: &Table, prefix: &str, key: &str, d: bool) -> Result<bool, ScenarioError> {
        match t.get(key) {
            None => Ok(d),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(_) => Err(self.err(&join(prefix, key), "must be true or false")),
        }
    }

    fn stress(&self, v: Option<&Value>) -> Result<StressSettings, ScenarioError> {
        let empty = Table::new();
        let t = match v {
            None => &empty,
            Some(Value::Table(t)) => t,
            Some(_) => return Err(self.err("stress", "must be a table")),
        };
        let p = "stress";
        self.keys(
            t,
            p,
            &[
                "q_noise_rad",
                "qd_noise_rad_per_s",
                "torque_noise_nm",
                "seed",
            ],
        )?;
        let seed = match t.get("seed") {
            None => 0,
            Some(Value::Integer(i)) if (0..=MAX_SEED as i64).contains(i) => *i as u64,
            Some(_) => {
                return Err(self.err(
                    "stress.seed",
                    format!("must be a whole number from 0 to {MAX_SEED} (2^53, exact in JSON)"),
                ))
            }
        };
        Ok(StressSettings {
            q_noise: self.non_negative(t, p, "q_noise_rad", 0.0)?,
            qd_noise: self.non_negative(t, p, "qd_noise_rad_per_s", 0.0)?,
            torque_noise: self.non_negative(t, p, "torque_noise_nm", 0.0)?,
            seed,
        })
    }

    fn float(&self, t: &Table, prefix: &str, key: &str) -> Result<Option<f64>, ScenarioError> {
        t.get(key)
            .map(|v| self.number(v, &join(prefix, key)))
            .transpose()
    }

    fn positive(&self, t: &Table, prefix: &str, key: &str, d: f64) -> Result<f64, ScenarioError> {
        match self.float(t, prefix, key)? {
            None => Ok(d),
            Some(x) if x > 0.0 => Ok(x),
            Some(x) => Err(self.err(&join(prefix, key), format!("{x} must be > 0"))),
        }
    }

    fn positive_required(&self, t: &Table, prefix: &str, key: &str) -> Result<f64, ScenarioError> {
        match self.float(t, prefix, key)? {
            None => Err(self.err(&join(prefix, key), "missing; a number > 0 is required")),
            Some(x) if x > 0.0 => Ok(x),
            Some(x) => Err(self.err(&join(prefix, key), format!("{x} must be > 0"))),
        }
    }

    fn non_negative(
        &self,
        t: &Table,
        prefix: &str,
        key: &str,
        d: f64,
    ) -> Result<f64, ScenarioError> {
        match self.float(t, prefix, key)? {
            None => Ok(d),
            Some(x) if x >= 0.0 => Ok(x),
            Some(x) => Err(self.err(&join(prefix, key), format!("{x} must be ≥ 0"))),
        }
    }

    fn count(&self, t: &Table, prefix: &str, key: &str, d: usize) -> Result<usize, ScenarioError> {
        match t.get(key) {
            None => Ok(d),
            Some(Value::Integer(i)) if (0..=1_000_000).contains(i) => Ok(*i as usize),
            Some(_) => Err(self.err(
                &join(prefix, key),
                "must be a whole number from 0 to 1000000",
            )),
        }
    }

    fn vec2(
        &self,
        t: &Table,
        prefix: &str,
        key: &str,
    ) -> Result<Option<Vector2<f64>>, ScenarioError> {
        let k = join(prefix, key);
        match t.get(key) {
            None => Ok(None),
            Some(v) => self.pair(v, &k).map(Some),
        }
    }

    fn pair(&self, v: &Value, k: &str) -> Result<Vector2<f64>, ScenarioError> {
        match v.as_array() {
            Some(a) if a.len() == 2 => {
                Ok(Vector2::new(self.number(&a[0], k)?, self.number(&a[1], k)?))
            }
            _ => Err(self.err(k, "must be an array of two numbers [x, y]")),
        }
    }

    fn robot(&self, v: Option<&Value>) -> Result<Robot, ScenarioError> {
        let mut robot = Robot::default();
        let Some(v) = v else { return Ok(robot) };
        let t = v
            .as_table()
            .ok_or_else(|| self.err("robot", "must be a table"))?;
        self.keys(t, "robot", &["base_m", "links"])?;
        if let Some(b) = self.vec2(t, "robot", "base_m")? {
            robot.base = Point2::from(b);
        }
        if let Some(links) = t.get("links") {
            let list = links.as_array().filter(|a| a.len() == 2).ok_or_else(|| {
                self.err(
                    "robot.links",
                    "must be an array of exactly two tables `[[robot.links]]`",
                )
            })?;
            for (i, item) in list.iter().enumerate() {
                let key = format!("robot.links[{i}]");
                let lt = item
                    .as_table()
                    .ok_or_else(|| self.err(&key, "must be a table"))?;
                self.keys(
                    lt,
                    &key,
                    &["length_m", "com_m", "mass_kg", "inertia_kgm2", "radius_m"],
                )?;
                let d = robot.links[i];
                let link = Link {
                    length: self.positive(lt, &key, "length_m", d.length)?,
                    com: self.non_negative(lt, &key, "com_m", d.com)?,
                    mass: self.positive(lt, &key, "mass_kg", d.mass)?,
                    inertia: self.positive(lt, &key, "inertia_kgm2", d.inertia)?,
                    radius: self.positive(lt, &key, "radius_m", d.radius)?,
                };
                if link.com > link.length {
                    return Err(self.err(
                        &format!("{key}.com_m"),
                        format!(
                            "{} m must lie on the link (≤ length_m = {} m)",
                            link.com, link.length
                        ),
                    ));
                }
                robot.links[i] = link;
            }
        }
        Ok(robot)
    }

    fn obstacle(
        &self,
        i: usize,
        item: &Value,
        (start, target): (Point2<f64>, Point2<f64>),
    ) -> Result<Obstacle, ScenarioError> {
        let key = format!("obstacles[{i}]");
        let t = item
            .as_table()
            .ok_or_else(|| self.err(&key, "must be a table"))?;
        let shape = self.string(t, &key, "shape")?.ok_or_else(|| {
            self.err(
                &format!("{key}.shape"),
                "missing; one of ball, cuboid, capsule, polygon",
            )
        })?;
        let extra: &[&str] = match shape.as_str() {
            "ball" => &["radius_m"],
            "cuboid" => &["half_extents_m", "angle_rad"],
            "capsule" => &["half_length_m", "radius_m", "angle_rad"],
            "polygon" => &["vertices_m"],
            _ => {
                return Err(self.err(
                    &format!("{key}.shape"),
                    format!("\"{shape}\" is not a shape; one of ball, cuboid, capsule, polygon"),
                ))
            }
        };
        let mut allowed = vec!["shape", "center_m", "path_fraction", "path_offset_m"];
        allowed.extend_from_slice(extra);
        self.keys(t, &key, &allowed)?;
        let center = match (
            self.vec2(t, &key, "center_m")?,
            self.float(t, &key, "path_fraction")?,
        ) {
            (Some(c), None) if !t.contains_key("path_offset_m") => Point2::from(c),
            (None, Some(s)) => {
                let chord = target - start;
                let len = chord.norm();
                if len == 0.0 {
                    return Err(self.err(
                        &format!("{key}.path_fraction"),
                        "the target equals the start, so there is no path to place along; use center_m",
                    ));
                }
                let left = Vector2::new(-chord.y, chord.x) / len;
                let o = self.float(t, &key, "path_offset_m")?.unwrap_or(0.0);
                start + s * chord + o * left
            }
            (None, None) => return Err(self.err(
                &key,
                "give its place: `center_m`, or `path_fraction` (with optional `path_offset_m`)",
            )),
            _ => {
                return Err(self.err(
                    &key,
                    "give `center_m` or `path_fraction`/`path_offset_m`, not both",
                ))
            }
        };
        let angle = self.float(t, &key, "angle_rad")?.unwrap_or(0.0);
        let need = |k: &str| self.positive_required(t, &key, k);
        Ok(match shape.as_str() {
            "ball" => Obstacle::Ball {
                center,
                radius: need("radius_m")?,
            },
            "cuboid" => {
                let k = format!("{key}.half_extents_m");
                let h = self.vec2(t, &key, "half_extents_m")?.ok_or_else(|| {
                    self.err(&k, "missing; [half width, half height] in m, both > 0")
                })?;
                if h.x <= 0.0 || h.y <= 0.0 {
                    return Err(self.err(&k, "both half extents must be > 0"));
                }
                Obstacle::Cuboid {
                    center,
                    half_extents: h,
                    angle,
                }
            }
            "capsule" => {
                let half = self.non_negative(t, &key, "half_length_m", f64::NAN)?;
                if half.is_nan() {
                    return Err(self.err(
                        &format!("{key}.half_length_m"),
                        "missing; a number ≥ 0 in m",
                    ));
                }
                let axis = half * Vector2::new(angle.cos(), angle.sin());
                Obstacle::Capsule {
                    a: center - axis,
                    b: center + axis,
                    radius: need("radius_m")?,
                }
            }
            _ => {
                let k = format!("{key}.vertices_m");
                let list = t
                    .get("vertices_m")
                    .and_then(Value::as_array)
                    .ok_or_else(|| {
                        self.err(
                            &k,
                            "missing; an array of [x, y] offsets from the centre, in m",
                        )
                    })?;
                let mut vertices = Vec::with_capacity(list.len());
                for v in list {
                    vertices.push(center + self.pair(v, &k)?);
                }
                if !is_strictly_convex_ccw(&vertices) {
                    return Err(self.err(
                        &k,
                        "must be at least three vertices of a strictly convex polygon, counter-clockwise",
                    ));
                }
                Obstacle::Polygon { vertices }
            }
        })
    }

    #[allow(clippy::type_complexity)]
    fn controller(
        &self,
        v: Option<&Value>,
    ) -> Result<(ControllerSettings, CostKind, f64, f64, f64), ScenarioError> {
        let empty = Table::new();
        let t = match v {
            None => &empty,
            Some(Value::Table(t)) => t,
            Some(_) => return Err(self.err("controller", "must be a table")),
        };
        let p = "controller";
        self.keys(
            t,
            p,
            &[
                "preset",
                "kp_per_s2",
                "kd_per_s",
                "iterations_per_sample",
                "pre_iterations_max",
                "convergence_m",
                "step_scale",
                "cost",
                "margin_m",
                "paper_sigma_m",
                "safety_filter",
                "safety_distance_m",
                "safety_activation_m",
                "safety_k1_per_s",
                "safety_k0_per_s2",
            ],
        )?;
        let base = match self.string(t, p, "preset")?.as_deref() {
            None | Some("default") => ControllerSettings::default(),
            Some("paper") => ControllerSettings::paper(),
            Some(other) => {
                return Err(self.err(
                    "controller.preset",
                    format!("\"{other}\" is not a preset; one of default, paper"),
                ))
            }
        };
        let settings = ControllerSettings {
            kp: self.non_negative(t, p, "kp_per_s2", base.kp)?,
            kd: self.non_negative(t, p, "kd_per_s", base.kd)?,
            iterations_per_sample: self.count(
                t,
                p,
                "iterations_per_sample",
                base.iterations_per_sample,
            )?,
            pre_iterations_max: self.count(t, p, "pre_iterations_max", base.pre_iterations_max)?,
            convergence: self.positive(t, p, "convergence_m", base.convergence)?,
            safety: SafetySettings {
                enabled: self.boolean(t, p, "safety_filter", base.safety.enabled)?,
                distance: self.positive(t, p, "safety_distance_m", base.safety.distance)?,
                activation: self.positive(t, p, "safety_activation_m", base.safety.activation)?,
                k1: self.positive(t, p, "safety_k1_per_s", base.safety.k1)?,
                k0: self.positive(t, p, "safety_k0_per_s2", base.safety.k0)?,
            },
        };
        let cost = match self.string(t, p, "cost")?.as_deref() {
            None | Some("whole_arm") => CostKind::WholeArm,
            Some("paper") => CostKind::Paper,
            Some(other) => {
                return Err(self.err(
                    "controller.cost",
                    format!("\"{other}\" is not a cost; one of whole_arm, paper"),
                ))
            }
        };
        let margin = self.positive(t, p, "margin_m", 0.01)?;
        let sigma = self.positive(t, p, "paper_sigma_m", 0.02)?;
        let step_scale = self.positive(t, p, "step_scale", 1.0)?;
        if step_scale >= 2.0 {
            return Err(self.err(
                "controller.step_scale",
                format!("{step_scale} must be in (0, 2): eq. (25) bounds the step below 2/L"),
            ));
        }
        Ok((settings, cost, margin, sigma, step_scale))
    }
}
