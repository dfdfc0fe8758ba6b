//! The JSON Schema of scenario files (`trajred schema`) against the parser and the key
//! table of `docs/scenarios.md`: the same keys in every table, the defaults it states
//! are the parser's, every built-in scenario passes it and a wrong key or shape fails it.
//! The validator below knows exactly the keywords the schema uses, and refuses a schema
//! with any other.

use serde_json::Value;
use std::collections::BTreeSet;
use trajred::scenario::schema::{default_value, schema, schema_text, TABLES};
use trajred::scenario::{Scenario, BUILT_IN};

use crate::common;

/// The keywords [`check`] implements; the schema may use no other.
const KEYWORDS: [&str; 17] = [
    "$schema",
    "title",
    "description",
    "default",
    "type",
    "properties",
    "additionalProperties",
    "required",
    "items",
    "minItems",
    "maxItems",
    "enum",
    "const",
    "allOf",
    "if",
    "then",
    "propertyNames",
];

/// Whether `v` has JSON Schema type `t` (an integer is also a number).
fn has_type(v: &Value, t: &str) -> bool {
    match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "integer" => v.is_i64() || v.is_u64(),
        "number" => v.is_number(),
        other => panic!("type `{other}` is not handled by this validator"),
    }
}

/// The first problem of `v` against schema `s`, as `path: what`; `None` if it passes.
fn check(s: &Value, v: &Value, path: &str) -> Option<String> {
    let s = s.as_object().expect("a schema is an object");
    for k in s.keys() {
        assert!(KEYWORDS.contains(&k.as_str()), "keyword `{k}` not handled");
    }
    let fail = |what: String| Some(format!("{path}: {what}"));
    if let Some(c) = s.get("const") {
        if v != c {
            return fail(format!("{v} is not {c}"));
        }
    }
    for part in s
        .get("allOf")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
    {
        if let Some(e) = check(part, v, path) {
            return Some(e);
        }
    }
    if let (Some(cond), Some(then)) = (s.get("if"), s.get("then")) {
        if check(cond, v, path).is_none() {
            if let Some(e) = check(then, v, path) {
                return Some(e);
            }
        }
    }
    if let (Some(names), Some(o)) = (s.get("propertyNames"), v.as_object()) {
        for k in o.keys() {
            if let Some(e) = check(names, &Value::String(k.clone()), &format!("{path}.{k}")) {
                return Some(e);
            }
        }
    }
    if let Some(t) = s.get("type").and_then(Value::as_str) {
        if !has_type(v, t) {
            return fail(format!("is not of type {t}"));
        }
    }
    if let Some(options) = s.get("enum").and_then(Value::as_array) {
        if !options.contains(v) {
            return fail(format!("{v} is not one of {options:?}"));
        }
    }
    if let Some(a) = v.as_array() {
        let n = a.len() as u64;
        if s.get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| n < m)
        {
            return fail(format!("has {n} items, too few"));
        }
        if s.get("maxItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| n > m)
        {
            return fail(format!("has {n} items, too many"));
        }
        if let Some(items) = s.get("items") {
            for (i, x) in a.iter().enumerate() {
                if let Some(e) = check(items, x, &format!("{path}[{i}]")) {
                    return Some(e);
                }
            }
        }
    }
    if let Some(o) = v.as_object() {
        let props = s.get("properties").and_then(Value::as_object);
        for r in s
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if !o.contains_key(r.as_str().unwrap_or_default()) {
                return fail(format!("lacks required key {r}"));
            }
        }
        for (k, x) in o {
            match props.and_then(|p| p.get(k)) {
                Some(ps) => {
                    if let Some(e) = check(ps, x, &format!("{path}.{k}")) {
                        return Some(e);
                    }
                }
                None if s.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    return Some(format!("{path}.{k}: unknown key"));
                }
                None => {}
            }
        }
    }
    None
}

/// The problem of TOML `text` against the schema, if any.
fn validate(text: &str) -> Option<String> {
    let doc: toml::Table = text.parse().expect("test TOML parses");
    check(
        &schema(),
        &serde_json::to_value(doc).expect("TOML is JSON"),
        "",
    )
}

