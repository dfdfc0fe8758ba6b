//! The safety filter never causes a contact (issue: "the filter must never cause a
//! contact"): on random well-formed static scenes from the fuzz generator, no run with
//! the filter touches an obstacle (so in particular none that is clear without it),
//! and the two scenes of the larger campaigns where the old filter touched or came
//! within 2 mm keep their safety distance.
//!
//! The full campaign (`trajred fuzz --count 2000` on ten seeds, with and without the
//! filter) is a command, not a test; this is a seeded slice of it.

use rayon::prelude::*;
use trajred::report::fuzz;
use trajred::run::{self as episode, Episode};
use trajred::scenario::Scenario;

/// The seed of the slice (not one of the campaign's seeds 101, 202, …, 1010).
const SEED: u64 = 4243;
/// Scenes in the slice.
const COUNT: usize = 160;

fn run(s: &Scenario, filter: bool) -> Episode {
    let mut s = s.clone();
    s.controller.safety.enabled = filter;
    episode::run(&s).expect("run")
}

#[test]
fn on_random_static_scenes_the_filter_never_touches() {
    // Each scene runs once, with the filter: the assertion (no contact at all) needs no
    // run without it, and a scene the filter never acts in runs bit for bit as it
    // would without it (the filter passes the command through). The run without the
    // filter is only made for a failing scene's message.
    let results: Vec<(usize, usize, usize, f64)> = (0..COUNT)
        .into_par_iter()
        .filter_map(|i| {
            let scene = fuzz::scene(SEED, i);
            let s = Scenario::from_toml("scene.toml", &scene.text).ok()?;
            if s.has_moving_obstacles() {
                return None;
            }
            let on = run(&s, true);
            let off = if on.contact_steps > 0 {
                run(&s, false).contact_steps
            } else {
                0
            };
            Some((i, off, on.contact_steps, on.min_clearance))
        })
        .collect();
    assert!(results.len() > COUNT / 2, "{} scenes ran", results.len());
    for &(i, off, on, min) in &results {
        assert_eq!(
            on, 0,
            "scene {i} of seed {SEED}: {on} contact steps with the filter ({off} without), {min} m"
        );
    }
}

/// A scene kept as a file (the generator may change).
fn kept(name: &str) -> Scenario {
    let path = format!("{}/tests/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("scene file");
    Scenario::from_toml(name, &text).expect("parses")
}

fn keeps_its_distance(name: &str) {
    let e = run(&kept(name), true);
    assert_eq!(e.contact_steps, 0, "{name}");
    assert!(e.min_clearance > 0.0019, "{name}: {} m", e.min_clearance);
    assert!(e.peak_torque < 5000.0, "{name}: {} N·m", e.peak_torque);
}

#[test]
fn scene_542_of_seed_101_keeps_its_distance() {
    // The old filter drove link 2 6 mm into the ball (34.7 kN·m). The plan is hopeless
    // (the arm ends "missed"; the planner must keep plans inside the arm's regime), but
    // the filter keeps the arm clear with bounded joint accelerations.
    keeps_its_distance("fuzz-101-542.toml");
}

#[test]
fn scene_907_of_seed_303_keeps_its_distance() {
    // The old filter came within 1.88 mm (6.5 kN·m); the effort plan ended inside an
    // obstacle after 10,848 iterations. With the evaluation budget it falls back to the
    // route-seeded clear plan within a few seconds.
    keeps_its_distance("fuzz-303-907.toml");
}
