//! The shape of a scenario file, as serde reads it: every table a struct with
//! `deny_unknown_fields`, every key optional (its default is applied once, by the
//! validation in [`super`]), numbers finite ([`Num`]) and pairs exactly two long
//! ([`Pair`]). serde checks shape; [`super::Scenario::from_toml`] checks meaning.
//!
//! Errors carry the key path (`obstacles[1].radius_m`, from `serde_path_to_error`) and
//! the line and column that `toml` reports.

use super::ScenarioError;
use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;
use std::fmt;

/// A finite number: an integer or a float, not `nan` or `inf`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Num, E> {
                if x.is_finite() {
                    Ok(Num(x))
                } else {
                    Err(E::custom("must be a finite number (not nan or inf)"))
                }
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Num, E> {
                Ok(Num(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Num, E> {
                Ok(Num(x as f64))
            }
        }
        d.deserialize_any(V)
    }
}

/// A whole number (a TOML integer); ranges are checked by the validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Whole(pub i64);

impl<'de> Deserialize<'de> for Whole {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Whole;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a whole number")
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Whole, E> {
                Ok(Whole(x))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Whole, E> {
                i64::try_from(x)
                    .map(Whole)
                    .map_err(|_| E::custom("is too large a whole number"))
            }
        }
        d.deserialize_any(V)
    }
}

/// An array of exactly two finite numbers `[x, y]`. (A `[f64; 2]` would silently drop
/// a third element.) An error names the pair's key, not an element's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair(pub [f64; 2]);

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let shape = "must be an array of two numbers [x, y]";
        let items = Vec::<toml::Value>::deserialize(d).map_err(|_| de::Error::custom(shape))?;
        let mut xy = [0.0; 2];
        if items.len() != 2 {
            return Err(de::Error::custom(shape));
        }
        for (o, v) in xy.iter_mut().zip(&items) {
            *o = match v {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                _ => return Err(de::Error::custom(shape)),
            };
            if !o.is_finite() {
                return Err(de::Error::custom(
                    "must be a finite number (not nan or inf)",
                ));
            }
        }
        Ok(Pair(xy))
    }
}

/// An array of finite joint angles, one per joint (`[start] q_rad`): its length is
/// checked against the number of links by the validation. An error names the key.
#[derive(Clone, Debug, PartialEq)]
pub struct Angles(pub Vec<f64>);

impl<'de> Deserialize<'de> for Angles {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let shape = "must be an array of numbers, one angle per joint [q1, q2, …] (rad)";
        let items = Vec::<toml::Value>::deserialize(d).map_err(|_| de::Error::custom(shape))?;
        let mut out = Vec::with_capacity(items.len());
        for v in &items {
            let x = match v {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                _ => return Err(de::Error::custom(shape)),
            };
            if !x.is_finite() {
                return Err(de::Error::custom(
                    "must be a finite number (not nan or inf)",
                ));
            }
            out.push(x);
        }
        Ok(Angles(out))
    }
}

/// The whole file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawScenario {
    pub name: Option<String>,
    pub description: Option<String>,
    pub duration_s: Option<Num>,
    pub dt_s: Option<Num>,
    pub gravity_mps2: Option<Num>,
    pub stretch: Option<bool>,
    pub robot: RawRobot,
    pub start: RawStart,
    pub target: Option<RawTarget>,
    pub via: Vec<RawVia>,
    pub obstacles: Vec<RawObstacle>,
    pub controller: RawController,
    pub estimate: RawEstimate,
    pub outcome: RawOutcome,
    pub stress: RawStress,
    pub engine: RawEngine,
    pub learning: RawLearning,
}

/// `[learning]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawLearning {
    pub trials: Option<Whole>,
    pub gain: Option<Num>,
}

/// `[engine]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawEngine {
    pub substeps_per_sample: Option<Whole>,
}

/// `[robot]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawRobot {
    pub base_m: Option<Pair>,
    pub links: Option<Vec<RawLink>>,
}

