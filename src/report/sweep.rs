//! `trajred sweep`: one full closed-loop run for every obstacle placement on a grid
//! around the path, in parallel.
//!
//! # The grid
//!
//! For a base scenario with start tip `S` and target `T` (no via points needed), let
//! `m = (S + T)/2` be the path's midpoint, `ê = (T − S)/|T − S|` the unit vector along
//! the path and `n̂` the unit normal 90° to its left (counter-clockwise). Placement
//! `(c, r)` of a `C × R` grid over `A × B` metres puts a ball obstacle's centre at
//!
//! ```text
//! x(c, r) = m + u_c ê + w_r n̂,   u_c = −A/2 + A·c/(C − 1),   w_r = −B/2 + B·r/(R − 1)
//! ```
//!
//! for `c = 0..C`, `r = 0..R` (a single column or row sits on the midpoint: `u = 0` or
//! `w = 0`). The default, 41 × 21 over 0.45 m × 0.30 m, spaces the centres 11.25 mm
//! along and 15 mm across the path and reaches 10 cm past either end of the 25 cm path.
//! Every radius given is swept over the same grid. The ball is added to the base
//! scenario's own obstacles.
//!
//! Placements are numbered radius by radius, then row by row (`w` from the right of
//! the path to its left), then column by column (`u` from the start's side to the
//! target's): `index = (k·R + r)·C + c` for radius `k`.
//!
//! # Each run
//!
//! The scenario with the ball is checked as a scenario file would be
//! ([`Scenario::check`]); a placement it rejects (the ball overlaps the arm at its
//! start pose) is counted as *rejected as bad input* and not run. Otherwise it runs
//! end to end in the engine ([`crate::run::run`]) and the run's outcome, final
//! error, minimum clearance, contact steps and safety-filter interventions are kept.
//!
//! # Determinism
//!
//! Each run depends only on its placement and its seed, `mix(seed ⊕ mix(index))`
//! (SplitMix64's mixer, [`crate::rng::mix`], cut to 53 bits), never on the thread
//! that ran it or the order in which runs finished, and the results are collected in
//! placement order. So everything written from them except the wall times is the same,
//! byte for byte, between runs and between thread counts.

use crate::control::controller::ControllerSettings;
use crate::geometry::obstacle::Obstacle;
use crate::rng::mix;
use crate::run::{Outcome, TrialRow, TrialSettings};
use crate::scenario::{Scenario, MAX_SEED, MAX_TRIALS};
use nalgebra::{Point2, Vector2};
use rayon::prelude::*;
use std::time::Instant;

mod counts;
pub mod gains;

pub use counts::Counts;

/// The hold of a sweep under the paper's schedule and gains (`--paper`) unless
/// `--hold` says otherwise, in s. The paper's `K_p = K_d = 50` (1/s², 1/s) puts the
/// tracking loop's poles at the roots of `s² + 50 s + 50`, `−48.98` and `−1.021` 1/s: a
/// position error decays with a 0.98 s time constant, so an arm a few millimetres off
/// at `T` needs seconds to come within 1 mm. Five seconds are five time constants, and
/// long enough for new motions ([`crate::run`]).
pub const PAPER_HOLD_S: f64 = 5.0;

/// The grid and the radii of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSettings {
    /// Grid points along the path, `C` (count, ≥ 1).
    pub columns: usize,
    /// Grid points across the path, `R` (count, ≥ 1).
    pub rows: usize,
    /// Extent of the grid along the path, `A`, in m.
    pub along: f64,
    /// Extent of the grid across the path, `B`, in m.
    pub across: f64,
    /// Ball radii, in m, each swept over the whole grid.
    pub radii: Vec<f64>,
    /// Seed from which each run's noise seed is derived.
    pub seed: u64,
    /// Time every run keeps holding its goal after `T` before its outcome is judged,
    /// in s (replaces the base scenario's `outcome.hold_s`; a multiple of its `dt_s`).
    pub hold: f64,
    /// Trials per placement and their gain (`sweep --trials K`; the default, none set,
    /// keeps the base scenario's `[learning]`).
    pub learning: TrialSettings,
}

