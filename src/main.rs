//! The `trajred` command line. See `trajred --help`.
//!
//! Bad input ends with one line on standard error and exit status 2; nothing is written
//! for a run that fails, and every file is written under a temporary name and renamed
//! when complete.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use trajred::dynamics::{self, DynamicsError, DynamicsSettings};
use trajred::episode::{self, Episode};
use trajred::output;
use trajred::scenario::{Scenario, BUILT_IN};

const HELP: &str = "\
trajred: trajectory redundancy on a Rapier-simulated two-link arm

USAGE:
    trajred [--out DIR]                 run every built-in scenario
    trajred run FILE... [--out DIR]     run scenario files (TOML)
    trajred list                        list the built-in scenarios
    trajred show NAME                   print a built-in scenario file (a template)
    trajred dynamics [--scenario FILE] [--gravity G] [--json] [--out DIR]
                                        analytic model against the engine: model terms,
                                        accelerations, order over the dt ladder, energy,
                                        model mismatch on the built-in scenarios
    trajred dynamics --state q1,q2,dq1,dq2 [--torque t1,t2] [--scenario FILE]
                     [--gravity G] [--json]
                                        M, b, g, analytic and engine q̈ at one state (SI)
    trajred bench [--json] [--sizes N,N,...] [--dense-budget-mib M]
                                        time the planner, controller and closed loop,
                                        structured against dense (release build)
    trajred help                        this text

Outputs (into DIR, default `out`): one CSV per scenario, summary.json, paths.svg
(one panel per scenario) and, for the built-in run, fig1.svg (the paper's Fig. 1).
`dynamics` prints its report (JSON with --json); with --out DIR it also writes
dynamics.txt, dynamics.json and error_vs_dt.svg there. The arm comes from the
built-in `free` scenario or FILE; G (m/s², along -y) overrides its gravity.
";

/// A command-line failure: the message, and the exit status.
struct Failure(String, u8);

fn usage(msg: impl Into<String>) -> Failure {
    Failure(format!("{} (see `trajred help`)", msg.into()), 2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match dispatch(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(msg, code)) => {
            eprintln!("trajred: error: {msg}");
            ExitCode::from(code)
        }
    }
}

fn dispatch(args: &[String]) -> Result<(), Failure> {
    match args.first().map(String::as_str) {
        None => run_built_in(&[]),
        Some(a) if a.starts_with("--") && a != "--help" => run_built_in(args),
        Some("help" | "--help" | "-h") => {
            print!("{HELP}");
            Ok(())
        }
        Some("run") => run_files(&args[1..]),
        Some("dynamics") => dynamics(&args[1..]),
        Some("list") => {
            for (name, text) in BUILT_IN {
                let s = Scenario::from_toml(name, text).map_err(|e| Failure(e.to_string(), 1))?;
                println!("{name:<8} {}", s.description);
            }
            Ok(())
        }
        Some("show") => {
            let name = args
                .get(1)
                .ok_or_else(|| usage("`show` needs a scenario name"))?;
            let (_, text) = BUILT_IN
                .iter()
                .find(|(n, _)| n == name)
                .ok_or_else(|| usage(format!("no built-in scenario `{name}`")))?;
            print!("{text}");
            Ok(())
        }
        Some("bench") => bench(&args[1..]),
        Some(other) => Err(usage(format!("unknown command `{other}`"))),
    }
}

/// `trajred bench`: flags onto [`trajred::bench::BenchSettings`], the table (or JSON)
/// on standard output, progress on standard error.
fn bench(args: &[String]) -> Result<(), Failure> {
    use trajred::bench::{self, BenchSettings};
    let mut settings = BenchSettings::default();
    let mut json = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--json" => json = true,
            "--sizes" => {
                let v = it
                    .next()
                    .ok_or_else(|| usage("`--sizes` needs a list such as 150,600"))?;
                settings.sizes = v
                    .split(',')
                    .map(|w| w.trim().parse::<usize>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| {
                        usage(format!(
                            "--sizes: `{v}` is not a comma-separated list of whole numbers"
                        ))
                    })?;
            }
            "--dense-budget-mib" => {
                let v = it
                    .next()
                    .ok_or_else(|| usage("`--dense-budget-mib` needs a number of MiB"))?;
                let m: usize = v.parse().map_err(|_| {
                    usage(format!(
                        "--dense-budget-mib: `{v}` is not a whole number of MiB (0 skips dense)"
                    ))
                })?;
                settings.dense_budget = m.saturating_mul(1 << 20);
            }
            other => return Err(usage(format!("bench: unknown argument `{other}`"))),
        }
    }
    settings
        .validate()
        .map_err(|e| usage(format!("bench: {e}")))?;
    let report = bench::run(&settings, &mut |line| eprintln!("trajred bench: {line}"))
        .map_err(|e| Failure(e.to_string(), 1))?;
    if json {
        print!("{}", bench::render_json(&report));
    } else {
        print!("{}", bench::render_table(&report));
    }
    Ok(())
}