/// `[[robot.links]]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawLink {
    pub length_m: Option<Num>,
    pub com_m: Option<Num>,
    pub mass_kg: Option<Num>,
    pub inertia_kgm2: Option<Num>,
    pub radius_m: Option<Num>,
    pub torque_limit_nm: Option<Num>,
    pub joint_limits_rad: Option<Pair>,
    pub velocity_limit_radps: Option<Num>,
}

/// `[start]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawStart {
    pub q_rad: Option<Angles>,
}

/// `[target]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawTarget {
    pub offset_m: Option<Pair>,
    pub position_m: Option<Pair>,
}

/// `[[via]]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawVia {
    pub time_s: Option<Num>,
    pub position_m: Option<Pair>,
    pub velocity_mps: Option<Pair>,
}

/// `[[obstacles]]`: the keys of every shape; which of them a shape allows is checked
/// with the shape (an internally tagged enum would lose the key path and position).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawObstacle {
    pub shape: Option<String>,
    pub center_m: Option<Pair>,
    pub path_fraction: Option<Num>,
    pub path_offset_m: Option<Num>,
    pub radius_m: Option<Num>,
    pub half_extents_m: Option<Pair>,
    pub angle_rad: Option<Num>,
    pub half_length_m: Option<Num>,
    pub vertices_m: Option<Vec<Pair>>,
    pub motion: Option<String>,
    pub velocity_mps: Option<Pair>,
    pub amplitude_m: Option<Pair>,
    pub period_s: Option<Num>,
    pub phase_rad: Option<Num>,
    pub waypoints: Option<Vec<RawWaypoint>>,
    pub appear_s: Option<Num>,
    pub vanish_s: Option<Num>,
}

/// `[[obstacles.waypoints]]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawWaypoint {
    pub time_s: Option<Num>,
    pub center_m: Option<Pair>,
}

/// The keys every obstacle may have.
const PLACE_KEYS: [&str; 4] = ["shape", "center_m", "path_fraction", "path_offset_m"];

/// The motion keys any obstacle may have (which of them a motion allows:
/// [`motion_keys`]).
pub const MOTION_KEYS: [&str; 8] = [
    "motion",
    "velocity_mps",
    "amplitude_m",
    "period_s",
    "phase_rad",
    "waypoints",
    "appear_s",
    "vanish_s",
];

/// The keys of `motion` (besides `motion`, `appear_s` and `vanish_s`); `None` for an
/// unknown motion.
pub fn motion_keys(motion: &str) -> Option<&'static [&'static str]> {
    Some(match motion {
        "static" => &[],
        "constant_velocity" => &["velocity_mps"],
        "sinusoid" => &["amplitude_m", "period_s", "phase_rad"],
        "waypoints" => &["waypoints"],
        _ => return None,
    })
}

/// The keys an obstacle of `shape` may have; `None` for an unknown shape.
pub fn obstacle_keys(shape: &str) -> Option<Vec<&'static str>> {
    let extra: &[&str] = match shape {
        "ball" => &["radius_m"],
        "cuboid" => &["half_extents_m", "angle_rad"],
        "capsule" => &["half_length_m", "radius_m", "angle_rad"],
        "polygon" => &["vertices_m"],
        _ => return None,
    };
    Some(PLACE_KEYS.iter().chain(extra).copied().collect())
}

/// The error for key `key` that an obstacle of `shape` does not have.
pub fn not_for_shape(key: &str, shape: &str, allowed: &[&str]) -> String {
    format!(
        "unknown field `{key}`; a {shape} has {}, and the motion keys {}",
        allowed.join(", "),
        MOTION_KEYS.join(", ")
    )
}

