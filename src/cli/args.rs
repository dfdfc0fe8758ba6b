//! The commands and flags of `trajred`, as clap derive structs; their doc comments are
//! the help text. Values are checked here as far as a flag alone can tell (a number is
//! finite, a grid is `CxR`); ranges that depend on a scenario are checked by the
//! settings they fill ([`SweepSettings::check`], [`Overrides::apply`]).

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use trajred::report::fuzz::FuzzSettings;
use trajred::report::sweep::{Overrides, StressValue, SweepSettings};
use trajred::run::{TrialCampaign, TrialSettings};

const AFTER_HELP: &str = "\
Without a command, trajred runs every built-in scenario (the paper's Fig. 1 and a free
path). Outputs (into DIR, default `out`): per scenario NAME.csv (one row per sample),
NAME_series.svg (its time series) and NAME.html (a viewer page to replay it); then
summary.json, paths.svg (one panel per scenario) and, for the built-in run, fig1.svg (the
paper's Fig. 1). `dynamics`
prints its report (JSON with --json); with --out DIR it also writes dynamics.txt,
dynamics.json and error_vs_dt.svg there. Bad input ends with one line on standard error
and exit status 2; nothing is written for a run that fails.

Exit status: 0 every run ended without contact or internal error (reached, blocked,
stopped and missed are outcomes); 1 a run touched an obstacle or its state broke down;
2 bad input or usage; 70 an internal error (a panic), reported as one line; 141 (quietly)
standard output closed before trajred finished writing it, as after SIGPIPE.";

/// trajred: trajectory redundancy on a Rapier-simulated two-link arm
#[derive(Debug, Parser)]
#[command(
    name = "trajred",
    version,
    after_help = AFTER_HELP,
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    /// The command; none runs the built-in scenarios.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The built-in run's flags.
    #[command(flatten)]
    pub run: RunArgs,
}

/// A `trajred` command.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run scenario files (TOML)
    Run(FilesArgs),
    /// List the built-in scenarios
    List,
    /// Print a built-in scenario file (a template)
    Show {
        /// The built-in scenario, as `trajred list` names it.
        name: String,
        /// Every key of the format, with its unit and default as a comment: the
        /// scenario's keys set, every other key commented out at its default.
        #[arg(long)]
        full: bool,
    },
    /// Print the JSON Schema of scenario files (for editors)
    #[command(after_help = "\
Save it as trajred.schema.json and put `#:schema ./trajred.schema.json` at the top of a
scenario file: VS Code with Even Better TOML then checks and completes its keys.")]
    Schema,
    /// The analytic model against the engine, or M, b, g and q̈ at one state
    #[command(after_help = "\
The report compares the analytic model with the engine: model terms, accelerations, order
over the dt ladder, energy, model mismatch on the built-in scenarios. With --state: M, b,
g, analytic and engine q̈ at one state (SI). The arm comes from the built-in `free`
scenario or --scenario FILE.")]
    Dynamics(DynamicsArgs),
    /// Time the planner, controller and closed loop, structured against dense
    #[command(after_help = "\
Use a release build. Progress goes to standard error, the report to standard output.")]
    Bench(BenchArgs),
    /// A closed-loop run per obstacle placement on a grid
    #[command(after_help = "\
Defaults in parentheses. A sweep in which any run touched an obstacle ends with exit
status 1.")]
    Sweep(SweepArgs),
    /// Random well-formed scenes, in parallel: fuzz.csv and a table of outcomes
    #[command(after_help = "\
Each scene's file follows from the seed and its index: `trajred fuzz --show I --seed S`
prints it, `trajred run FILE` runs it. A fuzz in which any run touched an obstacle ends
with exit status 1; one in which a scene panicked (counted `panicked`) with 70.")]
    Fuzz(FuzzArgs),
    /// A ball crossing the path: plan-only against online learning; or (--redundancy) the
    /// two redundancies on n-link arms
    #[command(after_help = "\
Modes: (a) the plan converged at t = 0, filter only; (b)-(d) learning during the motion
with the frozen, constant_velocity and known predictions. A comparison in which any run
touched the ball ends with exit status 1.