/// The schema of the object at table path `path` (`"robot.links"`; `""` the top).
fn object_at(path: &str) -> Value {
    let mut s = schema();
    for part in path.split('.').filter(|p| !p.is_empty()) {
        s = s["properties"][part].clone();
        if s["type"] == "array" {
            s = s["items"].clone();
        }
    }
    assert_eq!(s["type"], "object", "no table `{path}` in the schema");
    s
}

#[test]
fn every_built_in_scenario_passes_the_schema() {
    for (name, text) in BUILT_IN {
        assert_eq!(validate(text), None, "{name}");
    }
}

#[test]
fn wrong_keys_and_shapes_fail_the_schema() {
    let base = "[target]\noffset_m = [0.25, 0.0]\n";
    assert_eq!(validate(base), None);
    let bad = [
        ("bogus_m = 1\n", ".bogus_m"),
        ("[controller]\nbogus_m = 1\n", ".controller.bogus_m"),
        ("[[obstacles]]\nshape = \"ball\"\nbogus_m = 1\n", "bogus_m"),
        ("[[obstacles]]\nshape = \"blob\"\n", ".obstacles[0].shape"),
        (
            "[[obstacles]]\nshape = \"cuboid\"\ncenter_m = [0, 1]\nradius_m = 0.1\n",
            ".obstacles[0].radius_m",
        ),
        (
            "[[obstacles]]\ncenter_m = [0, 1]\nradius_m = 0.1\n",
            "required key \"shape\"",
        ),
        ("[robot]\nbase_m = [0, 0, 0]\n", ".robot.base_m"),
        ("dt_s = \"fast\"\n", ".dt_s"),
        (
            "[engine]\nsubsteps_per_sample = 1.5\n",
            ".engine.substeps_per_sample",
        ),
        ("[controller]\ncost = \"cheap\"\n", ".controller.cost"),
    ];
    for (extra, path) in bad {
        let problem = validate(&format!("{extra}{base}"));
        assert!(
            problem.as_deref().is_some_and(|p| p.contains(path)),
            "{extra:?}: {problem:?}"
        );
    }
    assert!(validate("duration_s = 0.6\n").is_some_and(|p| p.contains("target")));
}