impl Default for SweepSettings {
    /// 41 × 21 over 0.45 m × 0.30 m, one radius of 5 cm (the paper's ball), seed 0,
    /// and a 0.5 s hold: a run that the safety filter held back, or that carries a
    /// model error, is judged once it has had the time to settle (at `T` exactly, with
    /// `hold = 0`, such runs are often still moving).
    fn default() -> Self {
        Self {
            columns: 41,
            rows: 21,
            along: 0.45,
            across: 0.30,
            radii: vec![0.05],
            seed: 0,
            hold: 0.5,
            learning: TrialSettings::default(),
        }
    }
}

/// A setting of a sweep or a fuzz, or a stress override, that a [`SettingError`] names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// [`SweepSettings::columns`] and [`SweepSettings::rows`].
    Grid,
    /// [`SweepSettings::along`] and [`SweepSettings::across`].
    Span,
    /// [`SweepSettings::radii`].
    Radii,
    /// The seed of a sweep's noise or of a fuzz.
    Seed,
    /// The hold after `T`, [`SweepSettings::hold`] or [`Overrides::hold`].
    Hold,
    /// [`Overrides::mass_scale`].
    MassScale,
    /// [`Overrides::inertia_scale`].
    InertiaScale,
    /// [`Overrides::q_noise`].
    QNoise,
    /// [`Overrides::qd_noise`].
    QdNoise,
    /// [`Overrides::torque_noise`].
    TorqueNoise,
    /// The number of fuzz scenes.
    Count,
    /// Trials per run ([`TrialSettings::trials`]).
    Trials,
    /// The learning gains of a gain sweep ([`gains`]).
    Gains,
    /// The model error of a fuzz (its fraction).
    ModelError,
}

impl Setting {
    /// The setting's field name, e.g. `columns, rows`.
    pub fn field(&self) -> &'static str {
        match self {
            Setting::Grid => "columns, rows",
            Setting::Span => "along, across",
            Setting::Radii => "radii",
            Setting::Seed => "seed",
            Setting::Hold => "hold",
            Setting::MassScale => "mass_scale",
            Setting::InertiaScale => "inertia_scale",
            Setting::QNoise => "q_noise",
            Setting::QdNoise => "qd_noise",
            Setting::TorqueNoise => "torque_noise",
            Setting::Count => "count",
            Setting::Trials => "trials",
            Setting::Gains => "gains",
            Setting::ModelError => "model_error",
        }
    }
}

/// A sweep or fuzz setting or a stress override out of range: which setting, and the
/// value given with what is allowed. (The command line names the flag that sets it.)
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: {message}", setting.field())]
pub struct SettingError {
    /// The setting.
    pub setting: Setting,
    /// The value given and what is allowed.
    pub message: String,
}

/// A [`SettingError`] for `setting`.
pub fn setting_error<T>(setting: Setting, message: String) -> Result<T, SettingError> {
    Err(SettingError { setting, message })
}

/// Checks a number of trials per run (1 to [`MAX_TRIALS`], or none set).
pub fn check_trials(trials: Option<usize>) -> Result<(), SettingError> {
    match trials {
        Some(k) if !(1..=MAX_TRIALS).contains(&k) => setting_error(
            Setting::Trials,
            format!("{k} must be a whole number from 1 to {MAX_TRIALS}"),
        ),
        _ => Ok(()),
    }
}

impl SweepSettings {
    /// Checks the settings; the error names the setting
    /// and what is allowed.
    pub fn check(&self) -> Result<(), SettingError> {
        let points = self.columns.saturating_mul(self.rows);
        if self.columns == 0 || self.rows == 0 || points > 1_000_000 {
            return setting_error(
                Setting::Grid,
                format!(
                    "{}x{} must be at least 1x1 and at most 1000000 points",
                    self.columns, self.rows
                ),
            );
        }
        let extent = |x: f64| x.is_finite() && x >= 0.0;
        if !(extent(self.along) && extent(self.across)) {
            return setting_error(
                Setting::Span,
                format!(
                    "{} m x {} m must be two finite numbers ≥ 0",
                    self.along, self.across
                ),
            );
        }
        if self.radii.is_empty() || self.radii.len() > 100 {
            return setting_error(Setting::Radii, "give from 1 to 100 radii".into());
        }
        if let Some(r) = self.radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
            return setting_error(
                Setting::Radii,
                format!("{r} must be a finite number of m > 0"),
            );
        }
        if self.seed > MAX_SEED {
            return setting_error(
                Setting::Seed,
                format!("{} must be at most {MAX_SEED}", self.seed),
            );
        }
        if !(self.hold.is_finite() && self.hold >= 0.0) {
            return setting_error(
                Setting::Hold,
                format!("{} s must be a finite number ≥ 0", self.hold),
            );
        }
        check_trials(self.learning.trials)
    }

    /// Takes the sweep's hold from `overrides`: their `hold` (taken out of them: in a
    /// sweep the hold is a setting, not a stress override), else [`PAPER_HOLD_S`] with
    /// `paper`, else the settings' own.
    pub fn take_hold(&mut self, overrides: &mut Overrides) {
        self.hold = overrides.hold.take().unwrap_or(if overrides.paper {
            PAPER_HOLD_S
        } else {
            self.hold
        });
    }

    /// Number of placements: grid points times radii.
    pub fn len(&self) -> usize {
        self.columns * self.rows * self.radii.len()
    }

    /// True when there is no placement.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Changes a sweep (or a run) makes to its base scenario: the stress modes. `None`
