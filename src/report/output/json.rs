//! `summary.json`: one object per scenario, SI units in every key's name.
//!
//! The values are [`serde_json::Value`]s (with `preserve_order`, so keys keep the order
//! they are written in, and non-finite numbers become `null`). [`Layout`] prints them
//! the way trajred always has, byte for byte: two spaces of indent per level, an array
//! of numbers on one line (`[0.1, 0.2]`), and every number as Rust's shortest
//! round-trip decimal without an exponent (`0.000001`, not serde_json's `1e-6`).

use crate::geometry::obstacle::Obstacle;
use crate::run::Episode;
use serde_json::ser::{CharEscape, Formatter};
use serde_json::{json, Value};
use std::io::{self, Write};

/// What kind of container is open, and how it is laid out.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// An object.
    Object,
    /// An array before its first element.
    Array,
    /// An array of numbers (or `null`s), on one line.
    Inline,
    /// An array of anything else, one element per line.
    Block,
}

/// One open container.
#[derive(Clone, Copy, Debug)]
struct Open {
    kind: Kind,
    /// An array element is due: `Some(first)` between `begin_array_value` and its value.
    due: Option<bool>,
    /// Whether it has had an item.
    items: bool,
}

/// The [`Formatter`] of every JSON text trajred writes. Objects, and arrays whose first
/// element is not a number or `null`, print one item per line, indented by two spaces
/// per level; arrays of numbers print on one line, `[1, 2]`. Numbers print as Rust's
/// `{}` does (shortest round-trip decimal, no exponent). trajred's arrays hold one type
/// each, so the first element decides for all.
#[derive(Debug, Default)]
pub struct Layout {
    open: Vec<Open>,
}

type Io = io::Result<()>;

impl Layout {
    fn indent<W: ?Sized + Write>(&self, w: &mut W) -> Io {
        w.write_all(b"\n")?;
        for _ in 0..self.open.len() {
            w.write_all(b"  ")?;
        }
        Ok(())
    }

    /// Called before every value (`number`: a number or `null`): writes the separator
    /// that a due array element owes; the first element fixes the array's layout.
    fn value<W: ?Sized + Write>(&mut self, w: &mut W, number: bool) -> Io {
        let Some(top) = self.open.last_mut() else {
            return Ok(());
        };
        let Some(first) = top.due.take() else {
            return Ok(());
        };
        top.items = true;
        if top.kind == Kind::Array {
            top.kind = if number { Kind::Inline } else { Kind::Block };
        }
        match (top.kind, first) {
            (Kind::Inline, true) => Ok(()),
            (Kind::Inline, false) => w.write_all(b", "),
            (_, true) => self.indent(w),
            (_, false) => {
                w.write_all(b",")?;
                self.indent(w)
            }
        }
    }

    fn begin<W: ?Sized + Write>(&mut self, w: &mut W, kind: Kind, bracket: &[u8]) -> Io {
        self.value(w, false)?;
        self.open.push(Open {
            kind,
            due: None,
            items: false,
        });
        w.write_all(bracket)
    }

    fn end<W: ?Sized + Write>(&mut self, w: &mut W, bracket: &[u8]) -> Io {
        let top = self.open.pop();
        if top.is_some_and(|o| o.items && o.kind != Kind::Inline) {
            self.indent(w)?;
        }
        w.write_all(bracket)
    }
}

macro_rules! numbers {
    ($($name:ident: $t:ty),*) => {$(
        fn $name<W: ?Sized + Write>(&mut self, w: &mut W, x: $t) -> Io {
            self.value(w, true)?;
            write!(w, "{x}")
        }
    )*};
}

impl Formatter for Layout {
    numbers!(write_i8: i8, write_i16: i16, write_i32: i32, write_i64: i64, write_i128: i128);
    numbers!(write_u8: u8, write_u16: u16, write_u32: u32, write_u64: u64, write_u128: u128);
    numbers!(write_f32: f32, write_f64: f64, write_number_str: &str);