/// The keys the parser allows in table `path`: serde's message for an unknown key
/// lists them.
fn parser_keys(path: &str) -> BTreeSet<String> {
    let text = match TABLES.iter().find(|t| t.path == path) {
        Some(t) if t.path.is_empty() => "zz_unknown = 1\n".to_string(),
        // An array of tables inside one (`obstacles.waypoints`) needs its parent first.
        Some(t) if t.many => match path.rsplit_once('.') {
            Some((parent, _)) if TABLES.iter().any(|p| p.path == parent && p.many) => {
                format!("[[{parent}]]\n[[{path}]]\nzz_unknown = 1\n")
            }
            _ => format!("[[{path}]]\nzz_unknown = 1\n"),
        },
        _ => format!("[{path}]\nzz_unknown = 1\n"),
    };
    let e = Scenario::from_toml("t.toml", &text).expect_err("an unknown key");
    let list = e
        .message
        .split("expected")
        .nth(1)
        .expect("serde lists the keys");
    let list = list.split(" (line").next().unwrap_or_default();
    list.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

#[test]
fn the_schema_has_the_keys_of_the_parser_in_every_table() {
    for t in TABLES {
        let props = object_at(t.path)["properties"].clone();
        let in_schema: BTreeSet<String> = props.as_object().unwrap().keys().cloned().collect();
        assert_eq!(in_schema, parser_keys(t.path), "table `{}`", t.path);
    }
}

/// The `(table, key)` pairs of the key table of `docs/scenarios.md`: a row's first cell
/// names its keys in backticks, each after the `[table]` or `[[table]]` that the row
/// or an earlier row named (none: the top level).
fn readme_keys() -> Vec<(String, String)> {
    let readme = include_str!("../docs/scenarios.md");
    let section = readme.split("\n## Keys").nth(1).expect("the section");
    let section = section.split("\n## ").next().unwrap_or_default();
    let mut table = String::new();
    let mut keys = Vec::new();
    for row in section.lines().filter(|l| l.starts_with("| `")) {
        let cell = row.split('|').nth(1).unwrap_or_default();
        for token in cell.split('`').skip(1).step_by(2) {
            let token = match token.strip_prefix('[') {
                Some(rest) => {
                    let (name, after) = rest.split_once(']').expect("a table name");
                    table = name.trim_matches(['[', ']']).to_string();
                    after.trim_start_matches(']').trim()
                }
                None => token,
            };
            if !token.is_empty() {
                keys.push((table.clone(), token.to_string()));
            }
        }
    }
    keys
}

#[test]
fn every_key_of_the_readme_is_in_the_schema() {
    let keys = readme_keys();
    assert!(
        keys.len() >= 45,
        "{} keys read from docs/scenarios.md",
        keys.len()
    );
    for (table, key) in keys {
        let s = object_at(&table);
        assert!(
            s["properties"].get(&key).is_some(),
            "docs/scenarios.md `[{table}] {key}`"
        );
    }
}

#[test]
fn the_defaults_of_the_schema_are_the_parsers() {
    let mut tried = 0;
    for (name, text) in BUILT_IN {
        let doc: toml::Table = text.parse().unwrap();
        let plain = common::parse(name, text);
        let paper = doc
            .get("controller")
            .and_then(|c| c.get("preset"))
            .is_some_and(|p| p.as_str() == Some("paper"));
        // Arrays of tables have defaults that depend on their siblings' keys.
        for t in TABLES
            .iter()
            .filter(|t| !(t.many || paper && t.path == "controller"))
        {
            for k in t.keys {
                let Some(v) = default_value(k.default) else {
                    continue;
                };
                let mut d = doc.clone();
                let at = if t.path.is_empty() {
                    &mut d
                } else {
                    let entry = d.entry(t.path).or_insert(toml::Table::new().into());
                    entry.as_table_mut().unwrap()
                };
                if at.contains_key(k.name) {
                    continue;
                }
                at.insert(k.name.into(), serde_json::from_value(v).unwrap());
                let given = Scenario::from_toml(name, &d.to_string())
                    .unwrap_or_else(|e| panic!("{name} with {}.{}: {e}", t.path, k.name));
                assert_eq!(
                    given, plain,
                    "{name}: {}.{} = {}",
                    t.path, k.name, k.default
                );
                tried += 1;
            }
        }
    }
    assert!(tried > 100, "{tried} defaults tried");
}

#[test]
fn trajred_schema_prints_the_same_bytes_every_time() {
    let run = || {
        let out = common::bin().arg("schema").output().unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout).unwrap()
    };
    let first = run();
    assert_eq!(first, run());
    assert_eq!(first, schema_text());
    let parsed: Value = serde_json::from_str(&first).unwrap();
    assert_eq!(parsed, schema());
}

#[test]
fn the_editor_directive_is_a_comment_to_trajred() {
    // The `#:schema` line of docs/scenarios.md: Even Better TOML reads it, trajred must not.
    for (name, text) in BUILT_IN {
        let with = format!("#:schema ./trajred.schema.json\n{text}");
        assert_eq!(
            common::parse(name, &with),
            common::parse(name, text),
            "{name}"
        );
        assert_eq!(validate(&with), None, "{name}");
    }
}

#[test]
fn each_shape_allows_the_keys_the_parser_allows_it() {
    use trajred::scenario::schema::{Kind, SHAPES};
    let obstacle = TABLES.iter().find(|t| t.path == "obstacles").unwrap();
    let mut allowed = 0;
    for shape in SHAPES {
        for k in obstacle.keys.iter().filter(|k| k.name != "shape") {
            let value = match k.kind {
                Kind::Number => "0.1",
                Kind::Pair => "[0.1, 0.1]",
                Kind::Pairs => "[[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]]",
                Kind::Choice(options) => &format!("\"{}\"", options[0]),
                other => panic!("an obstacle key of kind {other:?}"),
            };
            let text = format!(
                "[target]\noffset_m = [0.25, 0.0]\n[[obstacles]]\nshape = \"{shape}\"\n{} = {value}\n",
                k.name
            );
            let by_schema = validate(&text).is_none();
            let by_parser = Scenario::from_toml("t.toml", &text)
                .err()
                .is_none_or(|e| !e.message.contains(&format!("unknown field `{}`", k.name)));
            assert_eq!(by_schema, by_parser, "{shape} with {}", k.name);
            allowed += usize::from(by_schema);
        }
    }
    // Not vacuous: every shape allows at least the 3 placement keys and a size key.
    assert!(allowed >= 4 * 3 + 4, "{allowed} keys allowed");
}