--redundancy: seeded scenes of an arm of N links (3) with balls across an intermediate
joint's path, run with (T) trajectory redundancy only (the n-link planner's plan,
joint_task = \"none\"), (K) kinematic redundancy only (the straight-line plan,
joint_task = \"clearance\") and (B) both (the planner's plan, \"clearance\"). Exit
status 1 when a (T) or (B) run touched a ball or any run broke down, 70 when one
panicked; a (K) run's contact is a measured outcome (its straight plan is run on
purpose where its arm would cross the ball) and leaves the status 0.")]
    Compare(CompareArgs),
}

/// `trajred compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Three speeds at one crossing time instead of the full grid (6 x 3).
    #[arg(long)]
    pub quick: bool,
    /// Add mode (e): a converged re-plan every sample ([controller] online = "replan").
    #[arg(long)]
    pub replan: bool,
    /// Both redundancies on arms of more than two links instead: modes (T), (K), (B).
    #[arg(long, conflicts_with_all = ["quick", "replan"])]
    pub redundancy: bool,
    /// With --redundancy: links of the arms (3 to 6; 3).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(3..=6),
          requires = "redundancy")]
    pub links: Option<u8>,
    /// With --redundancy: seed from which every scene's seed is derived (0).
    #[arg(long, value_name = "S", value_parser = seed, requires = "redundancy")]
    pub seed: Option<u64>,
    /// With --redundancy: number of scenes (12).
    #[arg(long, value_name = "K", value_parser = count, requires = "redundancy")]
    pub count: Option<usize>,
    /// With --redundancy: worker threads (rayon's default: one per core).
    #[arg(long, value_name = "N", value_parser = threads, requires = "redundancy")]
    pub threads: Option<usize>,
    /// With --redundancy: print scene I's file instead of running the scenes.
    #[arg(long, value_name = "I", value_parser = index, requires = "redundancy")]
    pub show: Option<usize>,
    /// compare.csv goes here.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

/// `--out DIR` and the stress flags: the built-in run's and `run`'s.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The folder for the outputs.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Stress modes for every scenario run.
    #[command(flatten)]
    pub stress: StressArgs,
}

