//! The `trajred` command line. See `trajred --help`.
//!
//! Bad input ends with one line on standard error and exit status 2; nothing is written
//! for a run that fails, and every file is written under a temporary name and renamed
//! when complete.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use trajred::report::dynamics::{self, DynamicsError, DynamicsSettings};
use trajred::report::output;
use trajred::report::sweep::{self as sweeping, Counts, Overrides, SweepSettings};
use trajred::scenario::{Scenario, BUILT_IN};
use trajred::sim::episode::{self, Episode};

const HELP: &str = "\
trajred: trajectory redundancy on a Rapier-simulated two-link arm

USAGE:
    trajred [STRESS] [--out DIR]        run every built-in scenario
    trajred run FILE... [STRESS] [--out DIR]
                                        run scenario files (TOML)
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
    trajred sweep [OPTIONS] [STRESS]    a closed-loop run per obstacle placement on a grid
    trajred help                        this text

Outputs (into DIR, default `out`): one CSV per scenario, summary.json, paths.svg
(one panel per scenario) and, for the built-in run, fig1.svg (the paper's Fig. 1).
`dynamics` prints its report (JSON with --json); with --out DIR it also writes
dynamics.txt, dynamics.json and error_vs_dt.svg there. The arm comes from the
built-in `free` scenario or FILE; G (m/s², along -y) overrides its gravity.

STRESS (override every scenario run; a scenario file's own keys otherwise):
    --paper              the paper's schedule and gains (r = 1, no pre-iterations, K = 50)
    --mass-scale X       controller's estimated masses scaled by X
    --inertia-scale X    controller's estimated inertias scaled by X
    --q-noise RAD        sensor noise on q, standard deviation in rad
    --qd-noise RADPS     sensor noise on dq, standard deviation in rad/s
    --torque-noise NM    torque disturbance, standard deviation in N·m
    --hold S             every run holds its goal S seconds after T before it is judged
                         (run: the file's hold_s; sweep: 0.5, or 5 with --paper, whose
                         K = 50 loop settles with a 1 s time constant)
    --no-filter          turn the safety filter off

SWEEP OPTIONS (defaults in parentheses):
    --scenario FILE      base scenario; its own obstacles stay (the built-in `free`)
    --grid CxR           placements along x across the path (41x21)
    --span AxB           extent of the grid along x across the path, m (0.45x0.30)
    --radius R           ball radius in m, repeatable (0.05)
    --threads N          worker threads (rayon's default: one per core)
    --seed N             seed of the runs' noise (0)
    --out DIR            sweep.csv, sweep_timing.csv and sweep.svg go here (out)
    A sweep in which any run touched an obstacle ends with exit status 1.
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
        Some("sweep") => sweep(&args[1..]),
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

/// `trajred bench`: flags onto [`trajred::report::bench::BenchSettings`], the table (or JSON)
/// on standard output, progress on standard error.
fn bench(args: &[String]) -> Result<(), Failure> {
    use trajred::report::bench::{self, BenchSettings};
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

/// Splits `--out DIR` and the stress flags from the other arguments.
fn run_options(args: &[String]) -> Result<(PathBuf, Overrides, Vec<String>), Failure> {
    let mut out = PathBuf::from("out");
    let mut overrides = Overrides::default();
    let mut rest = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(value(&mut it, "--out", "a directory")?),
            s if stress_flag(s, &mut it, &mut overrides)? => {}
            s if s.starts_with("--") => return Err(usage(format!("unknown option `{s}`"))),
            s => rest.push(s.to_string()),
        }
    }
    Ok((out, overrides, rest))
}

/// Parses one of the stress flags that `run`, the built-in run and `sweep` share into
/// `overrides`; `Ok(false)` when `flag` is not one of them.
fn stress_flag(
    flag: &str,
    it: &mut std::slice::Iter<'_, String>,
    overrides: &mut Overrides,
) -> Result<bool, Failure> {
    match flag {
        "--paper" => overrides.paper = true,
        "--no-filter" => overrides.filter = Some(false),
        "--hold" => {
            let what = "a time in s ≥ 0";
            overrides.hold = Some(number(value(it, flag, what)?, flag, what)?);
        }
        "--mass-scale" | "--inertia-scale" | "--q-noise" | "--qd-noise" | "--torque-noise" => {
            let what = "a number";
            let x = Some(number(value(it, flag, what)?, flag, what)?);
            match flag {
                "--mass-scale" => overrides.mass_scale = x,
                "--inertia-scale" => overrides.inertia_scale = x,
                "--q-noise" => overrides.q_noise = x,
                "--qd-noise" => overrides.qd_noise = x,
                _ => overrides.torque_noise = x,
            }
        }
        _ => return Ok(false),
    }
    Ok(true)
}

fn run_built_in(args: &[String]) -> Result<(), Failure> {
    let (out, overrides, rest) = run_options(args)?;
    if let Some(extra) = rest.first() {
        return Err(usage(format!("unexpected argument `{extra}`")));
    }
    let mut scenarios = BUILT_IN
        .iter()
        .map(|(n, t)| Scenario::from_toml(&format!("assets/{n}.toml"), t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure(e.to_string(), 1))?;
    for s in &mut scenarios {
        overrides.apply(s).map_err(|e| usage(e.to_string()))?;
    }
    run_and_write(&scenarios, &out, true)
}

fn run_files(args: &[String]) -> Result<(), Failure> {
    let (out, overrides, files) = run_options(args)?;
    if files.is_empty() {
        return Err(usage("`run` needs at least one scenario file"));
    }
    let mut scenarios = Vec::new();
    for f in &files {
        let text = read_scenario(f)?;
        let mut s = Scenario::from_toml(f, &text).map_err(|e| Failure(e.to_string(), 2))?;
        overrides
            .apply(&mut s)
            .map_err(|e| usage(format!("{f}: {e}")))?;
        scenarios.push(s);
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

/// The text of a scenario file; a file that cannot be read, or is not UTF-8, is bad input.
fn read_scenario(f: &str) -> Result<String, Failure> {
    std::fs::read_to_string(f).map_err(|e| {
        let why = if e.kind() == std::io::ErrorKind::InvalidData {
            "is not UTF-8 text; a scenario file is TOML in UTF-8".to_string()
        } else {
            format!("cannot read the file: {e}")
        };
        Failure(format!("{f}: {why}"), 2)
    })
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
    write_files(out, &files)?;
    println!("wrote {} files to {}", files.len(), out.display());
    Ok(())
}

/// Creates `dir` and writes each `(name, text)` into it, each file atomically.
fn write_files<N: AsRef<str>, T: AsRef<str>>(dir: &Path, files: &[(N, T)]) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Failure(
            format!("{}: cannot create the folder: {e}", dir.display()),
            1,
        )
    })?;
    for (name, text) in files {
        let path = dir.join(name.as_ref());
        output::write_atomic(&path, text.as_ref().as_bytes())
            .map_err(|e| Failure(format!("{}: cannot write: {e}", path.display()), 1))?;
    }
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
        write_files(&dir, &files)?;
        // With --json, stdout holds only the JSON.
        if !json {
            println!("wrote {} files to {}", files.len(), dir.display());
        }
    }
    Ok(())
}

/// The value after a flag.
fn value<'a>(
    it: &mut std::slice::Iter<'a, String>,
    flag: &str,
    what: &str,
) -> Result<&'a str, Failure> {
    it.next()
        .map(String::as_str)
        .ok_or_else(|| usage(format!("`{flag}` needs {what}")))
}

