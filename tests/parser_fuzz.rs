//! The scenario parser never panics: seeded random bytes, random TOML documents built
//! from the schema's keys with values of every type and edge (NaN, ±inf, −0, huge,
//! tiny, wrong types, wrong shapes), and random edits of the built-in scenario files.
//! Every answer is either a scenario that passes its own whole-scenario check again, or
//! an error whose text is one line naming the file.

use toml::{Table, Value};
use trajred::scenario::{Scenario, BUILT_IN};

use crate::common;
use common::Rng;

/// The keys of an obstacle table, `shape` first.
const OBSTACLE_KEYS: [&str; 9] = [
    "shape",
    "center_m",
    "path_fraction",
    "path_offset_m",
    "radius_m",
    "half_extents_m",
    "angle_rad",
    "half_length_m",
    "vertices_m",
];

/// Checks one answer of the parser.
fn check(file: &str, text: &str) -> bool {
    match Scenario::from_toml(file, text) {
        Ok(s) => {
            assert!(s.dt > 0.0 && s.dt.is_finite(), "{file}: dt {}", s.dt);
            assert!(s.samples >= 1 && s.samples <= trajred::scenario::MAX_SAMPLES);
            assert!(s.samples + s.hold_samples <= 1_000_000);
            assert!(s.duration.is_finite() && s.start_q.iter().all(|x| x.is_finite()));
            assert!(s.target.iter().all(|x| x.is_finite()));
            assert!(
                s.check(file).is_ok(),
                "{file}: accepted, then rejected by check"
            );
            true
        }
        Err(e) => {
            let line = e.to_string();
            assert!(line.starts_with(file), "`{line}` does not name {file}");
            assert!(!line.contains('\n'), "`{line}` is not one line");
            assert!(!e.message.is_empty());
            false
        }
    }
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = Rng::new(0x5eed_0001);
    let alphabet = b"[]{}=\"',.#\n \t0123456789-+eE_abcdefghijklmnopqrstuvwxyz";
    for case in 0..4000 {
        let len = rng.below(300);
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                if rng.below(4) == 0 {
                    rng.next_u64() as u8
                } else {
                    *rng.pick(alphabet)
                }
            })
            .collect();
        let text = String::from_utf8_lossy(&bytes);
        check(&format!("bytes{case}.toml"), &text);
    }
}

fn number(rng: &mut Rng) -> Value {
    let edges = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        1e-300,
        1e300,
        -1e300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        f64::MAX,
        0.001,
        0.6,
        0.05,
        2.0,
    ];
    match rng.below(4) {
        0 => Value::Float(*rng.pick(&edges)),
        1 => Value::Float((rng.unit() - 0.3) * 10f64.powi(rng.below(7) as i32 - 4)),
        2 => {
            Value::Integer(*rng.pick(&[0, 1, -1, 2, 600, 1_000_000, 1_000_001, i64::MAX, i64::MIN]))
        }
        _ => Value::Float(rng.unit()),
    }
}

fn value(rng: &mut Rng, depth: usize) -> Value {
    match rng.below(if depth > 1 { 6 } else { 8 }) {
        0..=2 => number(rng),
        3 => Value::String(
            rng.pick(&[
                "ball",
                "cuboid",
                "capsule",
                "polygon",
                "paper",
                "default",
                "whole_arm",
                "",
                "x y",
                "fast",
            ])
            .to_string(),
        ),
        4 => Value::Boolean(rng.below(2) == 0),
        5 => Value::Array((0..rng.below(4)).map(|_| number(rng)).collect()),
        6 => Value::Array(
            (0..rng.below(5))
                .map(|_| Value::Array((0..rng.below(4)).map(|_| number(rng)).collect()))
                .collect(),
        ),
        _ => {
            let mut t = Table::new();
            for _ in 0..rng.below(3) {
                t.insert(
                    rng.pick(&["a", "length_m", "radius_m"]).to_string(),
                    value(rng, depth + 1),
                );
            }
            Value::Table(t)
        }
    }
}