    fn write_null<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        self.value(w, true)?;
        w.write_all(b"null")
    }

    fn write_bool<W: ?Sized + Write>(&mut self, w: &mut W, b: bool) -> Io {
        self.value(w, false)?;
        w.write_all(if b { b"true" } else { b"false" })
    }

    fn begin_string<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        self.value(w, false)?;
        w.write_all(b"\"")
    }

    /// As serde_json's, except backspace and form feed, which trajred spells `\u0008`
    /// and `\u000c` as it does every other control character but `\n`, `\r` and `\t`.
    fn write_char_escape<W: ?Sized + Write>(&mut self, w: &mut W, e: CharEscape) -> Io {
        let text = match e {
            CharEscape::Quote => "\\\"".to_string(),
            CharEscape::ReverseSolidus => "\\\\".to_string(),
            CharEscape::Solidus => "\\/".to_string(),
            CharEscape::LineFeed => "\\n".to_string(),
            CharEscape::CarriageReturn => "\\r".to_string(),
            CharEscape::Tab => "\\t".to_string(),
            CharEscape::Backspace => "\\u0008".to_string(),
            CharEscape::FormFeed => "\\u000c".to_string(),
            CharEscape::AsciiControl(b) => format!("\\u{b:04x}"),
        };
        w.write_all(text.as_bytes())
    }

    fn write_raw_fragment<W: ?Sized + Write>(&mut self, w: &mut W, fragment: &str) -> Io {
        self.value(w, false)?;
        w.write_all(fragment.as_bytes())
    }

    fn begin_array<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        self.begin(w, Kind::Array, b"[")
    }

    fn end_array<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        self.end(w, b"]")
    }

    fn begin_array_value<W: ?Sized + Write>(&mut self, _: &mut W, first: bool) -> Io {
        if let Some(top) = self.open.last_mut() {
            top.due = Some(first);
        }
        Ok(())
    }

    fn end_array_value<W: ?Sized + Write>(&mut self, _: &mut W) -> Io {
        Ok(())
    }

    fn begin_object<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        self.begin(w, Kind::Object, b"{")
    }

    fn end_object<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        self.end(w, b"}")
    }

    fn begin_object_key<W: ?Sized + Write>(&mut self, w: &mut W, first: bool) -> Io {
        if let Some(top) = self.open.last_mut() {
            top.items = true;
        }
        if !first {
            w.write_all(b",")?;
        }
        self.indent(w)
    }

    fn begin_object_value<W: ?Sized + Write>(&mut self, w: &mut W) -> Io {
        w.write_all(b": ")
    }

    fn end_object_value<W: ?Sized + Write>(&mut self, _: &mut W) -> Io {
        Ok(())
    }
}

/// `value` as JSON text in trajred's [`Layout`], ending with a newline.
pub fn to_text(value: &Value) -> String {
    let mut bytes = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut bytes, Layout::default());
    // Serialising a `Value` into memory cannot fail: its keys are strings.
    if serde::Serialize::serialize(value, &mut ser).is_err() {
        bytes.clear();
    }
    bytes.push(b'\n');
    String::from_utf8(bytes).unwrap_or_default()
}

fn xy(p: &nalgebra::Point2<f64>) -> Value {
    json!([p.x, p.y])
}

/// The JSON description of an obstacle, in world coordinates.
pub fn obstacle(o: &Obstacle) -> Value {
    let mut j = json!({
        "shape": o.kind(),
        "center_m": xy(&o.center()),
    });
    let more = match o {
        Obstacle::Ball { radius, .. } => json!({ "radius_m": radius }),
        Obstacle::Cuboid {
            half_extents,
            angle,
            ..
        } => json!({
            "half_extents_m": [half_extents.x, half_extents.y],
            "angle_rad": angle,
        }),
        Obstacle::Capsule { a, b, radius } => json!({
            "segment_m": [xy(a), xy(b)],
            "radius_m": radius,
        }),
        Obstacle::Polygon { vertices } => {
            json!({ "vertices_m": vertices.iter().map(xy).collect::<Vec<_>>() })
        }
    };
    extend(&mut j, more);
    j
}

/// Appends the keys of the object `more` to the object `j`, in order.
pub(crate) fn extend(j: &mut Value, more: Value) {
    if let (Value::Object(j), Value::Object(more)) = (j, more) {
        j.extend(more);
    }
}

