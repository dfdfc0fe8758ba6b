//! A JSON Schema (draft-07) of the scenario format, from one table of keys: for each
//! table of a scenario file its keys, with type, unit, default and meaning. `trajred
//! schema` prints it; editors such as VS Code with Even Better TOML then check and
//! complete scenario files.
//!
//! The schema checks shape (types, allowed keys, two-element pairs, the obstacle shapes
//! and the keys each shape allows);
//! [`super::Scenario::from_toml`] still checks meaning (ranges, reachability, geometry).
//! `tests/schema.rs` holds it to the parser: the same keys in every table, the
//! defaults it states are the ones the parser applies, and every built-in scenario passes.

use crate::model::chain::{MAX_LINKS, MIN_LINKS};
use serde_json::{json, Map, Value};

/// What a key holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A finite number (TOML integer or float).
    Number,
    /// A whole number (TOML integer).
    Whole,
    /// An array of exactly two numbers `[x, y]`.
    Pair,
    /// An array of pairs.
    Pairs,
    /// An array of 2 to 6 numbers, one per joint.
    Angles,
    /// A string.
    Text,
    /// One of the listed strings.
    Choice(&'static [&'static str]),
    /// `true` or `false`.
    Bool,
}

/// One key of a table.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    /// The key as written in the file.
    pub name: &'static str,
    /// What it holds.
    pub kind: Kind,
    /// Its unit, in words (`"m"`, `"1/s²"`, `"count"`), or `"–"` for none.
    pub unit: &'static str,
    /// The default as a TOML value (`"0.6"`, `"[0, 0]"`, `"\"default\""`), or the words
    /// for a default that is not one value (`"file stem"`), or `""` for none.
    pub default: &'static str,
    /// What it means.
    pub about: &'static str,
}

/// One table of a scenario file: `[NAME]`, or `[[NAME]]` when `many`.
#[derive(Clone, Copy, Debug)]
pub struct Table {
    /// The key path of the table (`"robot.links"`); `""` for the top level.
    pub path: &'static str,
    /// An array of tables (`[[NAME]]`).
    pub many: bool,
    /// What it holds.
    pub about: &'static str,
    /// Its keys, in file-format order.
    pub keys: &'static [Key],
}

/// The obstacle shapes (`obstacles[].shape`).
pub const SHAPES: &[&str] = &["ball", "cuboid", "capsule", "polygon"];

const fn key(
    name: &'static str,
    kind: Kind,
    unit: &'static str,
    default: &'static str,
    about: &'static str,
) -> Key {
    Key {
        name,
        kind,
        unit,
        default,
        about,
    }
}

use Kind::{Angles, Bool, Choice, Number, Pair, Pairs, Text, Whole};