/// `trajred run FILE...`.
#[derive(Debug, Args)]
pub struct FilesArgs {
    /// Scenario files (TOML); `trajred show NAME` prints a template.
    #[arg(value_name = "FILE", required = true)]
    pub files: Vec<String>,
    /// Run each scene K times from the same start, the target errors of each trial
    /// correcting the next (default: the file's [learning] trials, 1)
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    pub trials: Option<u32>,
    /// When a plan breaks a torque, joint or speed limit, run over the shortest horizon
    /// whose plan keeps half its margin inside the limits (the file's `stretch = true`)
    #[arg(long)]
    pub stretch: bool,
    /// The output folder and stress modes.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The stress flags that the built-in run, `run` and `sweep` share. Each overrides every
/// scenario run; a scenario file's own keys count otherwise.
#[derive(Debug, Args)]
#[command(next_help_heading = "Stress")]
pub struct StressArgs {
    /// The paper's schedule and gains (r = 1, no pre-iterations, K = 50).
    #[arg(long)]
    pub paper: bool,
    /// The controller's estimated masses scaled by X.
    #[arg(long, value_name = "X", value_parser = number, allow_negative_numbers = true)]
    pub mass_scale: Option<f64>,
    /// The controller's estimated inertias scaled by X.
    #[arg(long, value_name = "X", value_parser = number, allow_negative_numbers = true)]
    pub inertia_scale: Option<f64>,
    /// Sensor noise on q, standard deviation in rad.
    #[arg(long, value_name = "RAD", value_parser = number, allow_negative_numbers = true)]
    pub q_noise: Option<f64>,
    /// Sensor noise on dq, standard deviation in rad/s.
    #[arg(long, value_name = "RADPS", value_parser = number, allow_negative_numbers = true)]
    pub qd_noise: Option<f64>,
    /// Torque disturbance, standard deviation in N·m.
    #[arg(long, value_name = "NM", value_parser = number, allow_negative_numbers = true)]
    pub torque_noise: Option<f64>,
    /// Hold the goal S s after T before judging (default: run, the file's hold_s;
    /// sweep, 0.5 or 5 with --paper, whose K = 50 loop settles in about 1 s)
    #[arg(long, value_name = "S", value_parser = hold, allow_negative_numbers = true)]
    pub hold: Option<f64>,
    /// Turn the safety filter off.
    #[arg(long)]
    pub no_filter: bool,
}

impl StressArgs {
    /// The flags as the overrides they stand for ([`Overrides::set`]).
    pub fn overrides(&self) -> Overrides {
        use StressValue::{Flag, Number};
        let mut o = Overrides::default();
        for (option, value) in [
            ("paper", Flag(self.paper)),
            ("mass_scale", Number(self.mass_scale)),
            ("inertia_scale", Number(self.inertia_scale)),
            ("q_noise", Number(self.q_noise)),
            ("qd_noise", Number(self.qd_noise)),
            ("torque_noise", Number(self.torque_noise)),
            ("no_filter", Flag(self.no_filter)),
            ("hold", Number(self.hold)),
        ] {
            let known = o.set(option, value);
            debug_assert!(known, "stress option {option}");
        }
        o
    }
}

/// `trajred dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    /// One state instead of the report: q1,q2,dq1,dq2 (rad, rad/s); for an arm of n
    /// links q1,…,qn,dq1,…,dqn.
    #[arg(long, value_name = "q1,q2,dq1,dq2", value_parser = state, allow_hyphen_values = true)]
    pub state: Option<Joints>,
    /// The torque at --state: t1,t2 (N·m; default 0,0); for n links t1,…,tn.
    #[arg(long, value_name = "t1,t2", value_parser = torque, allow_hyphen_values = true)]
    pub torque: Option<Joints>,
    /// The arm's scenario file (default: the built-in `free`).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<String>,
    /// Gravity G in m/s², acting along −y (default: the scenario's).
    #[arg(long, value_name = "G", value_parser = gravity, allow_negative_numbers = true)]
    pub gravity: Option<f64>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write dynamics.txt, dynamics.json and error_vs_dt.svg into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// `trajred bench`: progress on standard error, the table (or JSON) on standard output.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Horizons N to time the planner at, e.g. 150,600.
    #[arg(long, value_name = "N,N,...", value_parser = sizes)]
    pub sizes: Option<Sizes>,
    /// The dense planner's memory budget in MiB; 0 skips dense.
    #[arg(long, value_name = "M", value_parser = mib)]
    pub dense_budget_mib: Option<usize>,
}

/// Comma-separated per-joint numbers (`--state`, `--torque`): how many the arm needs
/// is checked against its links.
#[derive(Clone, Debug)]
pub struct Joints(pub Vec<f64>);

/// A comma-separated list of horizons.
#[derive(Clone, Debug)]
pub struct Sizes(pub Vec<usize>);

/// A comma-separated list of learning gains (dimensionless).
#[derive(Clone, Debug)]
pub struct Gains(pub Vec<f64>);

/// `trajred sweep` (defaults in parentheses).
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Base scenario; its own obstacles stay (the built-in `free`).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<String>,
    /// Placements along x across the path (41x21).
    #[arg(long, value_name = "CxR", value_parser = grid)]
    pub grid: Option<(usize, usize)>,
    /// Extent of the grid along x across the path, m (0.45x0.30).
    #[arg(long, value_name = "AxB", value_parser = span)]
    pub span: Option<(f64, f64)>,
    /// Ball radius in m, repeatable (0.05).
    #[arg(long, value_name = "R", value_parser = radius, allow_negative_numbers = true)]
    pub radius: Vec<f64>,
    /// Worker threads (rayon's default: one per core).
    #[arg(long, value_name = "N", value_parser = threads)]
    pub threads: Option<usize>,
    /// Seed of the runs' noise (0).
    #[arg(long, value_name = "N", value_parser = seed, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Run each placement K times from the same start, each trial's target errors
    /// correcting the next; the tables give the last trial (default: the file's
    /// [learning] trials, 1). With --gains: the trials per gain (5).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    pub trials: Option<u32>,
    /// Instead of the grid: the scenario (its own obstacles) learning across trials at
    /// each learning gain β, e.g. 0.5,1,1.5; gains.csv and a table of error per trial,
    /// with the predicted ratio ρ(I − βJ) and the boundary on β.
    #[arg(long, value_name = "B,B,...", value_parser = gains, conflicts_with_all = ["grid", "span", "radius"])]
    pub gains: Option<Gains>,
    /// sweep.csv, sweep_timing.csv and sweep.svg go here (with --gains: gains.csv).
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Stress modes for every run.
    #[command(flatten)]
    pub stress: StressArgs,
}