/// The JSON description of an arm: `base_m` and, per link, `length_m`, `com_m`,
/// `mass_kg`, `inertia_kgm2`, `radius_m`.
pub fn robot(r: &crate::model::arm::Robot) -> Value {
    arm(&r.base, &r.links)
}

/// An arm of any number of links: its base and per-link parameters (SI).
pub fn arm(base: &nalgebra::Point2<f64>, links: &[crate::model::arm::Link]) -> Value {
    let links: Vec<Value> = links
        .iter()
        .map(|l| {
            json!({
                "length_m": l.length,
                "com_m": l.com,
                "mass_kg": l.mass,
                "inertia_kgm2": l.inertia,
                "radius_m": l.radius,
            })
        })
        .collect();
    json!({ "base_m": xy(base), "links": links })
}

/// The results of one run: outcome, errors, clearances, filter and planner counts;
/// with moving obstacles also `evasions` (bursts of filter action in the hold,
/// [`Episode::evasions`]).
fn results(e: &Episode) -> Value {
    let mut j = json!({
        "outcome": e.outcome.name(),
        "final_error_m": e.final_error,
        "goal_error_m": e.goal_error,
        "final_speed_mps": e.final_speed,
        "min_clearance_m": e.min_clearance,
        "contact_steps": e.contact_steps,
        "filter_interventions": e.filter_interventions,
        "filter_peak_dnu_mps2": e.filter_peak_dnu,
        "filter_infeasible_steps": e.filter_infeasible,
        "peak_torque_nm": e.peak_torque,
        "link_torques": link_torques(e),
        "peak_tracking_error_m": e.peak_tracking_error,
        "plan_min_clearance_m": e.plan_min_clearance,
        "plan_effort_m2ps3": e.plan_effort,
        "pre_iterations": e.pre_iterations,
        "iterations": e.iterations,
        "step_size": e.step_size,
    });
    if e.scenario.has_moving_obstacles() {
        extend(&mut j, json!({ "evasions": e.evasions }));
    }
    j
}

/// The run's set-up: times, samples, gravity, start, target and goal.
fn set_up(e: &Episode, csv: &str) -> Value {
    let s = &e.scenario;
    let mut j = json!({
        "csv": csv,
        "dt_s": s.dt,
        "duration_s": s.duration,
        "hold_s": s.hold,
        "replans": e.replans,
        "samples": s.samples,
        "gravity_mps2": s.gravity,
        "start_q_rad": [s.start_q[0], s.start_q[1]],
        "start_m": xy(&s.start_position()),
        "target_m": xy(&s.target),
        "goal_m": xy(&e.goal),
    });
    extend(&mut j, stretch(e));
    j
}

/// Per link, the peak commanded torque of the joint that drives it and its limit:
/// `peak_torque_nm`, `torque_limit_nm` (`null` when the scenario gives none) and
/// `exceeds_limit` (the command was above it: the motor saturated). When the scenario
/// sets some limit, also `plan_peak_torque_nm` (the plan's largest |Γ| at its samples)
/// and the rows that met a limit: `saturated_steps`, `joint_limit_steps`,
/// `speed_limit_steps`.
fn link_torques(e: &Episode) -> Value {
    super::table::link_torques(e)
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let mut j = json!({
                "peak_torque_nm": t.peak,
                "torque_limit_nm": t.limit,
                "exceeds_limit": t.exceeded,
            });
            if e.scenario.has_limits() {
                let steps = &e.limit_steps[i];
                extend(
                    &mut j,
                    json!({
                        "plan_peak_torque_nm": e.plan_peak_torque[i],
                        "saturated_steps": steps.saturated,
                        "joint_limit_steps": steps.joint_limit,
                        "speed_limit_steps": steps.speed_limit,
                    }),
                );
            }
            j
        })
        .collect()
}