/// Every table of a scenario file and its keys: the one source of the schema. A table's
/// parent comes before it.
#[rustfmt::skip]
pub const TABLES: &[Table] = &[
    Table {
        path: "",
        many: false,
        about: "A trajred scenario: a two-link arm, a point-to-point task and obstacles.",
        keys: &[
            key("name", Text, "–", "file stem", "Names the output files; ASCII letters, digits, '_' and '-'."),
            key("description", Text, "–", "\"\"", "One line shown by `trajred list`."),
            key("duration_s", Number, "s", "0.6", "The horizon T: a whole multiple of dt_s, at most 100000 samples."),
            key("dt_s", Number, "s", "0.001", "The control sample h: one torque, held over it, and one engine step."),
            key("gravity_mps2", Number, "m/s²", "0", "Gravity along −y (0: a horizontal plane)."),
            key("stretch", Bool, "–", "false", "When the plan over duration_s breaks a torque, joint or speed limit, run over the shortest horizon whose plan keeps half its margin inside the limits (stretched_to_s, found by bisection to 1 ms from the least duration; via times scaled with it)."),
        ],
    },
    Table {
        path: "engine",
        many: false,
        about: "The physics engine.",
        keys: &[key("substeps_per_sample", Whole, "count", "16", "Engine substeps of h/k per control sample, 1 … 1000.")],
    },
    Table {
        path: "learning",
        many: false,
        about: "Learning across trials: the scene run again from the same start, each trial's target errors correcting the next (`trajred run --trials`).",
        keys: &[
            key("trials", Whole, "count", "1", "Trials run, 1 … 100 (1: once, no learning)."),
            key("gain", Number, "1", "1", "The learning gain β of ν_R ← ν_R + β (ΦG)† e, in (0, 2); 1 is the model-exact step."),
        ],
    },
    Table {
        path: "robot",
        many: false,
        about: "The arm: its base and its links.",
        keys: &[key("base_m", Pair, "m", "[0, 0]", "The base joint position [x, y].")],
    },
    Table {
        path: "robot.links",
        many: true,
        about: "2 to 6 links, from the base out (more than two: `trajred dynamics` only, so far). A key left out keeps the Table I value of that link (link 2's for links 3 to 6).",
        keys: &[
            key("length_m", Number, "m", "Table I: 1.93, 1.52", "Link length, > 0."),
            key("com_m", Number, "m", "Table I: 0.165, 0.19", "Centre of mass, from the link's joint, on the link."),
            key("mass_kg", Number, "kg", "Table I: 0.31, 0.34", "Link mass, > 0."),
            key("inertia_kgm2", Number, "kg·m²", "Table I: 0.0141, 0.0188", "Inertia about the centre of mass, > 0."),
            key("radius_m", Number, "m", "0.015", "Radius of the link's collision capsule, > 0."),
            key("torque_limit_nm", Number, "N·m", "none", "Torque limit of the joint that drives the link, > 0: the motor saturates at it, and a limit below the holding torque at the target blocks the run."),
            key("joint_limits_rad", Pair, "rad", "none", "End stops [lo, hi] of the joint that drives the link (its own angle, q2 relative to link 1), lo < hi; the start must lie within them."),
            key("velocity_limit_radps", Number, "rad/s", "none", "Speed limit of the joint that drives the link, > 0; checked and counted (speed_limit_steps)."),
        ],
    },
    Table {
        path: "start",
        many: false,
        about: "The start pose, at rest.",
        keys: &[key("q_rad", Angles, "rad", "[0.7853981633974483, 1.5707963267948966]", "Start joint angles [q1, q2, …], one per link, each relative to the previous link (default [π/4, π/2], then 0); not at a kinematic singularity (two links: sin q2 ≠ 0).")],
    },
    Table {
        path: "target",
        many: false,
        about: "The final target, reached at rest at T; give offset_m or position_m.",
        keys: &[
            key("offset_m", Pair, "m", "", "Target relative to the start end-effector."),
            key("position_m", Pair, "m", "", "Absolute target position; must be in reach."),
        ],
    },
    Table {
        path: "via",
        many: true,
        about: "Optional via points.",
        keys: &[
            key("time_s", Number, "s", "", "When: a multiple of dt_s, at least 2 samples from the start and from other via points."),
            key("position_m", Pair, "m", "", "Where the end-effector passes."),
            key("velocity_mps", Pair, "m/s", "[0, 0]", "End-effector velocity there."),
        ],
    },
    Table {
        path: "obstacles",
        many: true,
        about: "Obstacles, any number. Placed by center_m, or by path_fraction and path_offset_m along the start–target path.",
        keys: &[
            key("shape", Choice(SHAPES), "–", "", "The shape; it decides which of the size keys apply."),
            key("center_m", Pair, "m", "", "Absolute centre."),
            key("path_fraction", Number, "1", "", "Centre at S + s·(T − S) + o·n along the start–target path: s."),
            key("path_offset_m", Number, "m", "0", "o: the offset along n, the unit normal 90° left of the path."),
            key("radius_m", Number, "m", "", "ball, capsule: the radius."),
            key("half_extents_m", Pair, "m", "", "cuboid: half width and half height."),
            key("angle_rad", Number, "rad", "0", "cuboid, capsule: rotation counter-clockwise about the centre."),
            key("half_length_m", Number, "m", "", "capsule: half the length of its axis."),
            key("vertices_m", Pairs, "m", "", "polygon: offsets from the centre, strictly convex, counter-clockwise."),
            key("motion", Choice(&["static", "constant_velocity", "sinusoid", "waypoints"]), "–", "\"static\"", "How the centre moves (translation only; the shape keeps its angle)."),
            key("velocity_mps", Pair, "m/s", "", "constant_velocity: the centre's velocity; center_m (or the path placement) is the centre at t = 0."),
            key("amplitude_m", Pair, "m", "", "sinusoid: c(t) = center + amplitude · sin(2πt/period_s + phase_rad)."),
            key("period_s", Number, "s", "", "sinusoid: the period, > 0."),
            key("phase_rad", Number, "rad", "0", "sinusoid: the phase at t = 0."),
            key("appear_s", Number, "s", "0", "The obstacle exists from this time on (≥ 0)."),
            key("vanish_s", Number, "s", "never", "The obstacle does not exist after this time."),
        ],
    },
    Table {
        path: "obstacles.waypoints",
        many: true,
        about: "motion = \"waypoints\": the centre moves piecewise-linearly between these, holding the first before its time and the last after; no center_m on the obstacle.",
        keys: &[
            key("time_s", Number, "s", "", "When the centre is here; strictly increasing, the first ≥ 0."),
            key("center_m", Pair, "m", "", "The centre at time_s."),
        ],
    },
    Table {
        path: "controller",
        many: false,
        about: "The controller; the preset's values, overridden by the keys given.",
        keys: &[
            key("preset", Choice(&["default", "paper"]), "–", "\"default\"", "\"paper\": r = 1, no iterations before motion, K_p = K_d = 50, the clear objective."),
            key("kp_per_s2", Number, "1/s²", "400", "Feedback gain K_p (eq. 29)."),
            key("kd_per_s", Number, "1/s", "40", "Feedback gain K_d (eq. 29)."),
            key("iterations_per_sample", Whole, "count", "1", "Learning iterations r per control sample."),
            key("pre_iterations_max", Whole, "count", "5000", "Iterations allowed before motion (stops once converged)."),
            key("convergence_m", Number, "m", "1e-7", "Converged: no planned position moves more than this in an iteration."),
            key("step_scale", Number, "1", "1", "Gradient step as a fraction of 1/L (eq. 25 allows up to 2)."),
            key("cost", Choice(&["whole_arm", "paper"]), "–", "\"whole_arm\"", "\"whole_arm\": exact clearance of both links; \"paper\": eq. 32, end-effector."),
            key("objective", Choice(&["effort", "clear"]), "–", "\"effort\"", "\"effort\": least effort with every sample clear by the margin; \"clear\": learn until clear (the paper preset's default)."),
            key("margin_m", Number, "m", "0.01", "The whole-arm cost acts below this clearance."),
            key("paper_sigma_m", Number, "m", "0.02", "Edge width σ of the paper's potential."),
            key("safety_filter", Bool, "–", "true", "The safety filter between the learned command and the torque."),
            key("safety_distance_m", Number, "m", "0.002", "d_s: the clearance the filter keeps."),
            key("safety_activation_m", Number, "m", "0.008", "d_a: pairs closer than this (or closing fast) are constrained."),
            key("safety_k1_per_s", Number, "1/s", "600", "Barrier gain k₁ (default: a double pole at 300 1/s, or 0.3/dt_s when dt_s > 1 ms); k₁² ≥ 4k₀."),
            key("safety_k0_per_s2", Number, "1/s²", "90000", "Barrier gain k₀ (default: a double pole at 300 1/s, or 0.3/dt_s when dt_s > 1 ms); fastest pole ≤ 0.5/dt_s."),
            key("safety_joint_accel_max_radps2", Number, "rad/s²", "1000", "q̈̄: bound on each joint's acceleration of the filter's command when it acts; its sampled-data barrier counts on braking with half of it."),
            key("obstacle_prediction", Choice(&["constant_velocity", "frozen", "known"]), "–", "\"constant_velocity\"", "What the planner and filter assume of a moving obstacle's future, from its measured pose and velocity: constant velocity, frozen where it is, or its true motion (an upper bound for comparison)."),
            key("online", Choice(&["learn", "replan"]), "–", "\"learn\"", "What the planner does at each sample among moving obstacles: \"learn\", iterations_per_sample learning iterations; \"replan\", a re-plan warm-started from the previous sample's and iterated until converged (at most 10 iterations a sample)."),
            key("joint_task", Choice(&["clearance", "posture", "none"]), "–", "\"clearance\" (n > 2)", "Arms of 3 to 6 links: the secondary task of the null-space torque Γ_N = (I − J̄J)ᵀτ (eq. 7), always with damping of the internal motion; \"clearance\" (whole-arm clearance gradient: damping only while n-link scenes have no obstacles), \"posture\" (pull toward posture_q_rad) or \"none\"."),
            key("posture_q_rad", Angles, "rad", "the start (n > 2)", "Arms of 3 to 6 links: the posture q* the \"posture\" joint task pulls toward, one angle per link."),
            key("joint_task_kp_per_s2", Number, "1/s²", "100 (n > 2)", "Arms of 3 to 6 links: gain k_N of the joint task (the posture's pull, the clearance task's spring on each close distance)."),
            key("joint_task_kd_per_s", Number, "1/s", "20 (n > 2)", "Arms of 3 to 6 links: damping d_N of the internal motion, in every joint task."),
        ],
    },
    Table {
        path: "estimate",
        many: false,
        about: "The controller's model error (the engine keeps the truth).",
        keys: &[
            key("mass_scale", Number, "1", "1", "The controller's link masses over the true ones, > 0."),
            key("inertia_scale", Number, "1", "1", "The controller's link inertias over the true ones, > 0."),
        ],
    },
    Table {
        path: "outcome",
        many: false,
        about: "How a run is judged.",
        keys: &[
            key("position_tolerance_m", Number, "m", "0.001", "`reached` needs the end-effector this close to the target."),
            key("speed_tolerance_mps", Number, "m/s", "0.01", "`reached` needs the end-effector this slow."),
            key("hold_s", Number, "s", "0", "Keep holding the goal this long after T before judging (a multiple of dt_s)."),
        ],
    },
    Table {
        path: "stress",
        many: false,
        about: "Seeded noise and disturbances.",
        keys: &[
            key("q_noise_rad", Number, "rad", "0", "σ of the noise on the measured q."),
            key("qd_noise_rad_per_s", Number, "rad/s", "0", "σ of the noise on the measured q̇."),
            key("torque_noise_nm", Number, "N·m", "0", "σ of a white torque disturbance per joint, held over each sample."),
            key("seed", Whole, "count", "0", "Seed of the noise streams, 0 … 2^53."),
        ],
    },
];