/// keeps the base scenario's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Use the paper's schedule and gains (`controller.preset = "paper"`), keeping the
    /// base scenario's safety-filter settings.
    pub paper: bool,
    /// Scale of the controller's estimated masses (`estimate.mass_scale`).
    pub mass_scale: Option<f64>,
    /// Scale of the controller's estimated inertias (`estimate.inertia_scale`).
    pub inertia_scale: Option<f64>,
    /// Sensor noise on `q`, in rad (`stress.q_noise_rad`).
    pub q_noise: Option<f64>,
    /// Sensor noise on `q̇`, in rad/s (`stress.qd_noise_rad_per_s`).
    pub qd_noise: Option<f64>,
    /// Torque disturbance, in N·m (`stress.torque_noise_nm`).
    pub torque_noise: Option<f64>,
    /// Safety filter on or off (`controller.safety_filter`).
    pub filter: Option<bool>,
    /// Hold after `T` before the outcome is judged, in s (`outcome.hold_s`; a whole
    /// multiple of the scenario's `dt_s`). A sweep's own hold
    /// ([`SweepSettings::hold`]) replaces it.
    pub hold: Option<f64>,
}

/// The kind of value a stress option takes: a flag (on or off) or a number (`None`:
/// the base scenario's).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StressKind {
    /// On or off.
    Flag,
    /// A number in the option's unit, or none.
    Number,
}

/// A stress option's value, as [`Overrides::set`] takes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StressValue {
    /// A flag's value.
    Flag(bool),
    /// A number's value, in the option's unit (`None`: the base scenario's).
    Number(Option<f64>),
}

/// The stress options by name, each with its kind: the Python binding's keywords; the
/// binary's flags are the same names with `-` for `_` (`--mass-scale`).
pub const STRESS_OPTIONS: [(&str, StressKind); 8] = [
    ("paper", StressKind::Flag),
    ("mass_scale", StressKind::Number),
    ("inertia_scale", StressKind::Number),
    ("q_noise", StressKind::Number),
    ("qd_noise", StressKind::Number),
    ("torque_noise", StressKind::Number),
    ("no_filter", StressKind::Flag),
    ("hold", StressKind::Number),
];

impl Overrides {
    /// Sets the stress option `option` (a name of [`STRESS_OPTIONS`]) to `value`:
    /// `no_filter` on turns the filter off, off keeps the base scenario's. False (and
    /// nothing set) for an unknown option or a value of the wrong kind.
    pub fn set(&mut self, option: &str, value: StressValue) -> bool {
        use StressValue::{Flag, Number};
        match (option, value) {
            ("paper", Flag(on)) => self.paper = on,
            ("mass_scale", Number(x)) => self.mass_scale = x,
            ("inertia_scale", Number(x)) => self.inertia_scale = x,
            ("q_noise", Number(x)) => self.q_noise = x,
            ("qd_noise", Number(x)) => self.qd_noise = x,
            ("torque_noise", Number(x)) => self.torque_noise = x,
            ("no_filter", Flag(on)) => self.filter = on.then_some(false),
            ("hold", Number(x)) => self.hold = x,
            _ => return false,
        }
        true
    }

