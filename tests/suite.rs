//! The integration tests, one crate: each file of `tests/` is a module here, so Cargo
//! compiles and links one test binary instead of one per file (the files and their
//! tests are unchanged: `cargo test --release NAME` still picks a file's tests by their
//! module, e.g. `cargo test --release route::`). `tests/no_alloc.rs` stays a crate of
//! its own: it installs a counting global allocator, which would count every other
//! test's allocations too.

mod common;

#[path = "bad_input.rs"]
mod bad_input;
#[path = "chain_filter.rs"]
mod chain_filter;
#[path = "chain_limits.rs"]
mod chain_limits;
#[path = "chain_model.rs"]
mod chain_model;
#[path = "chain_moving.rs"]
mod chain_moving;
#[path = "chain_plan.rs"]
mod chain_plan;
#[path = "chain_route.rs"]
mod chain_route;
#[path = "chain_run.rs"]
mod chain_run;
#[path = "chain_scenario.rs"]
mod chain_scenario;
#[path = "chain_via.rs"]
mod chain_via;
#[path = "clearance_gradients.rs"]
mod clearance_gradients;
#[path = "cli.rs"]
mod cli;
#[path = "compare_redundancy.rs"]
mod compare_redundancy;
#[path = "docs.rs"]
mod docs;
#[path = "dynamics_report.rs"]
mod dynamics_report;
#[path = "effort.rs"]
mod effort;
#[path = "engine_chain.rs"]
mod engine_chain;
#[path = "engine_dynamics.rs"]
mod engine_dynamics;
#[path = "figures.rs"]
mod figures;
#[path = "filter_property.rs"]
mod filter_property;
#[path = "fuzz.rs"]
mod fuzz;
#[path = "fuzz_limits.rs"]
mod fuzz_limits;
#[path = "layers.rs"]
mod layers;
#[path = "lifted_operators.rs"]
mod lifted_operators;
#[path = "limits.rs"]
mod limits;
#[path = "limits_oracle_scenes.rs"]
mod limits_oracle_scenes;
#[path = "moving.rs"]
mod moving;
#[path = "moving_fuzz.rs"]
mod moving_fuzz;
#[path = "moving_robust.rs"]
mod moving_robust;
#[path = "parser_fuzz.rs"]
mod parser_fuzz;
#[path = "plan_limits.rs"]
mod plan_limits;
#[path = "planner.rs"]
mod planner;
#[path = "planner_budget.rs"]
mod planner_budget;
#[path = "replan.rs"]
mod replan;
#[path = "route.rs"]
mod route;
#[path = "route_cells.rs"]
mod route_cells;
#[path = "route_limits.rs"]
mod route_limits;
#[path = "safety_filter.rs"]
mod safety_filter;
#[path = "scenarios.rs"]
mod scenarios;
#[path = "schema.rs"]
mod schema;
#[path = "stress_options.rs"]
mod stress_options;
#[path = "stretch.rs"]
mod stretch;
#[path = "sweep_stress.rs"]
mod sweep_stress;
#[path = "torque_limits.rs"]
mod torque_limits;
#[path = "tracking.rs"]
mod tracking;
#[path = "trials.rs"]
mod trials;
#[path = "ux_cli.rs"]
mod ux_cli;
#[path = "viewer.rs"]
mod viewer;

/// Every file of `tests/` is a module of this crate or a test crate of its own in
/// `Cargo.toml` (`autotests = false`: Cargo no longer finds them by itself, so a file
/// left out would silently never run).
#[test]
fn every_test_file_runs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let suite = include_str!("suite.rs");
    let manifest = include_str!("../Cargo.toml");
    for entry in std::fs::read_dir(&dir).expect("tests/") {
        let name = entry
            .expect("entry")
            .file_name()
            .into_string()
            .expect("utf-8 name");
        let Some(stem) = name.strip_suffix(".rs") else {
            continue;
        };
        if stem == "suite" {
            continue;
        }
        let in_suite = suite.contains(&format!("#[path = \"{name}\"]"));
        let own_crate = manifest.contains(&format!("path = \"tests/{name}\""));
        assert!(
            in_suite || own_crate,
            "tests/{name} is neither in tests/suite.rs nor a [[test]] of Cargo.toml"
        );
    }
}