/// `robot(&s.robot)`, with each link's limits (`torque_limit_nm`, `joint_limits_rad`,
/// `velocity_limit_radps`, `null` where none) when the scenario sets some limit.
fn robot_with_limits(s: &crate::scenario::Scenario) -> Value {
    let mut j = robot(&s.robot);
    if !s.has_limits() {
        return j;
    }
    if let Some(Value::Array(links)) = j.get_mut("links") {
        for (i, l) in links.iter_mut().enumerate() {
            extend(
                l,
                json!({
                    "torque_limit_nm": s.torque_limits[i],
                    "joint_limits_rad": s.joint_limits[i],
                    "velocity_limit_radps": s.velocity_limits[i],
                }),
            );
        }
    }
    j
}

/// The keys a limit block adds to `blocked`: `joint` (1 at the base) and
/// `least_duration_s` (the shortest feasible horizon, [`crate::run::least_duration`];
/// `null`: no horizon is feasible, or the block is one no horizon changes); none for
/// the other reasons.
fn limit_block(b: &crate::run::Blocked, least: Option<f64>) -> Value {
    match b.reason.joint() {
        Some(joint) => json!({ "joint": joint + 1, "least_duration_s": least }),
        None => json!({}),
    }
}

/// The keys of a scenario that may `stretch` (none otherwise): `least_duration_s`,
/// `stretched_to_s` (the horizon run, [`crate::run::stretch_duration`]; `null`: not
/// stretched) and `stretch_plans` (the plans the bisections built, count;
/// [`crate::run::least_duration`]).
fn stretch(e: &Episode) -> Value {
    if !e.scenario.stretch {
        return json!({});
    }
    json!({
        "least_duration_s": e.stretch.least_duration,
        "stretched_to_s": e.stretch.stretched_to,
        "stretch_plans": e.stretch.plans,
    })
}

/// A via point's result: `time_s`, `position_m`, `position_error_m`,
/// `velocity_error_mps` (at its time) and `met`.
pub(super) fn via(v: &crate::run::ViaResult) -> Value {
    json!({
        "time_s": v.time,
        "position_m": xy(&v.position),
        "position_error_m": v.position_error,
        "velocity_error_mps": v.velocity_error,
        "met": v.met,
    })
}

/// Why a run stopped short, if it did (`blocked` and `stopped`), its via points and
/// what the global route did.
fn short(e: &Episode) -> Value {
    let s = &e.scenario;
    json!({
        "blocked": e.blocked.as_ref().map(|b| {
            let mut j = json!({
            "reason": b.reason.name(),
            "message": b.describe(s.margin, &s.target),
            "obstacle": b.obstacle,
            "obstacles": b.obstacles,
            "via_index": match b.reason {
                crate::run::BlockReason::ViaInObstacle { via } => Some(via),
                _ => None,
            },
            "clearance_at_target_m": b.clearance_at_target,
            "stop_m": xy(&b.stop),
            });
            extend(&mut j, limit_block(b, e.stretch.least_duration));
            j
        }),
        "via": e.vias.iter().map(via).collect::<Vec<_>>(),
        "route": {
            "searched": e.route.searched,
            "seeded": e.route.seeded,
        },
        "stopped": e.stopped.as_ref().map(|st| json!({
            "obstacle": st.obstacle,
            "link": st.link,
            "final_clearance_m": st.final_clearance,
            "goal_error_m": st.goal_error,
        })),
    })
}

/// The controller's estimate, gains and filter, the stress and the obstacles.
fn settings(e: &Episode) -> Value {
    let s = &e.scenario;
    let c = &s.controller;
    json!({
        "robot": robot_with_limits(s),
        "estimate": {
            "mass_scale": s.mass_scale,
            "inertia_scale": s.inertia_scale,
        },
        "controller": {
            "kp_per_s2": c.kp,
            "kd_per_s": c.kd,
            "iterations_per_sample": c.iterations_per_sample,
            "pre_iterations_max": c.pre_iterations_max,
            "convergence_m": c.convergence,
            "step_scale": s.step_scale,
            "cost": s.cost.name(),
            "objective": s.objective.name(),
            "margin_m": s.margin,
            "safety_filter": c.safety.enabled,
            "safety_distance_m": c.safety.distance,
            "safety_activation_m": c.safety.activation,
            "safety_k1_per_s": c.safety.k1,
            "safety_k0_per_s2": c.safety.k0,
            "safety_joint_accel_max_radps2": c.safety.joint_accel_max,
        },
        "stress": {
            "q_noise_rad": s.stress.q_noise,
            "qd_noise_rad_per_s": s.stress.qd_noise,
            "torque_noise_nm": s.stress.torque_noise,
            "seed": s.stress.seed,
        },
        "obstacles": s
            .obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let mut j = obstacle(o);
                extend(&mut j, motion(&s.motion_of(k)));
                j
            })
            .collect::<Vec<_>>(),
        "obstacle_prediction": s.obstacle_prediction.name(),
    })
}

