//! `summary.json`: one object per scenario, SI units in every key's name.
//!
//! A small JSON value type keeps the project free of a serialisation dependency and the
//! output byte-for-byte deterministic: keys keep the order they were inserted in and
//! numbers print as their shortest round-trip decimal (non-finite numbers as `null`).

use crate::geometry::obstacle::Obstacle;
use crate::sim::episode::Episode;
use std::fmt::Write;

/// A JSON value.
#[derive(Clone, Debug, PartialEq)]
pub enum Json {
    /// `null`.
    Null,
    /// `true` or `false`.
    Bool(bool),
    /// A number; NaN and infinities print as `null`.
    Num(f64),
    /// A string.
    Str(String),
    /// An array.
    Arr(Vec<Json>),
    /// An object, keys in insertion order.
    Obj(Vec<(String, Json)>),
}

impl Json {
    /// An empty object.
    pub fn obj() -> Self {
        Json::Obj(Vec::new())
    }

    /// Adds `key: value` to an object (no-op on other values) and returns it.
    pub fn with(mut self, key: &str, value: impl Into<Json>) -> Self {
        if let Json::Obj(items) = &mut self {
            items.push((key.to_string(), value.into()));
        }
        self
    }

    /// The text, indented by two spaces per level, ending without a newline.
    pub fn render(&self) -> String {
        let mut out = String::new();
        self.write(&mut out, 0);
        out
    }

    fn write(&self, out: &mut String, depth: usize) {
        let pad = |out: &mut String, d: usize| {
            out.push('\n');
            out.extend(std::iter::repeat_n("  ", d));
        };
        match self {
            Json::Null => out.push_str("null"),
            Json::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
            Json::Num(x) if x.is_finite() => {
                let _ = write!(out, "{x}");
            }
            Json::Num(_) => out.push_str("null"),
            Json::Str(s) => write_string(out, s),
            Json::Arr(items) if items.iter().all(|i| matches!(i, Json::Num(_))) => {
                out.push('[');
                for (k, i) in items.iter().enumerate() {
                    if k > 0 {
                        out.push_str(", ");
                    }
                    i.write(out, depth);
                }
                out.push(']');
            }
            Json::Arr(items) => {
                out.push('[');
                for (k, i) in items.iter().enumerate() {
                    if k > 0 {
                        out.push(',');
                    }
                    pad(out, depth + 1);
                    i.write(out, depth + 1);
                }
                if !items.is_empty() {
                    pad(out, depth);
                }
                out.push(']');
            }
            Json::Obj(items) => {
                out.push('{');
                for (k, (key, v)) in items.iter().enumerate() {
                    if k > 0 {
                        out.push(',');
                    }
                    pad(out, depth + 1);
                    write_string(out, key);
                    out.push_str(": ");
                    v.write(out, depth + 1);
                }
                if !items.is_empty() {
                    pad(out, depth);
                }
                out.push('}');
            }
        }
    }
}

fn write_string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

impl From<f64> for Json {
    fn from(x: f64) -> Self {
        Json::Num(x)
    }
}
impl From<usize> for Json {
    fn from(x: usize) -> Self {
        Json::Num(x as f64)
    }
}
impl From<bool> for Json {
    fn from(x: bool) -> Self {
        Json::Bool(x)
    }
}
impl From<&str> for Json {
    fn from(x: &str) -> Self {
        Json::Str(x.to_string())
    }
}
impl From<String> for Json {
    fn from(x: String) -> Self {
        Json::Str(x)
    }
}
impl<T: Into<Json>> From<Vec<T>> for Json {
    fn from(x: Vec<T>) -> Self {
        Json::Arr(x.into_iter().map(Into::into).collect())
    }
}
impl<T: Into<Json>> From<Option<T>> for Json {
    fn from(x: Option<T>) -> Self {
        x.map_or(Json::Null, Into::into)
    }
}

fn xy(p: &nalgebra::Point2<f64>) -> Json {
    Json::from(vec![p.x, p.y])
}

/// The JSON description of an obstacle, in world coordinates.
pub fn obstacle(o: &Obstacle) -> Json {
    let j = Json::obj()
        .with("shape", o.kind())
        .with("center_m", xy(&o.center()));
    match o {
        Obstacle::Ball { radius, .. } => j.with("radius_m", *radius),
        Obstacle::Cuboid {
            half_extents,
            angle,
            ..
        } => j
            .with("half_extents_m", vec![half_extents.x, half_extents.y])
            .with("angle_rad", *angle),
        Obstacle::Capsule { a, b, radius } => j
            .with("segment_m", Json::Arr(vec![xy(a), xy(b)]))
            .with("radius_m", *radius),
        Obstacle::Polygon { vertices } => {
            j.with("vertices_m", Json::Arr(vertices.iter().map(xy).collect()))
        }
    }
}

/// The JSON description of an arm: `base_m` and, per link, `length_m`, `com_m`,
/// `mass_kg`, `inertia_kgm2`, `radius_m`.
pub fn robot(r: &crate::model::arm::Robot) -> Json {
    let links: Vec<Json> = r
        .links
        .iter()
        .map(|l| {
            Json::obj()
                .with("length_m", l.length)
                .with("com_m", l.com)
                .with("mass_kg", l.mass)
                .with("inertia_kgm2", l.inertia)
                .with("radius_m", l.radius)
        })
        .collect();
    Json::obj().with("base_m", xy(&r.base)).with("links", links)
}