    /// The stress modes in words (`nominal` for none), e.g. for a figure's title.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.paper {
            parts.push("the paper's schedule and gains".to_string());
        }
        if let Some(x) = self.mass_scale {
            parts.push(format!("masses ×{x}"));
        }
        if let Some(x) = self.inertia_scale {
            parts.push(format!("inertias ×{x}"));
        }
        if let Some(x) = self.q_noise {
            parts.push(format!("q noise {x} rad"));
        }
        if let Some(x) = self.qd_noise {
            parts.push(format!("q̇ noise {x} rad/s"));
        }
        if let Some(x) = self.torque_noise {
            parts.push(format!("torque noise {x} N·m"));
        }
        if self.filter == Some(false) {
            parts.push("safety filter off".to_string());
        }
        if let Some(h) = self.hold {
            parts.push(format!("hold {h} s"));
        }
        if parts.is_empty() {
            "nominal".to_string()
        } else {
            parts.join(", ")
        }
    }

    /// Applies the overrides to `scenario`. The error names the setting and what
    /// is allowed.
    pub fn apply(&self, scenario: &mut Scenario) -> Result<(), SettingError> {
        let positive = |setting: Setting, x: Option<f64>| match x {
            Some(v) if !(v.is_finite() && v > 0.0) => {
                setting_error(setting, format!("{v} must be a finite number > 0"))
            }
            _ => Ok(x),
        };
        let non_negative = |setting: Setting, x: Option<f64>| match x {
            Some(v) if !(v.is_finite() && v >= 0.0) => {
                setting_error(setting, format!("{v} must be a finite number ≥ 0"))
            }
            _ => Ok(x),
        };
        if self.paper {
            scenario.controller = ControllerSettings {
                safety: scenario.controller.safety,
                ..ControllerSettings::paper()
            };
            // The paper's behaviour, as the `paper` preset: learn until clear.
            scenario.objective = crate::plan::cost::Objective::Clear;
        }
        if let Some(x) = positive(Setting::MassScale, self.mass_scale)? {
            scenario.mass_scale = x;
        }
        if let Some(x) = positive(Setting::InertiaScale, self.inertia_scale)? {
            scenario.inertia_scale = x;
        }
        if let Some(x) = non_negative(Setting::QNoise, self.q_noise)? {
            scenario.stress.q_noise = x;
        }
        if let Some(x) = non_negative(Setting::QdNoise, self.qd_noise)? {
            scenario.stress.qd_noise = x;
        }
        if let Some(x) = non_negative(Setting::TorqueNoise, self.torque_noise)? {
            scenario.stress.torque_noise = x;
        }
        if let Some(on) = self.filter {
            scenario.controller.safety.enabled = on;
        }
        if let Some(hold) = self.hold {
            set_hold(scenario, hold)?;
        }
        Ok(())
    }
}

/// Sets the hold of `scenario` to `hold` s ([`Scenario::set_hold`]); the error names
/// the hold and what is allowed.
fn set_hold(s: &mut Scenario, hold: f64) -> Result<(), SettingError> {
    let name = s.name.clone();
    if s.set_hold(&name, hold).is_err() {
        return setting_error(
            Setting::Hold,
            format!(
                "{hold} s must be a finite number ≥ 0 and a whole multiple of the \
                 scenario's dt_s = {} s (at most 1000000 samples in all)",
                s.dt
            ),
        );
    }
    Ok(())
}

/// The base scenario of a sweep: `scenario` with the stress `overrides` and the sweep's
/// hold applied. The error names the setting and what is allowed.
pub fn base(
    scenario: &Scenario,
    settings: &SweepSettings,
    overrides: &Overrides,
) -> Result<Scenario, SettingError> {
    settings.check()?;
    let mut s = scenario.clone();
    overrides.apply(&mut s)?;
    set_hold(&mut s, settings.hold)?;
    Ok(s)
}

/// One obstacle placement of a sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Position in the sweep (see the module doc).
    pub index: usize,
    /// Index of the radius in [`SweepSettings::radii`].
    pub radius_index: usize,
    /// Ball radius, in m.
    pub radius: f64,
    /// Grid column `c` (along the path).
    pub column: usize,
    /// Grid row `r` (across the path).
    pub row: usize,
    /// Offset along the path from its midpoint, `u`, in m.
    pub along: f64,
    /// Offset across the path from its midpoint (left positive), `w`, in m.
    pub across: f64,
    /// The ball's centre, in m.
    pub center: Point2<f64>,
}