/// Splits `--out DIR` from the other arguments.
fn out_dir(args: &[String]) -> Result<(PathBuf, Vec<String>), Failure> {
    let mut out = PathBuf::from("out");
    let mut rest = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => {
                out = PathBuf::from(
                    it.next()
                        .ok_or_else(|| usage("`--out` needs a directory"))?,
                )
            }
            s if s.starts_with("--") => return Err(usage(format!("unknown option `{s}`"))),
            s => rest.push(s.to_string()),
        }
    }
    Ok((out, rest))
}

fn run_built_in(args: &[String]) -> Result<(), Failure> {
    let (out, rest) = out_dir(args)?;
    if let Some(extra) = rest.first() {
        return Err(usage(format!("unexpected argument `{extra}`")));
    }
    let scenarios = BUILT_IN
        .iter()
        .map(|(n, t)| Scenario::from_toml(&format!("assets/{n}.toml"), t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure(e.to_string(), 1))?;
    run_and_write(&scenarios, &out, true)
}

fn run_files(args: &[String]) -> Result<(), Failure> {
    let (out, files) = out_dir(args)?;
    if files.is_empty() {
        return Err(usage("`run` needs at least one scenario file"));
    }
    let mut scenarios = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f)
            .map_err(|e| Failure(format!("{f}: cannot read the file: {e}"), 2))?;
        scenarios.push(Scenario::from_toml(f, &text).map_err(|e| Failure(e.to_string(), 2))?);
    }
    for (i, s) in scenarios.iter().enumerate() {
        if scenarios[..i].iter().any(|o| o.name == s.name) {
            return Err(Failure(
                format!(
                    "{}: name: \"{}\" is used by an earlier file; names must differ (they name the output files)",
                    files[i], s.name
                ),
                2,
            ));
        }
    }
    run_and_write(&scenarios, &out, false)
}

fn run_and_write(scenarios: &[Scenario], out: &Path, built_in: bool) -> Result<(), Failure> {
    let mut runs: Vec<(Episode, f64)> = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        let start = Instant::now();
        let e = episode::run(s).map_err(|e| Failure(format!("{}: {e}", s.name), 1))?;
        runs.push((e, start.elapsed().as_secs_f64()));
    }
    print!("{}", output::table::render(&runs));

    // Render everything first, then write: a failure leaves no partial set of files.
    let mut files: Vec<(String, String)> = Vec::new();
    let mut listed = Vec::new();
    for (e, _) in &runs {
        let csv = format!("{}.csv", e.scenario.name);
        files.push((csv.clone(), output::csv::render(e)));
        listed.push((e, csv));
    }
    files.push(("summary.json".into(), output::json::summary(&listed)));
    let episodes: Vec<&Episode> = runs.iter().map(|(e, _)| e).collect();
    files.push(("paths.svg".into(), output::svg::figure(&episodes, None)));
    if built_in {
        let fig1: Vec<&Episode> = episodes
            .iter()
            .copied()
            .filter(|e| e.scenario.name.starts_with("fig1"))
            .collect();
        files.push((
            "fig1.svg".into(),
            output::svg::figure(&fig1, Some("Fig. 1: end-effector paths around a 5 cm ball")),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| {
        Failure(
            format!("{}: cannot create the folder: {e}", out.display()),
            1,
        )
    })?;
    for (name, text) in &files {
        let path = out.join(name);
        output::write_atomic(&path, text.as_bytes())
            .map_err(|e| Failure(format!("{}: cannot write: {e}", path.display()), 1))?;
    }
    println!("wrote {} files to {}", files.len(), out.display());
    Ok(())
}

/// Parses `N` comma-separated finite numbers given to `flag`.
fn numbers<const N: usize>(flag: &str, value: &str, what: &str) -> Result<[f64; N], Failure> {
    let bad = || {
        usage(format!(
            "`{flag}` needs {N} comma-separated finite numbers {what}, got `{value}`"
        ))
    };
    let parts: Vec<&str> = value.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(bad());
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(bad)?;
    }
    Ok(out)
}

