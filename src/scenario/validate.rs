//! The meaning checks of a scenario, after serde read the file's shape ([`super::raw`]):
//! the defaults, ranges, reachability and geometry of every key, each failure a
//! [`ScenarioError`] that names the file, the key and what is allowed (serde checks
//! shape, the project checks meaning). The obstacles' motion keys are checked in
//! [`super::motion`]; [`Scenario::check`] holds the checks of a whole scenario, which
//! also run again on a scenario changed in code.

use super::raw::{
    self, Num, Pair, RawController, RawLink, RawObstacle, RawRobot, RawScenario, Whole,
};
use super::{
    Learning, Scenario, ScenarioError, Via, DEFAULT_LEARNING_GAIN, DEFAULT_OBJECTIVE, MAX_SAMPLES,
    MAX_SEED, MAX_TRIALS,
};
use crate::control::controller::{ControllerSettings, Online};
use crate::control::safety::SafetySettings;
use crate::geometry::motion::{Motion, ObstacleMotion};
use crate::geometry::obstacle::{is_strictly_convex_ccw, Obstacle};
use crate::model::arm::{ElbowBranch, Robot};
use crate::plan::cost::{CostKind, Objective};
use crate::sim::stress::StressSettings;
use nalgebra::{Point2, Vector2};

impl Scenario {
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
        let clearance = self.clearance_at(&scenario.robot, 0.0).map_err(|e| {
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

    /// Sets the hold after `T` (`outcome.hold_s`) to `hold` s: a number ≥ 0 and a
    /// whole multiple of `dt`, with at most 1000000 samples in all (`duration_s +
    /// hold_s`), the same check as the file's key. `file` names the scenario in errors;
    /// on an error nothing changes.
    pub fn set_hold(&mut self, file: &str, hold: f64) -> Result<(), ScenarioError> {
        let cx = Cx { file };
        (self.hold, self.hold_samples) = cx.hold(Some(Num(hold)), self.dt, self.samples)?;
        Ok(())
    }
}

/// Parsing context: the file name for errors, and typed getters.
pub(super) struct Cx<'a> {
    /// The file (or built-in scenario) name.
    pub(super) file: &'a str,
}

impl Cx<'_> {
    /// The error at `key` (a path such as `obstacles[1].radius_m`).
    pub(super) fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: self.file.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// `x` (default `d`), which must be > 0.
    pub(super) fn positive(&self, key: &str, x: Option<Num>, d: f64) -> Result<f64, ScenarioError> {
        match x {
            None => Ok(d),
            Some(Num(x)) if x > 0.0 => Ok(x),
            Some(Num(x)) => Err(self.err(key, format!("{x} must be > 0"))),
        }
    }

    /// `x`, which must be given and > 0.
    pub(super) fn positive_required(
        &self,
        key: &str,
        x: Option<Num>,
    ) -> Result<f64, ScenarioError> {
        match x {
            None => Err(self.err(key, "missing; a number > 0 is required")),
            Some(_) => self.positive(key, x, 0.0),
        }
    }

    /// `x` (default `d`), which must be ≥ 0.
    pub(super) fn non_negative(
        &self,
        key: &str,
        x: Option<Num>,
        d: f64,
    ) -> Result<f64, ScenarioError> {
        match x {
            None => Ok(d),
            Some(Num(x)) if x >= 0.0 => Ok(x),
            Some(Num(x)) => Err(self.err(key, format!("{x} must be ≥ 0"))),
        }
    }

    /// A count (default `d`) from 0 to 1000000.
    pub(super) fn count(
        &self,
        key: &str,
        x: Option<Whole>,
        d: usize,
    ) -> Result<usize, ScenarioError> {
        match x {
            None => Ok(d),
            Some(Whole(i)) if (0..=1_000_000).contains(&i) => Ok(i as usize),
            Some(_) => Err(self.err(key, "must be a whole number from 0 to 1000000")),
        }
    }