/// A value for `key`, right-typed most of the time.
fn value_for(rng: &mut Rng, key: &str) -> Value {
    if rng.below(3) == 0 {
        return value(rng, 0);
    }
    let pair = |rng: &mut Rng| Value::Array(vec![number(rng), number(rng)]);
    match key {
        "shape" => Value::String(
            rng.pick(&["ball", "cuboid", "capsule", "polygon"])
                .to_string(),
        ),
        "preset" => Value::String(rng.pick(&["paper", "default"]).to_string()),
        "cost" => Value::String(rng.pick(&["paper", "whole_arm"]).to_string()),
        "name" | "description" => Value::String(rng.pick(&["a", "b-1", "bad name"]).to_string()),
        "safety_filter" => Value::Boolean(rng.below(2) == 0),
        k if k.ends_with("_m")
            && (k.contains("center")
                || k.contains("offset_m")
                || k.contains("position")
                || k.contains("base")
                || k.contains("half_extents")) =>
        {
            pair(rng)
        }
        "q_rad" | "velocity_mps" => pair(rng),
        "vertices_m" => Value::Array((0..rng.below(6)).map(|_| pair(rng)).collect()),
        "seed" | "iterations_per_sample" | "pre_iterations_max" => {
            Value::Integer(*rng.pick(&[0, 1, 5, -1, 1 << 53, (1 << 53) + 1, i64::MAX]))
        }
        _ => number(rng),
    }
}

fn table(rng: &mut Rng, keys: &[&str]) -> Table {
    let mut t = Table::new();
    for k in keys {
        if rng.below(2) == 0 {
            t.insert(k.to_string(), value_for(rng, k));
        }
    }
    if rng.below(10) == 0 {
        t.insert("unknown_key".into(), value(rng, 0));
    }
    t
}

fn document(rng: &mut Rng) -> Table {
    let mut root = table(
        rng,
        &["name", "description", "duration_s", "dt_s", "gravity_mps2"],
    );
    let mut section = |rng: &mut Rng, name: &str, keys: &[&str]| {
        if rng.below(3) != 0 {
            root.insert(name.into(), Value::Table(table(rng, keys)));
        }
    };
    section(rng, "start", &["q_rad"]);
    section(rng, "target", &["offset_m", "position_m"]);
    section(
        rng,
        "controller",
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
    );
    section(rng, "estimate", &["mass_scale", "inertia_scale"]);
    section(
        rng,
        "outcome",
        &["position_tolerance_m", "speed_tolerance_mps", "hold_s"],
    );
    section(
        rng,
        "stress",
        &[
            "q_noise_rad",
            "qd_noise_rad_per_s",
            "torque_noise_nm",
            "seed",
        ],
    );
    if rng.below(3) == 0 {
        let mut robot = table(rng, &["base_m"]);
        let links = (0..rng.below(4))
            .map(|_| {
                Value::Table(table(
                    rng,
                    &["length_m", "com_m", "mass_kg", "inertia_kgm2", "radius_m"],
                ))
            })
            .collect();
        robot.insert("links".into(), Value::Array(links));
        root.insert("robot".into(), Value::Table(robot));
    }
    let list = |rng: &mut Rng, keys: &[&str], n: usize| -> Value {
        Value::Array(
            (0..rng.below(n))
                .map(|_| Value::Table(table(rng, keys)))
                .collect(),
        )
    };
    if rng.below(2) == 0 {
        let o = list(rng, &OBSTACLE_KEYS, 4);
        root.insert("obstacles".into(), o);
    }
    if rng.below(4) == 0 {
        let v = list(rng, &["time_s", "position_m", "velocity_mps"], 3);
        root.insert("via".into(), v);
    }
    root
}

