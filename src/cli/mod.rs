//! The commands of the `trajred` binary: [`args`] declares them, one module per command
//! carries one out. Every command returns a [`Failure`] for `main` to report.

pub mod args;
pub mod bench;
pub mod chain_run;
pub mod compare;
pub mod dynamics;
pub mod fuzz;
pub mod run;
pub mod sweep;

use std::path::Path;
use std::sync::Mutex;
use trajred::report::output;
use trajred::report::sweep::{Setting, SettingError};
use trajred::scenario::{ChainRun, Scenario, ScenarioError, BUILT_IN, CHAIN_BUILT_IN};

/// A command-line failure: the message, and the exit status.
#[derive(Debug)]
pub struct Failure(pub String, pub u8);

/// Bad input: exit status 2, and a pointer to the help.
pub fn usage(msg: impl Into<String>) -> Failure {
    Failure(format!("{} (see `trajred help`)", msg.into()), 2)
}

/// The `trajred` flag that sets `setting`.
pub fn flag(setting: Setting) -> &'static str {
    match setting {
        Setting::Grid => "--grid",
        Setting::Span => "--span",
        Setting::Radii => "--radius",
        Setting::Seed => "--seed",
        Setting::Hold => "--hold",
        Setting::MassScale => "--mass-scale",
        Setting::InertiaScale => "--inertia-scale",
        Setting::QNoise => "--q-noise",
        Setting::QdNoise => "--qd-noise",
        Setting::TorqueNoise => "--torque-noise",
        Setting::Count => "--count",
        Setting::Trials => "--trials",
        Setting::Gains => "--gains",
        Setting::ModelError => "--model-error",
    }
}

/// A setting out of range, in the words of the command line: `--FLAG: message`.
pub fn flag_message(e: &SettingError) -> String {
    format!("{}: {}", flag(e.setting), e.message)
}

/// A failure with status `code` from any error.
pub fn fail(e: impl std::fmt::Display, code: u8) -> Failure {
    Failure(e.to_string(), code)
}

/// The exit status of an internal error: a panic (BSD's `EX_SOFTWARE`).
pub const INTERNAL_ERROR: u8 = 70;

/// The scenario the command is running, for the line of an internal error.
static RUNNING: Mutex<Option<String>> = Mutex::new(None);

/// Notes that the command now runs the scenario `name` (`None`: none), so that a panic
/// names it. Commands call it on the main thread, before they run a scenario or a
/// campaign of its variants.
pub fn running(name: Option<&str>) {
    if let Ok(mut r) = RUNNING.lock() {
        *r = name.map(String::from);
    }
    // Test-only and undocumented: a panic where one would name a scenario, so that
    // tests/cli.rs sees what a user would (one line, exit status 70).
    if name.is_some() && std::env::var_os("TRAJRED_TEST_PANIC").is_some() {
        panic!("TRAJRED_TEST_PANIC is set");
    }
}

/// The failure for a panic that escaped a command: its place and message, and the
/// scenario that was running when there was one; exit status 70.
pub fn internal_error(p: &trajred::report::panics::Panic) -> Failure {
    let running = RUNNING.lock().ok().and_then(|r| r.clone());
    let message = match running {
        Some(name) => format!("{} (scenario {name})", p.message),
        None => p.message.clone(),
    };
    Failure(message, INTERNAL_ERROR)
}

/// The end of a sweep or fuzz: exit status 1 when any run touched an obstacle or failed.
pub fn touched_or_failed(touched: usize, failed: usize) -> Result<(), Failure> {
    if touched > 0 || failed > 0 {
        return Err(Failure(
            format!("{touched} run(s) touched an obstacle, {failed} failed"),
            1,
        ));
    }
    Ok(())
}

/// `trajred list`: the built-in scenarios and their descriptions, the two-link ones
/// (which the built-in run runs) first, then the n-link ones ([`CHAIN_BUILT_IN`]).
pub fn list() -> Result<(), Failure> {
    for (name, text) in BUILT_IN {
        let s = Scenario::from_toml(name, text).map_err(|e| fail(e, 1))?;
        println!("{name:<8} {}", s.description);
    }
    for (name, text) in CHAIN_BUILT_IN {
        let s = ChainRun::from_toml(name, text).map_err(|e| fail(e, 1))?;
        println!("{name:<8} {} ({} links)", s.description, s.arm.chain.n());
    }
    Ok(())
}

/// `trajred show NAME [--full]`: the text of a built-in scenario, or with `full` its
/// complete template ([`trajred::scenario::template::full`]).
pub fn show(name: &str, full: bool) -> Result<(), Failure> {
    let (_, text) = BUILT_IN
        .iter()
        .chain(&CHAIN_BUILT_IN)
        .find(|(n, _)| *n == name)
        .ok_or_else(|| {
            Failure(
                format!("no built-in scenario `{name}`; `trajred list` names them"),
                2,
            )
        })?;
    if full {
        let full = trajred::scenario::template::full(text).map_err(|e| fail(e, 1))?;
        print!("{full}");
    } else {
        print!("{text}");
    }
    Ok(())
}

/// Every built-in scenario, named `assets/NAME.toml` in errors.
pub fn built_ins() -> Result<Vec<Scenario>, Failure> {
    BUILT_IN
        .iter()
        .map(|(n, t)| Scenario::from_toml(&format!("assets/{n}.toml"), t))
        .collect::<Result<Vec<_>, ScenarioError>>()
        .map_err(|e| fail(e, 1))
}

/// The scenario in file `f`; a file that cannot be read, is not UTF-8 or not a valid
/// scenario is bad input.
pub fn read_scenario(f: &str) -> Result<Scenario, Failure> {
    Scenario::from_toml(f, &read_text(f)?).map_err(|e| fail(e, 2))
}

/// The text of scenario file `f` ([`Scenario::read_text`]); bad input (exit status 2)
/// if it cannot be read or is not UTF-8.
pub fn read_text(f: &str) -> Result<String, Failure> {
    Scenario::read_text(f).map_err(|e| Failure(e, 2))
}

/// Checks, before anything runs, that the output folder `dir` can be written: the
/// folder, or the nearest of its parents that exists, is a folder in which a file can be
/// created (a probe file, removed at once). Nothing is created otherwise. Bad input (exit
/// status 2) if not, in one line naming the folder and why.
pub fn check_out(dir: &Path) -> Result<(), Failure> {
    let refuse = |why: String| Failure(format!("--out {}: {why}", dir.display()), 2);
    let mut existing = dir;
    while !existing.as_os_str().is_empty() && std::fs::symlink_metadata(existing).is_err() {
        existing = existing.parent().unwrap_or(Path::new(""));
    }
    let existing = if existing.as_os_str().is_empty() {
        Path::new(".")
    } else {
        existing
    };
    if !existing.is_dir() {
        return Err(refuse(format!(
            "{} is not a folder, so the outputs cannot go there",
            existing.display()
        )));
    }
    let probe = existing.join(format!(".trajred-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(refuse(format!(
            "cannot write in {}: {e}",
            existing.display()
        ))),
    }
}

/// Creates `dir` and writes each `(name, text)` into it, each file atomically.
pub fn write_files<N: AsRef<str>, T: AsRef<str>>(
    dir: &Path,
    files: &[(N, T)],
) -> Result<(), Failure> {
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