/// The JSON Schema of one value of `kind`, with `description` and, where the default
/// is one TOML value, `default`.
fn value_schema(k: &Key) -> Value {
    let mut s = match k.kind {
        Number => json!({"type": "number"}),
        Whole => json!({"type": "integer"}),
        Pair => pair(),
        Angles => {
            json!({"type": "array", "items": {"type": "number"}, "minItems": MIN_LINKS, "maxItems": MAX_LINKS})
        }
        Pairs => json!({"type": "array", "items": pair()}),
        Text => json!({"type": "string"}),
        Choice(options) => json!({"type": "string", "enum": options}),
        Bool => json!({"type": "boolean"}),
    };
    let default = if k.default.is_empty() {
        "none".to_string()
    } else {
        k.default.to_string()
    };
    let unit = if k.unit == "–" {
        String::new()
    } else {
        format!(" Unit: {}.", k.unit)
    };
    let obj = s.as_object_mut().expect("a schema is an object");
    obj.insert(
        "description".into(),
        format!("{}{unit} Default: {default}.", k.about).into(),
    );
    if let Some(v) = default_value(k.default) {
        obj.insert("default".into(), v);
    }
    s
}

/// `[x, y]`: exactly two numbers.
fn pair() -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2})
}

/// The default as a JSON value, when it is one TOML value.
pub fn default_value(default: &str) -> Option<Value> {
    let doc: toml::Table = format!("v = {default}").parse().ok()?;
    serde_json::to_value(doc.get("v")?).ok()
}

