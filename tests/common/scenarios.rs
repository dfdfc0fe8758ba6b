//! Scenarios for the tests: the built-ins, and scenarios parsed from text.

use trajred::geometry::chain::ChainClearance;
use trajred::run::ChainEpisode;
use trajred::scenario::{Scenario, BUILT_IN};

/// The built-in scenario `name`, parsed (panics if there is none: a test bug).
pub fn built_in(name: &str) -> Scenario {
    Scenario::built_in(name)
        .unwrap_or_else(|| panic!("no built-in scenario `{name}`"))
        .unwrap_or_else(|e| panic!("built-in `{name}` does not parse: {e}"))
}

/// The text of the built-in scenario `name` (panics if there is none: a test bug).
pub fn built_in_text(name: &str) -> &'static str {
    BUILT_IN
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no built-in scenario `{name}`"))
        .1
}

/// Every built-in scenario, parsed, in the order of [`BUILT_IN`].
pub fn built_ins() -> Vec<Scenario> {
    BUILT_IN.iter().map(|(name, _)| built_in(name)).collect()
}

/// The names of the built-in scenarios.
pub fn built_in_names() -> impl Iterator<Item = &'static str> {
    BUILT_IN.iter().map(|(name, _)| *name)
}

/// The scenario in `text`, parsed as the file `file` (its stem names the scenario);
/// panics with the parser's message when it does not parse: a test bug.
pub fn parse(file: &str, text: &str) -> Scenario {
    Scenario::from_toml(file, text).unwrap_or_else(|e| panic!("`{file}` does not parse: {e}"))
}

/// Found by a seeded hunt over random scenes (start on either branch, target 5–60 cm
/// away, gravity on): a ball 5.5 cm right of the straight path, which the least-norm
/// plan's learning pushes against instead of around.
pub const LOCAL_MINIMUM: &str = r#"
duration_s = 1.27
gravity_mps2 = 9.81
[start]
q_rad = [2.8653478367048724, 0.528961968512684]
[target]
offset_m = [0.1210073580309677, 0.21714059149797188]
[[obstacles]]
shape = "ball"
path_fraction = 0.5649632136896025
path_offset_m = -0.054658740759231106
radius_m = 0.040146874820388805
"#;

/// The smallest whole-arm clearance of an n-link run recomputed from its rows' joint
/// angles alone (the engine's contacts and the controller's own figures not used), in m.
pub fn clearance_from_q(e: &ChainEpisode) -> f64 {
    let s = &e.scenario;
    let geometry = ChainClearance::new(&s.arm.chain, &s.obstacles).unwrap();
    e.rows
        .iter()
        .map(|r| geometry.min_distance(&r.q))
        .fold(f64::INFINITY, f64::min)
}