    /// `name`, by default the file's stem: non-empty ASCII letters, digits, `_` or `-`.
    pub(super) fn name(&self, raw: &RawScenario) -> Result<String, ScenarioError> {
        let file = self.file;
        let stem = file
            .rsplit(['/', '\\'])
            .next()
            .unwrap_or(file)
            .trim_end_matches(".toml")
            .to_string();
        let name = raw.name.clone().unwrap_or(stem);
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(self.err(
                "name",
                "must be non-empty ASCII letters, digits, '_' or '-'",
            ));
        }
        Ok(name)
    }

    /// `start.q_rad`, in rad (default `(π/4, π/2)`), away from the kinematic
    /// singularity `sin q2 = 0`.
    pub(super) fn start_q(&self, raw: &RawScenario) -> Result<Vector2<f64>, ScenarioError> {
        let start_q = Vector2::from_column_slice(&self.angles(raw, 2)?);
        if start_q[1].sin().abs() < 1e-3 {
            return Err(self.err(
                "start.q_rad",
                "the start is at a kinematic singularity (q2 = 0 or π); operational space \
                 control needs sin(q2) ≠ 0",
            ));
        }
        Ok(start_q)
    }

    /// `[[obstacles]]`: each obstacle's motion, then its shape, place and size; `path`
    /// is the straight path from the start tip to the target (for `path_fraction`).
    #[allow(clippy::type_complexity)]
    pub(super) fn obstacles(
        &self,
        raw: &RawScenario,
        path: (Point2<f64>, Point2<f64>),
    ) -> Result<(Vec<Obstacle>, Vec<ObstacleMotion>, Vec<Point2<f64>>), ScenarioError> {
        let mut out = (Vec::new(), Vec::new(), Vec::new());
        for (i, o) in raw.obstacles.iter().enumerate() {
            let motion = self.motion(i, o)?;
            let (obstacle, center) = self.obstacle(i, o, path, &motion)?;
            out.0.push(obstacle);
            out.1.push(motion);
            out.2.push(center);
        }
        Ok(out)
    }

    /// `duration_s`, `dt_s` and the horizon `N`, a whole number of samples.
    pub(super) fn horizon(&self, raw: &RawScenario) -> Result<(f64, f64, usize), ScenarioError> {
        let duration = self.positive("duration_s", raw.duration_s, 0.6)?;
        let dt = self.positive("dt_s", raw.dt_s, 0.001)?;
        let ratio = duration / dt;
        let samples = ratio.round();
        if (ratio - samples).abs() > 1e-6 * ratio.max(1.0) || samples < 1.0 {
            return Err(self.err(
                "duration_s",
                format!("{duration} s is not a whole multiple of dt_s = {dt} s"),
            ));
        }
        if samples > MAX_SAMPLES as f64 {
            return Err(self.err(
                "duration_s",
                format!(
                    "{samples} samples; at most {MAX_SAMPLES} (duration_s / dt_s) are allowed, \
                     since every control sample runs learning iterations over the whole horizon"
                ),
            ));
        }
        Ok((duration, dt, samples as usize))
    }

    /// `outcome.hold_s` (default 0), in s, and its number of samples: ≥ 0 and a whole
    /// multiple of `dt`, with at most 1000000 samples in all. The file reader and
    /// [`Scenario::set_hold`] check the hold here.
    pub(super) fn hold(
        &self,
        x: Option<Num>,
        dt: f64,
        samples: usize,
    ) -> Result<(f64, usize), ScenarioError> {
        let hold = self.non_negative("outcome.hold_s", x, 0.0)?;
        let hold_samples = self.hold_samples(hold, dt, samples)?;
        Ok((hold, hold_samples))
    }

    /// The hold after `T` in samples: a whole multiple of `dt`, at most 1000000 samples
    /// in all.
    fn hold_samples(&self, hold: f64, dt: f64, samples: usize) -> Result<usize, ScenarioError> {
        let hold_ratio = hold / dt;
        if (hold_ratio - hold_ratio.round()).abs() > 1e-6 * hold_ratio.max(1.0)
            || samples as f64 + hold_ratio.round() > 1.0e6
        {
            return Err(self.err(
                "outcome.hold_s",
                format!(
                    "{hold} s must be a whole multiple of dt_s = {dt} s, with at most 1000000 \
                     samples in all (duration_s + hold_s)"
                ),
            ));
        }
        Ok(hold_ratio.round() as usize)
    }

    /// The target: `offset_m` from the start tip or `position_m`, within reach and not
    /// at a singularity.
    pub(super) fn target(
        &self,
        raw: &RawScenario,
        robot: &Robot,
        start_q: &Vector2<f64>,
    ) -> Result<Point2<f64>, ScenarioError> {
        let t = raw
            .target
            .as_ref()
            .ok_or_else(|| self.err("target", "missing; give `offset_m` or `position_m`"))?;
        let target = match (t.offset_m, t.position_m) {
            (Some(Pair([x, y])), None) => robot.tip(start_q) + Vector2::new(x, y),
            (None, Some(Pair([x, y]))) => Point2::new(x, y),
            (None, None) => {
                return Err(self.err("target", "give one of `offset_m` or `position_m`"))
            }
            (Some(_), Some(_)) => {
                return Err(self.err("target", "give `offset_m` or `position_m`, not both"))
            }
        };
        let target_q = robot
            .inverse_kinematics(&target, ElbowBranch::of(start_q), start_q[0])
            .ok_or_else(|| {
                self.err(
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
            return Err(self.err(
                "target",
                "the target is at the edge of the workspace (a kinematic singularity)",
            ));
        }
        Ok(target)
    }

    /// The via points of the two-link arm `robot` from `start_q`, sorted by time: each
    /// before `T`, on a sample, within reach on the start's elbow branch.
    pub(super) fn vias(
        &self,
        raw: &RawScenario,
        robot: &Robot,
        start_q: &Vector2<f64>,
        dt: f64,
        duration: f64,
    ) -> Result<Vec<Via>, ScenarioError> {
        self.vias_within(raw, (dt, duration), |p| {
            robot
                .inverse_kinematics(p, ElbowBranch::of(start_q), start_q[0])
                .map(|_| ())
                .ok_or_else(|| "out of the arm's reach".to_string())
        })
    }

    /// The via points, sorted by time: each before `T` (`duration`, s), on a sample of
    /// `dt` (s), and its position accepted by `reachable` (the error's text otherwise).
    pub(super) fn vias_within(
        &self,
        raw: &RawScenario,
        (dt, duration): (f64, f64),
        reachable: impl Fn(&Point2<f64>) -> Result<(), String>,
    ) -> Result<Vec<Via>, ScenarioError> {
        let mut vias = Vec::with_capacity(raw.via.len());
        for (i, v) in raw.via.iter().enumerate() {
            let key = format!("via[{i}]");
            let time = self.positive_required(&format!("{key}.time_s"), v.time_s)?;
            let Pair([x, y]) = v
                .position_m
                .ok_or_else(|| self.err(&format!("{key}.position_m"), "missing"))?;
            let velocity = v
                .velocity_mps
                .map_or(Vector2::zeros(), |Pair([a, b])| Vector2::new(a, b));
            let ratio = time / dt;
            if (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) || time >= duration {
                return Err(self.err(
                    &format!("{key}.time_s"),
                    format!("{time} s must be a multiple of dt_s = {dt} s and before duration_s"),
                ));
            }
            let position = Point2::new(x, y);
            reachable(&position).map_err(|e| self.err(&format!("{key}.position_m"), e))?;
            vias.push(Via {
                time,
                position,
                velocity,
            });
        }
        vias.sort_by(|a, b| a.time.total_cmp(&b.time));
        Ok(vias)
    }

    /// `[stress]`: noise levels ≥ 0 and a seed from 0 to [`MAX_SEED`].
    pub(super) fn stress(&self, raw: &RawScenario) -> Result<StressSettings, ScenarioError> {
        let t = &raw.stress;
        let seed = match t.seed {
            None => 0,
            Some(Whole(i)) if (0..=MAX_SEED as i64).contains(&i) => i as u64,
            Some(_) => {
                return Err(self.err(
                    "stress.seed",
                    format!("must be a whole number from 0 to {MAX_SEED} (2^53, exact in JSON)"),
                ))
            }
        };
        Ok(StressSettings {
            q_noise: self.non_negative("stress.q_noise_rad", t.q_noise_rad, 0.0)?,
            qd_noise: self.non_negative("stress.qd_noise_rad_per_s", t.qd_noise_rad_per_s, 0.0)?,
            torque_noise: self.non_negative("stress.torque_noise_nm", t.torque_noise_nm, 0.0)?,
            seed,
        })
    }

    /// `[learning]`: `trials` a whole number in `1..=MAX_TRIALS` (default 1), `gain`
    /// (`β`) in `(0, 2)` (default 1, the model-exact step; the bound
    /// is where `ρ(I − βJ)` reaches 1 for `J = I`).
    pub(super) fn learning(
        &self,
        raw: &super::raw::RawLearning,
    ) -> Result<Learning, ScenarioError> {
        let trials = match raw.trials {
            None => 1,
            Some(Whole(i)) if (1..=MAX_TRIALS as i64).contains(&i) => i as usize,
            Some(_) => {
                return Err(self.err(
                    "learning.trials",
                    format!("must be a whole number from 1 to {MAX_TRIALS}"),
                ))
            }
        };
        let gain = match raw.gain {
            None => DEFAULT_LEARNING_GAIN,
            Some(Num(g)) if g > 0.0 && g < 2.0 => g,
            Some(Num(g)) => return Err(self.err("learning.gain", format!("{g} must be in (0, 2)"))),
        };
        Ok(Learning { trials, gain })
    }

    /// `[engine] substeps_per_sample`: a whole number in `1..=MAX_SUBSTEPS`.
    pub(super) fn engine_substeps(&self, x: Option<Whole>) -> Result<usize, ScenarioError> {
        use crate::sim::engine::{DEFAULT_SUBSTEPS, MAX_SUBSTEPS};
        match x {
            None => Ok(DEFAULT_SUBSTEPS),
            Some(Whole(i)) if (1..=MAX_SUBSTEPS as i64).contains(&i) => Ok(i as usize),
            Some(_) => Err(self.err(
                "engine.substeps_per_sample",
                format!("must be a whole number from 1 to {MAX_SUBSTEPS}"),
            )),
        }
    }

    /// `controller.objective`: `clear` or `effort`; by default [`DEFAULT_OBJECTIVE`],
    /// but `clear` with the `paper` preset (the paper's behaviour: learn until clear).
    pub(super) fn objective(&self, t: &RawController) -> Result<Objective, ScenarioError> {
        match t.objective.as_deref() {
            None if t.preset.as_deref() == Some("paper") => Ok(Objective::Clear),
            None => Ok(DEFAULT_OBJECTIVE),
            Some("clear") => Ok(Objective::Clear),
            Some("effort") => Ok(Objective::Effort),
            Some(other) => Err(self.err(
                "controller.objective",
                format!("\"{other}\" is not an objective; one of clear, effort"),
            )),
        }
    }

    /// `controller.online`: `learn` (the default) or `replan`.
    fn online(&self, t: &RawController) -> Result<Online, ScenarioError> {
        match t.online.as_deref() {
            None | Some("learn") => Ok(Online::Learn),
            Some("replan") => Ok(Online::Replan),
            Some(other) => Err(self.err(
                "controller.online",
                format!("\"{other}\" is not an online mode; one of learn, replan"),
            )),
        }
    }

    /// `[robot]`: the default arm with the file's base and links, and the per-link
    /// torque limits (N·m, `None` when not given).
    pub(super) fn robot(&self, t: &RawRobot) -> Result<(Robot, [Option<f64>; 2]), ScenarioError> {
        let mut robot = Robot::default();
        let mut limits = [None; 2];
        if let Some(Pair([x, y])) = t.base_m {
            robot.base = Point2::new(x, y);
        }
        let Some(links) = &t.links else {
            return Ok((robot, limits));
        };
        for (i, lt) in links.iter().enumerate() {
            (robot.links[i], limits[i]) = self.link(i, lt, robot.links[i])?;
        }
        Ok((robot, limits))
    }

    /// The centre of obstacle `key`: `center_m`, or `path_fraction` (and
    /// `path_offset_m`) along the straight path from `start` to `target`.
    fn center(
        &self,
        key: &str,
        t: &RawObstacle,
        (start, target): (Point2<f64>, Point2<f64>),
    ) -> Result<Point2<f64>, ScenarioError> {
        match (t.center_m, t.path_fraction) {
            (Some(Pair([x, y])), None) if t.path_offset_m.is_none() => Ok(Point2::new(x, y)),
            (None, Some(Num(s))) => {
                let chord = target - start;
                let len = chord.norm();
                if len == 0.0 {
                    return Err(self.err(
                        &format!("{key}.path_fraction"),
                        "the target equals the start, so there is no path to place along; use center_m",
                    ));
                }
                let left = Vector2::new(-chord.y, chord.x) / len;
                let o = t.path_offset_m.map_or(0.0, |Num(o)| o);
                Ok(start + s * chord + o * left)
            }
            (None, None) => Err(self.err(
                key,
                "give its place: `center_m`, or `path_fraction` (with optional `path_offset_m`)",
            )),
            _ => Err(self.err(
                key,
                "give `center_m` or `path_fraction`/`path_offset_m`, not both",
            )),
        }
    }

    /// Obstacle `i`: its shape, the keys that shape allows, its place and size; and its
    /// described centre.
    fn obstacle(
        &self,
        i: usize,
        t: &RawObstacle,
        path: (Point2<f64>, Point2<f64>),
        motion: &ObstacleMotion,
    ) -> Result<(Obstacle, Point2<f64>), ScenarioError> {
        let key = format!("obstacles[{i}]");
        let shape = t.shape.as_deref().ok_or_else(|| {
            self.err(
                &format!("{key}.shape"),
                "missing; one of ball, cuboid, capsule, polygon",
            )
        })?;
        let allowed = raw::obstacle_keys(shape).ok_or_else(|| {
            self.err(
                &format!("{key}.shape"),
                format!("\"{shape}\" is not a shape; one of ball, cuboid, capsule, polygon"),
            )
        })?;
        if let Some(k) = t.shape_keys().into_iter().find(|k| !allowed.contains(k)) {
            return Err(self.err(
                &format!("{key}.{k}"),
                raw::not_for_shape(k, shape, &allowed),
            ));
        }
        let center = match (&motion.motion, t.waypoints.as_deref()) {
            (Motion::Waypoints { .. }, Some([first, ..])) => first
                .center_m
                .map_or(Point2::origin(), |Pair([x, y])| Point2::new(x, y)),
            _ => self.center(&key, t, path)?,
        };
        Ok((self.shaped(&key, shape, t, center)?, center))
    }

    /// Obstacle `key` of a known `shape` at `center`: its size keys, and `angle_rad`.
    fn shaped(
        &self,
        key: &str,
        shape: &str,
        t: &RawObstacle,
        center: Point2<f64>,
    ) -> Result<Obstacle, ScenarioError> {
        let angle = t.angle_rad.map_or(0.0, |Num(a)| a);
        Ok(match shape {
            "ball" => Obstacle::Ball {
                center,
                radius: self.positive_required(&format!("{key}.radius_m"), t.radius_m)?,
            },
            "cuboid" => {
                let k = format!("{key}.half_extents_m");
                let Pair([hx, hy]) = t.half_extents_m.ok_or_else(|| {
                    self.err(&k, "missing; [half width, half height] in m, both > 0")
                })?;
                if hx <= 0.0 || hy <= 0.0 {
                    return Err(self.err(&k, "both half extents must be > 0"));
                }
                Obstacle::Cuboid {
                    center,
                    half_extents: Vector2::new(hx, hy),
                    angle,
                }
            }
            "capsule" => {
                let k = format!("{key}.half_length_m");
                if t.half_length_m.is_none() {
                    return Err(self.err(&k, "missing; a number ≥ 0 in m"));
                }
                let half = self.non_negative(&k, t.half_length_m, 0.0)?;
                let axis = half * Vector2::new(angle.cos(), angle.sin());
                Obstacle::Capsule {
                    a: center - axis,
                    b: center + axis,
                    radius: self.positive_required(&format!("{key}.radius_m"), t.radius_m)?,
                }
            }
            _ => {
                let k = format!("{key}.vertices_m");
                let list = t.vertices_m.as_ref().ok_or_else(|| {
                    self.err(
                        &k,
                        "missing; an array of [x, y] offsets from the centre, in m",
                    )
                })?;
                let vertices: Vec<Point2<f64>> = list
                    .iter()
                    .map(|Pair([x, y])| center + Vector2::new(*x, *y))
                    .collect();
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
    pub(super) fn controller(
        &self,
        t: &RawController,
        dt: f64,
    ) -> Result<(ControllerSettings, CostKind, f64, f64, f64), ScenarioError> {
        let k = |key: &str| format!("controller.{key}");
        let base = match t.preset.as_deref() {
            None | Some("default") => ControllerSettings::default(),
            Some("paper") => ControllerSettings::paper(),
            Some(other) => {
                return Err(self.err(
                    "controller.preset",
                    format!("\"{other}\" is not a preset; one of default, paper"),
                ))
            }
        };
        // The barrier's default poles follow the sample time (p·h ≤ 0.3).
        let b = &SafetySettings {
            enabled: base.safety.enabled,
            ..SafetySettings::for_sample(dt)
        };
        let settings = ControllerSettings {
            kp: self.non_negative(&k("kp_per_s2"), t.kp_per_s2, base.kp)?,
            kd: self.non_negative(&k("kd_per_s"), t.kd_per_s, base.kd)?,
            iterations_per_sample: self.count(
                &k("iterations_per_sample"),
                t.iterations_per_sample,
                base.iterations_per_sample,
            )?,
            pre_iterations_max: self.count(
                &k("pre_iterations_max"),
                t.pre_iterations_max,
                base.pre_iterations_max,
            )?,
            convergence: self.positive(&k("convergence_m"), t.convergence_m, base.convergence)?,
            safety: SafetySettings {
                enabled: t.safety_filter.unwrap_or(b.enabled),
                distance: self.positive(
                    &k("safety_distance_m"),
                    t.safety_distance_m,
                    b.distance,
                )?,
                activation: self.positive(
                    &k("safety_activation_m"),
                    t.safety_activation_m,
                    b.activation,
                )?,
                k1: self.positive(&k("safety_k1_per_s"), t.safety_k1_per_s, b.k1)?,
                k0: self.positive(&k("safety_k0_per_s2"), t.safety_k0_per_s2, b.k0)?,
                joint_accel_max: self.positive(
                    &k("safety_joint_accel_max_radps2"),
                    t.safety_joint_accel_max_radps2,
                    b.joint_accel_max,
                )?,
            },
            online: self.online(t)?,
        };
        let cost = match t.cost.as_deref() {
            None | Some("whole_arm") => CostKind::WholeArm,
            Some("paper") => CostKind::Paper,
            Some(other) => {
                return Err(self.err(
                    "controller.cost",
                    format!("\"{other}\" is not a cost; one of whole_arm, paper"),
                ))
            }
        };
        let margin = self.positive(&k("margin_m"), t.margin_m, 0.01)?;
        let sigma = self.positive(&k("paper_sigma_m"), t.paper_sigma_m, 0.02)?;
        let step_scale = self.positive(&k("step_scale"), t.step_scale, 1.0)?;
        if step_scale >= 2.0 {
            return Err(self.err(
                "controller.step_scale",
                format!("{step_scale} must be in (0, 2): eq. (25) bounds the step below 2/L"),
            ));
        }
        Ok((settings, cost, margin, sigma, step_scale))
    }
}

/// The joint and speed limits of a link table.
type LinkLimits = ([Option<[f64; 2]>; 2], [Option<f64>; 2]);

impl Cx<'_> {
    /// Per link, `joint_limits_rad = [lo, hi]` (lo < hi) and `velocity_limit_radps`
    /// (> 0); a start pose `start_q` outside a joint's limits is bad input.
    pub(super) fn link_limits(
        &self,
        t: &RawRobot,
        start_q: &Vector2<f64>,
    ) -> Result<LinkLimits, ScenarioError> {
        let mut joints = [None; 2];
        let mut speeds = [None; 2];
        for (i, lt) in t.links.iter().flatten().enumerate().take(2) {
            (joints[i], speeds[i]) = self.joint_limits(i, lt, start_q[i])?;
        }
        Ok((joints, speeds))
    }

    /// Link `i`'s `joint_limits_rad = [lo, hi]` (lo < hi, with the joint's start angle
    /// `q` within) and `velocity_limit_radps` (> 0).
    pub(super) fn joint_limits(
        &self,
        i: usize,
        lt: &RawLink,
        q: f64,
    ) -> Result<(Option<[f64; 2]>, Option<f64>), ScenarioError> {
        let key = |k: &str| format!("robot.links[{i}].{k}");
        let mut joint = None;
        if let Some(Pair([lo, hi])) = lt.joint_limits_rad {
            if lo >= hi {
                return Err(self.err(
                    &key("joint_limits_rad"),
                    format!("[{lo}, {hi}] must be [lo, hi] with lo < hi (rad)"),
                ));
            }
            if !(lo..=hi).contains(&q) {
                return Err(self.err(
                    "start.q_rad",
                    format!(
                        "joint {} starts at {q} rad, outside its joint_limits_rad \
                         [{lo}, {hi}] (robot.links[{i}])",
                        i + 1
                    ),
                ));
            }
            joint = Some([lo, hi]);
        }
        let speed = match lt.velocity_limit_radps {
            None => None,
            Some(Num(x)) if x > 0.0 => Some(x),
            Some(Num(x)) => {
                return Err(self.err(
                    &key("velocity_limit_radps"),
                    format!("{x} must be > 0 (rad/s), or leave the key out for no limit"),
                ))
            }
        };
        Ok((joint, speed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `set_hold` takes what `outcome.hold_s` takes, with the same message, and changes
    /// nothing when it refuses.
    #[test]
    fn set_hold_checks_as_the_file_does() {
        let mut s = Scenario::built_in("fig1b").unwrap().unwrap();
        s.set_hold("fig1b.toml", 0.25).unwrap();
        assert_eq!((s.hold, s.hold_samples), (0.25, 250));
        for bad in [0.0005, -1.0, f64::NAN, f64::INFINITY, 1.0e4] {
            assert!(s.set_hold("fig1b.toml", bad).is_err(), "{bad}");
            assert_eq!((s.hold, s.hold_samples), (0.25, 250));
        }
        let text = include_str!("../../assets/fig1b.toml");
        let file = Scenario::from_toml("x.toml", &format!("{text}\n[outcome]\nhold_s = 0.0005\n"));
        let set = s.set_hold("x.toml", 0.0005);
        if let (Err(file), Err(set)) = (file, set) {
            // The file's error also names the value's line; the words are the same.
            assert_eq!((&file.file, &file.key), (&set.file, &set.key));
            let rest = file.message.strip_prefix(set.message.as_str());
            assert!(
                rest.is_some_and(|r| r.starts_with(" (line ")),
                "{file} / {set}"
            );
        } else {
            panic!("0.0005 s on a 1 ms sample must be refused");
        }
    }
}