/// The frame of a sweep: the path's midpoint and its unit along/left vectors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathFrame {
    /// Midpoint of the straight start–target path, in m.
    pub mid: Point2<f64>,
    /// Unit vector from the start towards the target.
    pub along: Vector2<f64>,
    /// Unit normal 90° to the left of `along`.
    pub left: Vector2<f64>,
}

impl PathFrame {
    /// The frame of `scenario`'s straight path (`along = +x` when start and target
    /// coincide).
    pub fn of(scenario: &Scenario) -> Self {
        let s = scenario.start_position();
        let chord = scenario.target - s;
        let along = if chord.norm() > 0.0 {
            chord / chord.norm()
        } else {
            Vector2::x()
        };
        Self {
            mid: nalgebra::center(&s, &scenario.target),
            along,
            left: Vector2::new(-along.y, along.x),
        }
    }

    /// World point of the frame coordinates `(u, w)`, in m.
    pub fn point(&self, u: f64, w: f64) -> Point2<f64> {
        self.mid + u * self.along + w * self.left
    }

    /// Frame coordinates `(u, w)` of a world point, in m.
    pub fn coordinates(&self, p: &Point2<f64>) -> (f64, f64) {
        let d = p - self.mid;
        (d.dot(&self.along), d.dot(&self.left))
    }
}

fn offset(span: f64, k: usize, count: usize) -> f64 {
    if count <= 1 {
        0.0
    } else {
        -0.5 * span + span * k as f64 / (count - 1) as f64
    }
}

/// Every placement of a sweep over `base`'s path, in placement order.
pub fn placements(base: &Scenario, settings: &SweepSettings) -> Vec<Placement> {
    let frame = PathFrame::of(base);
    let mut out = Vec::with_capacity(settings.len());
    for (radius_index, &radius) in settings.radii.iter().enumerate() {
        for row in 0..settings.rows {
            for column in 0..settings.columns {
                let along = offset(settings.along, column, settings.columns);
                let across = offset(settings.across, row, settings.rows);
                out.push(Placement {
                    index: out.len(),
                    radius_index,
                    radius,
                    column,
                    row,
                    along,
                    across,
                    center: frame.point(along, across),
                });
            }
        }
    }
    out
}

/// The noise seed of run `index` of a sweep seeded with `seed` (53 bits).
pub fn run_seed(seed: u64, index: usize) -> u64 {
    mix(seed ^ mix(index as u64)) >> 11
}

/// The scenario of one placement: `base` with the ball added and the run's seed, as
/// checked by [`Scenario::check`] (an `Err` is a placement rejected as bad input).
pub fn scenario_for(
    base: &Scenario,
    settings: &SweepSettings,
    placement: &Placement,
) -> Result<Scenario, crate::scenario::ScenarioError> {
    let mut s = base.clone();
    s.name = format!("{}-sweep-{}", base.name, placement.index);
    s.obstacles.push(Obstacle::Ball {
        center: placement.center,
        radius: placement.radius,
    });
    s.stress.seed = run_seed(settings.seed, placement.index);
    s.check(&format!("placement {}", placement.index))?;
    Ok(s)
}

/// How a placement ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepOutcome {
    /// The run's outcome.
    Run(Outcome),
    /// The placement was rejected as bad input (the ball overlaps the start arm).
    Rejected,
    /// The run could not be set up (not expected after the scenario check).
    Failed,
    /// The run panicked, an internal error (`trajred fuzz` catches it,
    /// [`crate::report::panics`]).
    Panicked,
}

impl SweepOutcome {
    /// The word in `sweep.csv` and `fuzz.csv`: a run outcome's name, `rejected`,
    /// `failed` or `panicked`.
    pub fn name(&self) -> &'static str {
        match self {
            SweepOutcome::Run(o) => o.name(),
            SweepOutcome::Rejected => "rejected",
            SweepOutcome::Failed => "failed",
            SweepOutcome::Panicked => "panicked",
        }
    }
}