impl SweepArgs {
    /// The sweep's settings: the defaults of [`SweepSettings`] where a flag is not given.
    /// The hold is `--hold`, else [`trajred::report::sweep::PAPER_HOLD_S`] with
    /// `--paper`, else the default; it is not a stress override in a sweep.
    pub fn settings(&self) -> (SweepSettings, Overrides) {
        let mut s = SweepSettings::default();
        if let Some((c, r)) = self.grid {
            (s.columns, s.rows) = (c, r);
        }
        if let Some((a, b)) = self.span {
            (s.along, s.across) = (a, b);
        }
        if !self.radius.is_empty() {
            s.radii = self.radius.clone();
        }
        if let Some(seed) = self.seed {
            s.seed = seed;
        }
        s.learning.trials = self.trials.map(|k| k as usize);
        let mut overrides = self.stress.overrides();
        s.take_hold(&mut overrides);
        (s, overrides)
    }
}

/// `trajred fuzz` (defaults in parentheses).
#[derive(Debug, Args)]
pub struct FuzzArgs {
    /// Number of scenes (200).
    #[arg(long, value_name = "N", value_parser = count)]
    pub count: Option<usize>,
    /// Seed from which every scene's seed is derived (0).
    #[arg(long, value_name = "S", value_parser = seed)]
    pub seed: Option<u64>,
    /// Worker threads (rayon's default: one per core).
    #[arg(long, value_name = "N", value_parser = threads)]
    pub threads: Option<usize>,
    /// Print scene I's file instead of running the scenes.
    #[arg(long, value_name = "I", value_parser = index)]
    pub show: Option<usize>,
    /// fuzz.csv goes here.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Turn the safety filter off in every scene.
    #[arg(long)]
    pub no_filter: bool,
    /// Run each scene K times from the same start, learning across the trials; the
    /// table and fuzz.csv give the last trial, a table per trial follows (1).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    pub trials: Option<u32>,
    /// The controller's masses and inertias F off, scene i getting the sign
    /// combination i mod 4 of (−F, −F), (−F, +F), (+F, −F), (+F, +F) (0).
    #[arg(long, value_name = "F", value_parser = number)]
    pub model_error: Option<f64>,
    /// Sensor noise on q in every scene, standard deviation in rad (the scene's, 0).
    #[arg(long, value_name = "RAD", value_parser = number)]
    pub q_noise: Option<f64>,
    /// Scenes with moving, appearing and vanishing obstacles, split into passable and
    /// threat scenes (with --show: print a moving scene's file).
    #[arg(long)]
    pub moving: bool,
    /// The static scenes with torque limits at 30–80 % of their unlimited plan's peaks
    /// (with --links N: the n-link scenes; with --show: print a limited scene's file,
    /// its limits included).
    #[arg(long, conflicts_with = "moving")]
    pub limits: bool,
    /// Random scenes of an arm of N links (3 to 6) around static balls (with --moving:
    /// moving balls), planned by the n-link planner (with --show: print such a scene's
    /// file).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(3..=6),
          conflicts_with_all = ["no_filter", "trials", "model_error", "q_noise"])]
    pub links: Option<u8>,
    /// With --links N --limits: run each scene whose plan breaks a torque or speed limit
    /// over its least duration (`stretch = true`).
    #[arg(long, requires = "limits", requires = "links")]
    pub stretch: bool,
}