/// A valid built-in scenario with one to three keys (anywhere in it, or new ones from
/// the schema) set to random values: reaches the deeper checks.
fn near_valid(rng: &mut Rng) -> Table {
    let (_, text) = rng.pick(&BUILT_IN);
    let mut doc: Table = text.parse().unwrap();
    let sections: [(&str, &[&str]); 7] = [
        ("", &["duration_s", "dt_s", "gravity_mps2", "name"]),
        ("start", &["q_rad"]),
        ("target", &["offset_m", "position_m"]),
        (
            "controller",
            &[
                "preset",
                "kp_per_s2",
                "kd_per_s",
                "iterations_per_sample",
                "step_scale",
                "margin_m",
                "safety_filter",
                "safety_distance_m",
                "safety_activation_m",
                "safety_k1_per_s",
                "safety_k0_per_s2",
                "cost",
            ],
        ),
        ("estimate", &["mass_scale", "inertia_scale"]),
        (
            "outcome",
            &["position_tolerance_m", "speed_tolerance_mps", "hold_s"],
        ),
        (
            "stress",
            &[
                "q_noise_rad",
                "qd_noise_rad_per_s",
                "torque_noise_nm",
                "seed",
            ],
        ),
    ];
    for _ in 0..1 + rng.below(3) {
        let (section, keys) = *rng.pick(&sections);
        let key = *rng.pick(keys);
        let v = value_for(rng, key);
        if section.is_empty() {
            doc.insert(key.into(), v);
        } else if let Value::Table(t) = doc
            .entry(section)
            .or_insert_with(|| Value::Table(Table::new()))
        {
            t.insert(key.into(), v);
        }
    }
    if rng.below(3) == 0 {
        let mut o = table(rng, &OBSTACLE_KEYS[1..]);
        o.insert("shape".into(), value_for(rng, "shape"));
        let list = doc
            .entry("obstacles")
            .or_insert_with(|| Value::Array(Vec::new()));
        if let Value::Array(a) = list {
            a.push(Value::Table(o));
        }
    }
    doc
}

#[test]
fn random_toml_documents_never_panic() {
    let mut rng = Rng::new(0x5eed_0002);
    let mut accepted = 0;
    let n = 6000;
    for case in 0..n {
        let doc = if case % 2 == 0 {
            document(&mut rng)
        } else {
            near_valid(&mut rng)
        };
        let text = doc.to_string();
        accepted += usize::from(check(&format!("doc{case}.toml"), &text));
    }
    // Most random documents are rejected; some must get through, or the generator only
    // exercises the first checks.
    assert!(accepted > 0, "no random document was accepted");
    println!("{accepted} of {n} random documents accepted");
}

#[test]
fn random_edits_of_the_built_in_files_never_panic() {
    let mut rng = Rng::new(0x5eed_0003);
    let mut accepted = 0;
    for case in 0..3000 {
        let (_, text) = rng.pick(&BUILT_IN);
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        for _ in 0..1 + rng.below(3) {
            let i = rng.below(lines.len());
            match rng.below(5) {
                0 => {
                    lines.remove(i);
                }
                1 => {
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
                2 => {
                    // Replace a number-looking token by an edge value.
                    let edge =
                        rng.pick(&["nan", "-inf", "0", "-1", "1e308", "\"x\"", "[]", "true"]);
                    if let Some(eq) = lines[i].find('=') {
                        lines[i] = format!("{}= {edge}", &lines[i][..eq]);
                    }
                }
                3 => {
                    let mut b = lines[i].clone().into_bytes();
                    if !b.is_empty() {
                        let k = rng.below(b.len());
                        b[k] = *rng.pick(b"=[]\"#.0-x ");
                    }
                    lines[i] = String::from_utf8_lossy(&b).into_owned();
                }
                _ => lines.truncate(i),
            }
            if lines.is_empty() {
                break;
            }
        }
        accepted += usize::from(check(&format!("edit{case}.toml"), &lines.join("\n")));
    }
    assert!(accepted > 0);
}