/// The result of one placement.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRun {
    /// The placement.
    pub placement: Placement,
    /// How it ended.
    pub outcome: SweepOutcome,
    /// Why, in words: the blocking or stopping obstacle, the misses, the rejection.
    pub reason: String,
    /// Final distance to the target, in m (NaN when not run).
    pub final_error: f64,
    /// Final end-effector speed, in m/s (NaN when not run).
    pub final_speed: f64,
    /// Smallest clearance over the run, in m (NaN when not run).
    pub min_clearance: f64,
    /// Rows with an engine contact.
    pub contact_steps: usize,
    /// Rows where the safety filter changed the command.
    pub filter_interventions: usize,
    /// Largest change of the command by the filter, in m/s².
    pub filter_peak_dnu: f64,
    /// New motions the hold gave the arm ([`crate::run`]).
    pub replans: usize,
    /// One row per trial when the placement learned across trials (empty otherwise,
    /// and for a placement not run); the other fields are the last trial's.
    pub trials: Vec<TrialRow>,
    /// Wall time of the run, in s (not deterministic; kept out of `sweep.csv`).
    pub wall: f64,
}

/// Runs one placement.
pub fn run_placement(base: &Scenario, settings: &SweepSettings, placement: &Placement) -> SweepRun {
    let start = Instant::now();
    let mut run = SweepRun {
        placement: *placement,
        outcome: SweepOutcome::Rejected,
        reason: String::new(),
        final_error: f64::NAN,
        final_speed: f64::NAN,
        min_clearance: f64::NAN,
        contact_steps: 0,
        filter_interventions: 0,
        filter_peak_dnu: 0.0,
        replans: 0,
        trials: Vec::new(),
        wall: 0.0,
    };
    let scenario = match scenario_for(base, settings, placement) {
        Ok(s) => s,
        Err(e) => {
            run.reason = rejection(&e);
            run.wall = start.elapsed().as_secs_f64();
            return run;
        }
    };
    match settings.learning.run(&scenario) {
        Err(e) => {
            run.outcome = SweepOutcome::Failed;
            run.reason = e.to_string();
        }
        Ok((e, trials)) => {
            run.trials = trials.unwrap_or_default();
            run.outcome = SweepOutcome::Run(e.outcome);
            run.final_error = e.final_error;
            run.final_speed = e.final_speed;
            run.min_clearance = e.min_clearance;
            run.contact_steps = e.contact_steps;
            run.filter_interventions = e.filter_interventions;
            run.filter_peak_dnu = e.filter_peak_dnu;
            run.replans = e.replans;
            run.reason = reason(&scenario, &e);
        }
    }
    run.wall = start.elapsed().as_secs_f64();
    run
}

/// Why a scenario was rejected, in words: the key and what is allowed (without the
/// file, which the CSV row names). `trajred sweep` and `trajred fuzz` write it.
pub fn rejection(e: &crate::scenario::ScenarioError) -> String {
    if e.key.is_empty() {
        e.message.clone()
    } else {
        format!("{}: {}", e.key, e.message)
    }
}

/// Why a run ended as it did, in words: the blocking obstacle and the stop point, the
/// obstacle the safety filter held the arm off, or the final error of a miss (empty
/// for a reached target). `trajred sweep` and `trajred fuzz` write it in their CSVs.
pub fn reason(scenario: &Scenario, e: &crate::run::Episode) -> String {
    match (&e.outcome, &e.blocked, &e.stopped) {
        (Outcome::Blocked, Some(b), _) => b.describe(scenario.margin, &scenario.target),
        (Outcome::Stopped, _, Some(s)) => format!(
            "the safety filter held link {} off obstacle {}; at rest {:.1} mm from the \
             goal, {:.1} mm clear",
            s.link + 1,
            s.obstacle,
            s.goal_error * 1e3,
            s.final_clearance * 1e3
        ),
        (Outcome::Missed, _, _) => format!(
            "final error {:.3} mm, speed {:.2} mm/s",
            e.final_error * 1e3,
            e.final_speed * 1e3
        ),
        (Outcome::Diverged, _, _) => format!(
            "the state broke down at {:.3} s (not finite); the run stopped there",
            e.diverged_at.unwrap_or(f64::NAN)
        ),
        _ => String::new(),
    }
}

/// Runs every placement of a sweep over `base` (see [`base`]), in parallel on rayon's current thread
/// pool (use `ThreadPool::install` to choose one), calling `progress` as each run
/// ends (from the worker thread, in no set order). Returns the runs in placement order.
pub fn run(
    base: &Scenario,
    settings: &SweepSettings,
    progress: &(dyn Fn(&SweepRun) + Sync),
) -> Vec<SweepRun> {
    placements(base, settings)
        .par_iter()
        .map(|p| {
            let r = run_placement(base, settings, p);
            progress(&r);
            r
        })
        .collect()
}