impl FuzzArgs {
    /// The fuzz's settings: the defaults of [`FuzzSettings`] where a flag is not given.
    pub fn settings(&self) -> FuzzSettings {
        let d = FuzzSettings::default();
        FuzzSettings {
            count: self.count.unwrap_or(d.count),
            seed: self.seed.unwrap_or(d.seed),
            filter: !self.no_filter,
            trials: TrialCampaign {
                learning: TrialSettings {
                    trials: self.trials.map(|k| k as usize),
                    gain: None,
                },
                model_error: self.model_error.unwrap_or(0.0),
                q_noise: self.q_noise,
            },
        }
    }
}

fn count(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .map_err(|_| format!("`{v}` is not a whole number of scenes"))
}

fn index(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .map_err(|_| format!("`{v}` is not a scene index (a whole number ≥ 0)"))
}

/// A finite number.
fn finite(v: &str) -> Option<f64> {
    v.parse::<f64>().ok().filter(|x| x.is_finite())
}

fn number(v: &str) -> Result<f64, String> {
    finite(v).ok_or_else(|| format!("`{v}` is not a number; a number"))
}

fn hold(v: &str) -> Result<f64, String> {
    finite(v).ok_or_else(|| format!("`{v}` is not a number; a time in s ≥ 0"))
}

fn radius(v: &str) -> Result<f64, String> {
    finite(v).ok_or_else(|| format!("`{v}` is not a number; a radius in m > 0"))
}

fn gravity(v: &str) -> Result<f64, String> {
    finite(v)
        .filter(|g| *g >= 0.0)
        .ok_or_else(|| format!("needs a finite number ≥ 0 (m/s², acting along −y), got `{v}`"))
}

/// `2n` (state) or `n` (torque) comma-separated finite numbers for an arm of 2 to 6
/// links; two links keep the two-link message.
fn joints(v: &str, per_joint: usize, what: &str) -> Result<Joints, String> {
    let parts: Option<Vec<f64>> = v.split(',').map(|w| finite(w.trim())).collect();
    match parts {
        Some(p) if p.len() % per_joint == 0 && (2..=6).contains(&(p.len() / per_joint)) => {
            Ok(Joints(p))
        }
        _ => Err(format!(
            "needs {} comma-separated finite numbers {what}, got `{v}`",
            2 * per_joint
        )),
    }
}

fn state(v: &str) -> Result<Joints, String> {
    joints(v, 2, "q1,q2,dq1,dq2 (rad, rad/s; n links: q1..qn,dq1..dqn)")
}

fn torque(v: &str) -> Result<Joints, String> {
    joints(v, 1, "t1,t2 (N·m; n links: t1..tn)")
}

fn sizes(v: &str) -> Result<Sizes, String> {
    v.split(',')
        .map(|w| w.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map(Sizes)
        .map_err(|_| format!("`{v}` is not a comma-separated list of whole numbers"))
}

fn mib(v: &str) -> Result<usize, String> {
    v.parse()
        .map_err(|_| format!("`{v}` is not a whole number of MiB (0 skips dense)"))
}

/// `AxB`; `what` says what A and B are.
fn pair<T: std::str::FromStr>(v: &str, what: &str) -> Result<(T, T), String> {
    let bad = || format!("`{v}` is not of the form AxB; {what}");
    let (a, b) = v.split_once('x').ok_or_else(bad)?;
    Ok((a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?))
}

fn grid(v: &str) -> Result<(usize, usize), String> {
    pair(v, "whole numbers of placements, e.g. 41x21")
}

fn span(v: &str) -> Result<(f64, f64), String> {
    pair(v, "extents in m, e.g. 0.45x0.30")
}

/// Comma-separated finite numbers (the range is checked by the gain sweep).
fn gains(v: &str) -> Result<Gains, String> {
    v.split(',')
        .map(|w| finite(w.trim()))
        .collect::<Option<Vec<f64>>>()
        .map(Gains)
        .ok_or_else(|| format!("`{v}` is not a comma-separated list of gains (numbers)"))
}

fn threads(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .ok()
        .filter(|n| *n >= 1)
        .ok_or_else(|| format!("`{v}` is not a whole number of threads ≥ 1"))
}

fn seed(v: &str) -> Result<u64, String> {
    v.parse::<u64>()
        .map_err(|_| format!("`{v}` is not a whole number ≥ 0"))
}
