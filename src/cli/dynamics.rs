//! `trajred dynamics`: the report (table or JSON, optionally written to `--out`), or a
//! single state with `--state`.

use super::args::{DynamicsArgs, Joints};
use super::{built_ins, check_out, fail, read_text, usage, write_files, Failure};
use nalgebra::Vector2;
use std::path::Path;
use trajred::report::dynamics::{self, DynamicsError, DynamicsSettings};
use trajred::report::output;
use trajred::scenario::{ChainScenario, Scenario, BUILT_IN};

/// Runs the command.
pub fn run(args: &DynamicsArgs) -> Result<(), Failure> {
    let scenario = match &args.scenario {
        Some(f) => {
            let text = read_text(f)?;
            // An arm of more than two links has its own path; two-link files (and any
            // file the chain reading refuses) go the two-link way, unchanged.
            if let Ok(arm) = ChainScenario::from_toml(f, &text) {
                if arm.chain.n() > 2 {
                    return chain_state(args, &arm);
                }
            }
            Scenario::from_toml(f, &text).map_err(|e| fail(e, 2))?
        }
        None => {
            let (name, text) = BUILT_IN[0];
            Scenario::from_toml(&format!("assets/{name}.toml"), text).map_err(|e| fail(e, 1))?
        }
    };
    if let Some(state) = &args.state {
        if args.out.is_some() {
            return Err(usage(
                "`--out` is for the report; `--state` prints to the console",
            ));
        }
        return single_state(args, &scenario, state);
    }
    if args.torque.is_some() {
        return Err(usage("`--torque` goes with `--state`"));
    }
    if let Some(dir) = &args.out {
        check_out(dir)?;
    }
    report(args, scenario)
}

/// M, b, g and q̈ at one state.
fn single_state(args: &DynamicsArgs, scenario: &Scenario, state: &Joints) -> Result<(), Failure> {
    let &[q1, q2, dq1, dq2] = state.0.as_slice() else {
        return Err(usage(
            "--state: the arm has 2 links, so 4 numbers q1,q2,dq1,dq2 (rad, rad/s)",
        ));
    };
    let [t1, t2] = match args.torque.as_ref().map(|t| t.0.as_slice()) {
        None => [0.0, 0.0],
        Some(&[t1, t2]) => [t1, t2],
        Some(_) => {
            return Err(usage(
                "--torque: the arm has 2 links, so 2 numbers t1,t2 (N·m)",
            ))
        }
    };
    let s = dynamics::State {
        q: Vector2::new(q1, q2),
        qd: Vector2::new(dq1, dq2),
        tau: Vector2::new(t1, t2),
    };
    let g = args.gravity.unwrap_or(scenario.gravity);
    let single =
        dynamics::single_state(&scenario.robot, &s, g, scenario.dt).map_err(|e| fail(e, 1))?;
    if args.json {
        print!("{}", output::dynamics::json::single_state(&single));
    } else {
        print!("{}", output::dynamics::table::single_state(&single));
    }
    Ok(())
}

/// The report over the built-in scenarios (and the `--scenario` file's, if new).
fn report(args: &DynamicsArgs, scenario: Scenario) -> Result<(), Failure> {
    let settings = DynamicsSettings::for_scenario(&scenario, args.gravity);
    if let Err(DynamicsError::Setting { name, message }) = settings.validate() {
        let flag = if name == "gravity" { "--gravity" } else { name };
        return Err(usage(format!("{flag}: {message}")));
    }
    let mut scenarios = built_ins()?;
    if args.scenario.is_some() && !scenarios.contains(&scenario) {
        scenarios.push(scenario.clone());
    }
    let report = dynamics::report(&scenario.robot, &scenarios, &settings).map_err(|e| match e {
        DynamicsError::Setting { .. } => usage(e.to_string()),
        _ => fail(e, 1),
    })?;
    let text = output::dynamics::table::report(&report);
    let json_text = output::dynamics::json::report(&report);
    print!("{}", if args.json { &json_text } else { &text });
    if let Some(dir) = &args.out {
        write_report(dir, &report, text, json_text, args.json)?;
    }
    Ok(())
}

fn write_report(
    dir: &Path,
    report: &dynamics::Report,
    text: String,
    json_text: String,
    json: bool,
) -> Result<(), Failure> {
    let svg = output::dynamics::svg::error_vs_dt(&report.convergence);
    let files = [
        ("dynamics.txt", text),
        ("dynamics.json", json_text),
        ("error_vs_dt.svg", svg),
    ];
    write_files(dir, &files)?;
    // With --json, stdout holds only the JSON.
    if !json {
        println!("wrote {} files to {}", files.len(), dir.display());
    }
    Ok(())
}

/// M, b, g and q̈ (analytic and engine) at one state of an arm of more than two links;
/// the report (without `--state`) is two-link only so far.
fn chain_state(args: &DynamicsArgs, arm: &ChainScenario) -> Result<(), Failure> {
    let n = arm.chain.n();
    let Some(state) = &args.state else {
        return Err(usage(format!(
            "an arm of {n} links: `trajred dynamics` gives single states so far; \
             add --state q1..q{n},dq1..dq{n}"
        )));
    };
    if args.out.is_some() {
        return Err(usage(
            "`--out` is for the report; `--state` prints to the console",
        ));
    }
    let tau = args
        .torque
        .as_ref()
        .map_or_else(|| vec![0.0; n], |t| t.0.clone());
    let (q, qd) = state.0.split_at(state.0.len() / 2);
    let g = args.gravity.unwrap_or(arm.gravity);
    let s = dynamics::chain_state(&arm.chain, (q, qd, &tau), g, arm.dt).map_err(|e| match e {
        DynamicsError::Setting { .. } => usage(e.to_string()),
        _ => fail(e, 1),
    })?;
    if args.json {
        print!("{}", output::dynamics::json::chain_state(&s));
    } else {
        print!("{}", output::dynamics::table::chain_state(&s));
    }
    Ok(())
}