fn number(s: &str, flag: &str, what: &str) -> Result<f64, Failure> {
    s.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| usage(format!("{flag}: `{s}` is not a number; {what}")))
}

fn pair<T: std::str::FromStr>(s: &str, flag: &str, what: &str) -> Result<(T, T), Failure> {
    let bad = || usage(format!("{flag}: `{s}` is not of the form AxB; {what}"));
    let (a, b) = s.split_once('x').ok_or_else(bad)?;
    Ok((a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?))
}

fn sweep(args: &[String]) -> Result<(), Failure> {
    let mut settings = SweepSettings::default();
    let mut overrides = Overrides::default();
    let mut radii = Vec::new();
    let mut out = PathBuf::from("out");
    let mut threads = None;
    let mut file = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let flag = a.as_str();
        match flag {
            "--scenario" => file = Some(value(&mut it, flag, "a scenario file")?.to_string()),
            "--grid" => {
                let what = "whole numbers of placements, e.g. 41x21";
                let (c, r) = pair::<usize>(value(&mut it, flag, what)?, flag, what)?;
                settings.columns = c;
                settings.rows = r;
            }
            "--span" => {
                let what = "extents in m, e.g. 0.45x0.30";
                let (a, b) = pair::<f64>(value(&mut it, flag, what)?, flag, what)?;
                settings.along = a;
                settings.across = b;
            }
            "--radius" => {
                let what = "a radius in m > 0";
                radii.push(number(value(&mut it, flag, what)?, flag, what)?);
            }
            "--threads" => {
                let what = "a whole number of threads ≥ 1";
                let v = value(&mut it, flag, what)?;
                threads = Some(
                    v.parse::<usize>()
                        .ok()
                        .filter(|n| *n >= 1)
                        .ok_or_else(|| usage(format!("{flag}: `{v}` is not {what}")))?,
                );
            }
            "--seed" => {
                let what = "a whole number ≥ 0";
                let v = value(&mut it, flag, what)?;
                settings.seed = v
                    .parse::<u64>()
                    .map_err(|_| usage(format!("{flag}: `{v}` is not {what}")))?;
            }
            f if stress_flag(f, &mut it, &mut overrides)? => {}
            "--out" => out = PathBuf::from(value(&mut it, flag, "a directory")?),
            other => return Err(usage(format!("unknown sweep option `{other}`"))),
        }
    }
    if !radii.is_empty() {
        settings.radii = radii;
    }
    settings.hold = overrides.hold.take().unwrap_or(if overrides.paper {
        sweeping::PAPER_HOLD_S
    } else {
        settings.hold
    });
    settings.check().map_err(|e| usage(e.to_string()))?;
    let scenario = match &file {
        Some(f) => {
            let text = read_scenario(f)?;
            Scenario::from_toml(f, &text).map_err(|e| Failure(e.to_string(), 2))?
        }
        None => Scenario::built_in("free")
            .ok_or_else(|| Failure("the built-in scenario `free` is missing".into(), 1))?
            .map_err(|e| Failure(e.to_string(), 1))?,
    };
    let base =
        sweeping::base(&scenario, &settings, &overrides).map_err(|e| usage(e.to_string()))?;

    let total = settings.len();
    let bar = indicatif::ProgressBar::new(total as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:32} {pos}/{len} runs  {msg}  [{elapsed_precise}, {eta} left]",
    ) {
        bar.set_style(style);
    }
    let counts = std::sync::Mutex::new(Counts::default());
    let progress = |r: &sweeping::SweepRun| {
        if let Ok(mut c) = counts.lock() {
            c.add(r);
            bar.set_message(format!(
                "reached {}  blocked {}  stopped {}  missed {}  rejected {}  touched {}",
                c.reached, c.blocked, c.stopped, c.missed, c.rejected, c.touched
            ));
        }
        bar.inc(1);
    };
    let start = Instant::now();
    let runs = match threads {
        None => sweeping::run(&base, &settings, &progress),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Failure(format!("cannot start {n} threads: {e}"), 1))?
            .install(|| sweeping::run(&base, &settings, &progress)),
    };
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let all = Counts::of(&runs);

    let title = format!(
        "Sweep of `{}`, {}: {} placements, judged {} s after T",
        base.name,
        overrides.describe(),
        runs.len(),
        settings.hold
    );
    let files = [
        ("sweep.csv", output::sweep::csv(&runs)),
        ("sweep_timing.csv", output::sweep::timing(&runs)),
        (
            "sweep.svg",
            output::sweep::svg(&base, &settings, &runs, &title),
        ),
    ];
    write_files(&out, &files)?;
    for (k, r) in settings.radii.iter().enumerate() {
        let c = Counts::of(runs.iter().filter(|x| x.placement.radius_index == k));
        println!("radius {:>5.1} mm: {:>5} runs: {c}", r * 1e3, c.done);
    }
    println!(
        "all:              {:>5} runs: {all}; {:.1} s wall",
        all.done, wall
    );
    println!("wrote {} files to {}", files.len(), out.display());
    if all.touched > 0 || all.failed > 0 {
        return Err(Failure(
            format!(
                "{} run(s) touched an obstacle, {} failed",
                all.touched, all.failed
            ),
            1,
        ));
    }
    Ok(())
}