/// The JSON description of an obstacle's motion: `motion` and its keys (as in scenario
/// files; `center_m` is the reference centre `c₀`, for waypoints the first one's),
/// `appear_s` and `vanish_s` (`null`: never).
pub fn motion(m: &crate::geometry::motion::ObstacleMotion) -> Value {
    use crate::geometry::motion::Motion;
    let mut j = json!({ "motion": m.motion.name() });
    let more = match &m.motion {
        Motion::Static => json!({}),
        Motion::ConstantVelocity { velocity } => {
            json!({ "velocity_mps": [velocity.x, velocity.y] })
        }
        Motion::Sinusoid {
            amplitude,
            period,
            phase,
        } => json!({
            "amplitude_m": [amplitude.x, amplitude.y],
            "period_s": period,
            "phase_rad": phase,
        }),
        Motion::Waypoints { points } => json!({
            "waypoints_offset_m": points
                .iter()
                .map(|(t, c)| json!({ "time_s": t, "offset_m": [c.x, c.y] }))
                .collect::<Vec<_>>(),
        }),
    };
    extend(&mut j, more);
    extend(
        &mut j,
        json!({
            "appear_s": m.appear,
            "vanish_s": if m.vanish.is_finite() { json!(m.vanish) } else { Value::Null },
        }),
    );
    j
}

/// The summary object of one run; `csv` is the name of its CSV file.
pub fn episode(e: &Episode, csv: &str) -> Value {
    let mut j = json!({
        "name": e.scenario.name,
        "description": e.scenario.description,
    });
    extend(&mut j, results(e));
    extend(&mut j, set_up(e, csv));
    extend(&mut j, short(e));
    extend(&mut j, settings(e));
    j
}

/// The whole `summary.json` text for runs and their CSV file names.
pub fn summary(runs: &[(&Episode, String)]) -> String {
    let list: Vec<Value> = runs.iter().map(|(e, csv)| episode(e, csv)).collect();
    to_text(&json!({ "scenarios": list }))
}

/// [`summary`] with, in the entry of each run that had more than one trial, its
/// `trials` array ([`super::trials::json`]); the same text as [`summary`] without.
pub fn summary_with_trials(
    runs: &[(&Episode, String)],
    trials: &[Option<&[crate::run::TrialRow]>],
) -> String {
    let list: Vec<Value> = runs
        .iter()
        .zip(trials)
        .map(|((e, csv), t)| {
            let mut v = episode(e, csv);
            if let (Some(t), Value::Object(map)) = (t.filter(|t| t.len() > 1), &mut v) {
                map.insert("trials".into(), super::trials::json(t));
            }
            v
        })
        .collect();
    to_text(&json!({ "scenarios": list }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The expected text is the layout of the hand-written writer that `Layout`
    /// replaced (commit cc2b95b), which every JSON file of trajred had.
    #[test]
    fn layout_matches_trajreds_json() {
        let v = json!({
            "numbers": [1.5, f64::NAN, 1e-12, -0.0, 3],
            "empty": [],
            "none": {},
            "nested": [[1.0, 2.0], []],
            "objects": [{ "a": true, "b": null }],
            "text": "tab\tquote\"\u{8}\u{c}\u{1f}",
        });
        let want = "{\n  \"numbers\": [1.5, null, 0.000000000001, -0, 3],\n  \"empty\": [],\n  \"none\": {},\n  \"nested\": [\n    [1, 2],\n    []\n  ],\n  \"objects\": [\n    {\n      \"a\": true,\n      \"b\": null\n    }\n  ],\n  \"text\": \"tab\\tquote\\\"\\u0008\\u000c\\u001f\"\n}\n";
        assert_eq!(to_text(&v), want);
    }
}