/// `trajred dynamics`: the report, or a single state with `--state`.
fn dynamics(args: &[String]) -> Result<(), Failure> {
    let mut state = None;
    let mut torque = None;
    let mut file = None;
    let mut gravity = None;
    let mut json = false;
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |flag: &str, what: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| usage(format!("`{flag}` needs {what}")))
        };
        match a.as_str() {
            "--state" => {
                let v = value("--state", "q1,q2,dq1,dq2 (rad, rad/s)")?;
                state = Some(numbers::<4>("--state", &v, "q1,q2,dq1,dq2 (rad, rad/s)")?);
            }
            "--torque" => {
                let v = value("--torque", "t1,t2 (N·m)")?;
                torque = Some(numbers::<2>("--torque", &v, "t1,t2 (N·m)")?);
            }
            "--scenario" => file = Some(value("--scenario", "a scenario file")?),
            "--gravity" => {
                let v = value("--gravity", "a number (m/s²)")?;
                let g = v
                    .parse::<f64>()
                    .ok()
                    .filter(|g| g.is_finite() && *g >= 0.0)
                    .ok_or_else(|| {
                        usage(format!(
                            "`--gravity` needs a finite number ≥ 0 (m/s², acting along −y), got `{v}`"
                        ))
                    })?;
                gravity = Some(g);
            }
            "--json" => json = true,
            "--out" => out = Some(PathBuf::from(value("--out", "a directory")?)),
            s if s.starts_with("--") => return Err(usage(format!("unknown option `{s}`"))),
            s => return Err(usage(format!("unexpected argument `{s}`"))),
        }
    }
    let scenario = match &file {
        Some(f) => {
            let text = std::fs::read_to_string(f)
                .map_err(|e| Failure(format!("{f}: cannot read the file: {e}"), 2))?;
            Scenario::from_toml(f, &text).map_err(|e| Failure(e.to_string(), 2))?
        }
        None => {
            let (name, text) = BUILT_IN[0];
            Scenario::from_toml(&format!("assets/{name}.toml"), text)
                .map_err(|e| Failure(e.to_string(), 1))?
        }
    };

    if let Some([q1, q2, dq1, dq2]) = state {
        if out.is_some() {
            return Err(usage(
                "`--out` is for the report; `--state` prints to the console",
            ));
        }
        let [t1, t2] = torque.unwrap_or([0.0, 0.0]);
        let s = dynamics::State {
            q: nalgebra::Vector2::new(q1, q2),
            qd: nalgebra::Vector2::new(dq1, dq2),
            tau: nalgebra::Vector2::new(t1, t2),
        };
        let g = gravity.unwrap_or(scenario.gravity);
        let single = dynamics::single_state(&scenario.robot, &s, g, scenario.dt)
            .map_err(|e| Failure(e.to_string(), 1))?;
        if json {
            print!("{}", output::dynamics::json::single_state(&single));
        } else {
            print!("{}", output::dynamics::table::single_state(&single));
        }
        return Ok(());
    }
    if torque.is_some() {
        return Err(usage("`--torque` goes with `--state`"));
    }

    let settings = DynamicsSettings::for_scenario(&scenario, gravity);
    if let Err(DynamicsError::Setting { name, message }) = settings.validate() {
        let flag = if name == "gravity" { "--gravity" } else { name };
        return Err(usage(format!("{flag}: {message}")));
    }
    let mut scenarios = BUILT_IN
        .iter()
        .map(|(n, t)| Scenario::from_toml(&format!("assets/{n}.toml"), t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure(e.to_string(), 1))?;
    if file.is_some() && !scenarios.contains(&scenario) {
        scenarios.push(scenario.clone());
    }
    let report = dynamics::report(&scenario.robot, &scenarios, &settings).map_err(|e| match e {
        DynamicsError::Setting { .. } => usage(e.to_string()),
        _ => Failure(e.to_string(), 1),
    })?;
    let text = output::dynamics::table::report(&report);
    let json_text = output::dynamics::json::report(&report);
    if json {
        print!("{json_text}");
    } else {
        print!("{text}");
    }
    if let Some(dir) = out {
        let svg = output::dynamics::svg::error_vs_dt(&report.convergence);
        let files = [
            ("dynamics.txt", text),
            ("dynamics.json", json_text),
            ("error_vs_dt.svg", svg),
        ];
        std::fs::create_dir_all(&dir).map_err(|e| {
            Failure(
                format!("{}: cannot create the folder: {e}", dir.display()),
                1,
            )
        })?;
        for (name, body) in &files {
            let path = dir.join(name);
            output::write_atomic(&path, body.as_bytes())
                .map_err(|e| Failure(format!("{}: cannot write: {e}", path.display()), 1))?;
        }
        // With --json, stdout holds only the JSON.
        if !json {
            println!("wrote {} files to {}", files.len(), dir.display());
        }
    }
    Ok(())
}