impl RawObstacle {
    /// The shape-specific keys given, in file-format order.
    pub fn shape_keys(&self) -> Vec<&'static str> {
        [
            ("radius_m", self.radius_m.is_some()),
            ("half_extents_m", self.half_extents_m.is_some()),
            ("angle_rad", self.angle_rad.is_some()),
            ("half_length_m", self.half_length_m.is_some()),
            ("vertices_m", self.vertices_m.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }

    /// The motion-specific keys given, in file-format order.
    pub fn motion_given(&self) -> Vec<&'static str> {
        [
            ("velocity_mps", self.velocity_mps.is_some()),
            ("amplitude_m", self.amplitude_m.is_some()),
            ("period_s", self.period_s.is_some()),
            ("phase_rad", self.phase_rad.is_some()),
            ("waypoints", self.waypoints.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }
}

/// `[controller]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawController {
    pub preset: Option<String>,
    pub kp_per_s2: Option<Num>,
    pub kd_per_s: Option<Num>,
    pub iterations_per_sample: Option<Whole>,
    pub pre_iterations_max: Option<Whole>,
    pub convergence_m: Option<Num>,
    pub step_scale: Option<Num>,
    pub cost: Option<String>,
    pub objective: Option<String>,
    pub margin_m: Option<Num>,
    pub paper_sigma_m: Option<Num>,
    pub safety_filter: Option<bool>,
    pub safety_distance_m: Option<Num>,
    pub safety_activation_m: Option<Num>,
    pub safety_k1_per_s: Option<Num>,
    pub safety_k0_per_s2: Option<Num>,
    pub safety_joint_accel_max_radps2: Option<Num>,
    pub obstacle_prediction: Option<String>,
    pub online: Option<String>,
    pub joint_task: Option<String>,
    pub posture_q_rad: Option<Angles>,
    pub joint_task_kp_per_s2: Option<Num>,
    pub joint_task_kd_per_s: Option<Num>,
}

/// `[estimate]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawEstimate {
    pub mass_scale: Option<Num>,
    pub inertia_scale: Option<Num>,
}

/// `[outcome]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawOutcome {
    pub position_tolerance_m: Option<Num>,
    pub speed_tolerance_mps: Option<Num>,
    pub hold_s: Option<Num>,
}

/// `[stress]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub struct RawStress {
    pub q_noise_rad: Option<Num>,
    pub qd_noise_rad_per_s: Option<Num>,
    pub torque_noise_nm: Option<Num>,
    pub seed: Option<Whole>,
}

/// serde's message for an unknown key of an obstacle lists the keys of every shape;
/// this one lists those of the obstacle's own shape (read from `root`).
fn shape_aware(root: &toml::Table, key: &str, message: &str) -> String {
    let unknown = key
        .strip_prefix("obstacles[")
        .and_then(|rest| rest.split_once("]."))
        .filter(|(_, field)| !field.contains(['.', '[']))
        .filter(|_| message.starts_with("unknown field"));
    let found = unknown.and_then(|(index, field)| {
        let obstacle = root
            .get("obstacles")?
            .as_array()?
            .get(index.parse::<usize>().ok()?)?;
        let shape = obstacle.get("shape")?.as_str()?;
        Some(not_for_shape(field, shape, &obstacle_keys(shape)?))
    });
    found.unwrap_or_else(|| message.to_string())
}

/// Line and column (1-based) of byte `at` in `text`.
pub(super) fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Reads the shape of `text`. A syntax error names its line; a key of the wrong type,
/// an unknown key or a bad number names the key path, line and column.
pub fn parse(file: &str, text: &str) -> Result<RawScenario, ScenarioError> {
    let err = |key: String, message: String| ScenarioError {
        file: file.to_string(),
        key,
        message,
    };
    let root: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let msg = e.message().replace('\n', " ");
        err(
            String::new(),
            match e.span() {
                Some(s) => format!(
                    "TOML syntax error at line {}: {msg}",
                    line_column(text, s.start).0
                ),
                None => format!("TOML syntax error: {msg}"),
            },
        )
    })?;
    if root.is_empty() {
        return Err(err(
            String::new(),
            "the file is empty; a scenario needs at least `[target]`".into(),
        ));
    }
    let de = toml::Deserializer::parse(text)
        .map_err(|e| err(String::new(), format!("TOML syntax error: {}", e.message())))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let key = if path == "." { String::new() } else { path };
        let inner = e.into_inner();
        let msg = shape_aware(&root, &key, inner.message()).replace('\n', " ");
        match inner.span() {
            Some(s) => {
                let (line, column) = line_column(text, s.start);
                err(key, format!("{msg} (line {line}, column {column})"))
            }
            None => err(key, msg),
        }
    })
}