/// The schema of a table (an object) and of the tables below it.
fn table_schema(t: &Table) -> Value {
    let mut props = Map::new();
    for k in t.keys {
        props.insert(k.name.into(), value_schema(k));
    }
    for child in children(t.path) {
        let name = child.path.rsplit('.').next().unwrap_or(child.path);
        let object = table_schema(child);
        let v = if child.many {
            let mut a = json!({"type": "array", "description": child.about, "items": object});
            if child.path == "robot.links" {
                a["minItems"] = MIN_LINKS.into();
                a["maxItems"] = MAX_LINKS.into();
            }
            a
        } else {
            object
        };
        props.insert(name.into(), v);
    }
    let mut s = json!({"type": "object", "description": t.about});
    s["properties"] = Value::Object(props);
    s["additionalProperties"] = false.into();
    if t.path == "obstacles" {
        s["required"] = json!(["shape"]);
        s["allOf"] = SHAPES.iter().map(|shape| shape_keys(shape)).collect();
    }
    if t.path.is_empty() {
        s["required"] = json!(["target"]);
    }
    s
}

/// An obstacle of `shape` has only its own keys (those the parser allows it,
/// `raw::obstacle_keys`).
fn shape_keys(shape: &str) -> Value {
    let mut keys = super::raw::obstacle_keys(shape).unwrap_or_default();
    keys.extend(super::raw::MOTION_KEYS);
    json!({
        "if": {"properties": {"shape": {"const": shape}}, "required": ["shape"]},
        "then": {"propertyNames": {"enum": keys}},
    })
}

/// The tables directly below `path`.
pub(super) fn children(path: &'static str) -> impl Iterator<Item = &'static Table> {
    TABLES.iter().filter(move |t| {
        let parent = t.path.rsplit_once('.').map_or("", |(p, _)| p);
        !t.path.is_empty() && parent == path
    })
}

/// The JSON Schema (draft-07) of a scenario file.
pub fn schema() -> Value {
    let mut s = json!({
        "$schema": "http://json-schema.org/draft-07/schema#",
        "title": "trajred scenario",
    });
    if let (Some(o), Value::Object(body)) = (s.as_object_mut(), table_schema(&TABLES[0])) {
        o.extend(body);
    }
    s
}

/// The schema as `trajred schema` prints it: pretty JSON and a newline, the same bytes
/// every time.
pub fn schema_text() -> String {
    let mut text = serde_json::to_string_pretty(&schema()).expect("a JSON value prints");
    text.push('\n');
    text
}