/// Per link, the peak torque of the joint that drives it and its limit:
/// `peak_torque_nm`, `torque_limit_nm` (`null` when the scenario gives none) and
/// `exceeds_limit` (reported; the planner does not enforce limits).
fn link_torques(e: &Episode) -> Json {
    let list = super::table::link_torques(e)
        .iter()
        .map(|t| {
            Json::obj()
                .with("peak_torque_nm", t.peak)
                .with("torque_limit_nm", t.limit)
                .with("exceeds_limit", t.exceeded)
        })
        .collect();
    Json::Arr(list)
}

/// A via point's result: `time_s`, `position_m`, `position_error_m`,
/// `velocity_error_mps` (at its time) and `met`.
fn via(v: &crate::sim::episode::ViaResult) -> Json {
    Json::obj()
        .with("time_s", v.time)
        .with("position_m", xy(&v.position))
        .with("position_error_m", v.position_error)
        .with("velocity_error_mps", v.velocity_error)
        .with("met", v.met)
}

/// The summary object of one run; `csv` is the name of its CSV file.
pub fn episode(e: &Episode, csv: &str) -> Json {
    let s = &e.scenario;
    let c = &s.controller;
    Json::obj()
        .with("name", s.name.as_str())
        .with("description", s.description.as_str())
        .with("outcome", e.outcome.name())
        .with("final_error_m", e.final_error)
        .with("goal_error_m", e.goal_error)
        .with("final_speed_mps", e.final_speed)
        .with("min_clearance_m", e.min_clearance)
        .with("contact_steps", e.contact_steps)
        .with("filter_interventions", e.filter_interventions)
        .with("filter_peak_dnu_mps2", e.filter_peak_dnu)
        .with("filter_infeasible_steps", e.filter_infeasible)
        .with("peak_torque_nm", e.peak_torque)
        .with("link_torques", link_torques(e))
        .with("peak_tracking_error_m", e.peak_tracking_error)
        .with("plan_min_clearance_m", e.plan_min_clearance)
        .with("plan_effort_m2ps3", e.plan_effort)
        .with("pre_iterations", e.pre_iterations)
        .with("iterations", e.iterations)
        .with("step_size", e.step_size)
        .with("csv", csv)
        .with("dt_s", s.dt)
        .with("duration_s", s.duration)
        .with("hold_s", s.hold)
        .with("replans", e.replans)
        .with("samples", s.samples)
        .with("gravity_mps2", s.gravity)
        .with("start_q_rad", vec![s.start_q[0], s.start_q[1]])
        .with("start_m", xy(&s.start_position()))
        .with("target_m", xy(&s.target))
        .with("goal_m", xy(&e.goal))
        .with(
            "blocked",
            e.blocked.as_ref().map(|b| {
                Json::obj()
                    .with("reason", b.reason.name())
                    .with("message", b.describe(s.margin, &s.target))
                    .with("obstacle", b.obstacle)
                    .with("obstacles", b.obstacles.clone())
                    .with(
                        "via_index",
                        match b.reason {
                            crate::sim::episode::BlockReason::ViaInObstacle { via } => Some(via),
                            _ => None,
                        },
                    )
                    .with("clearance_at_target_m", b.clearance_at_target)
                    .with("stop_m", xy(&b.stop))
            }),
        )
        .with("via", Json::Arr(e.vias.iter().map(via).collect()))
        .with(
            "route",
            Json::obj()
                .with("searched", e.route.searched)
                .with("seeded", e.route.seeded),
        )
        .with(
            "stopped",
            e.stopped.as_ref().map(|st| {
                Json::obj()
                    .with("obstacle", st.obstacle)
                    .with("link", st.link)
                    .with("final_clearance_m", st.final_clearance)
                    .with("goal_error_m", st.goal_error)
            }),
        )
        .with("robot", robot(&s.robot))
        .with(
            "estimate",
            Json::obj()
                .with("mass_scale", s.mass_scale)
                .with("inertia_scale", s.inertia_scale),
        )
        .with(
            "controller",
            Json::obj()
                .with("kp_per_s2", c.kp)
                .with("kd_per_s", c.kd)
                .with("iterations_per_sample", c.iterations_per_sample)
                .with("pre_iterations_max", c.pre_iterations_max)
                .with("convergence_m", c.convergence)
                .with("step_scale", s.step_scale)
                .with("cost", s.cost.name())
                .with("objective", s.objective.name())
                .with("margin_m", s.margin)
                .with("safety_filter", c.safety.enabled)
                .with("safety_distance_m", c.safety.distance)
                .with("safety_activation_m", c.safety.activation)
                .with("safety_k1_per_s", c.safety.k1)
                .with("safety_k0_per_s2", c.safety.k0),
        )
        .with(
            "stress",
            Json::obj()
                .with("q_noise_rad", s.stress.q_noise)
                .with("qd_noise_rad_per_s", s.stress.qd_noise)
                .with("torque_noise_nm", s.stress.torque_noise)
                .with("seed", s.stress.seed as f64),
        )
        .with(
            "obstacles",
            Json::Arr(s.obstacles.iter().map(obstacle).collect()),
        )
}

/// The whole `summary.json` text for runs and their CSV file names.
pub fn summary(runs: &[(&Episode, String)]) -> String {
    let list = runs.iter().map(|(e, csv)| episode(e, csv)).collect();
    let mut text = Json::obj().with("scenarios", Json::Arr(list)).render();
    text.push('\n');
    text
}
