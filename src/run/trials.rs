//! Learning across trials: the point-to-point iterative learning control of the
//! paper's ref. \[7\] on top of the online controller (Sec. III–IV).
//!
//! A scene is run `K` times from the same start state. After trial `k` the errors at
//! every target point are measured from the engine's state (the rows of the episode):
//!
//! ```text
//! e_k = z_ref − [x(w_1); ẋ(w_1); …; x(w_L); ẋ(w_L)]      (eq. 17, the true arm)
//! ```
//!
//! and the tracking input of the next trial is corrected in target space (eq. 21):
//!
//! ```text
//! ν_R^{k+1} = ν_R^k + β (ΦG)† e_k,   i.e.  c_{k+1} = c_k + β e_k,  ν_R = ν_R* + (ΦG)† c
//! ```
//!
//! ([`crate::plan::planner::Planner::correct_range`], O(N·pL) through the Gram block).
//! The correction is served on top of the learned plan: the null-space input learned
//! for clearance (eqs. 23–24) is learned on the plan without it, the one the arm is made
//! to meet at the targets, so every trial learns the same plan from the same start and
//! [`run_trials`] learns it once. Where the path the arm is predicted to take (the
//! served plan plus the previous trial's measured tracking offset) would not clear the
//! obstacles by half the margin, the trial learns the plan afresh with the correction
//! inside it ([`crate::plan::planner::Planner::correct_learned_range`]). A trial whose
//! error grew past the best one's adds no correction: the gain halves and the next
//! trial starts from the best trial's. The safety filter stays on in every trial; a
//! blocked run is never corrected (its target stays blocked: the loop ends after its
//! first trial), and a trial that the filter stopped short of its goal adds no
//! correction.
//!
//! **Convergence.** The model's `ΦG` moves the *planned* targets by exactly `c`
//! (`ΦG (ΦG)† = I`). The closed loop (plan, feedback through the wrong model, the
//! engine) moves the *true* targets by `J c` to first order, `J = ΦG_true (ΦG_model)†`,
//! a `pL × pL` matrix. So `e(c) = e(0) − J c` and
//!
//! ```text
//! e_{k+1} = (I − β J) e_k,      converging iff  ρ(I − β J) < 1.
//! ```
//!
//! With a perfect model and a stiff feedback `J = I` and `β = 1` lands in one trial
//! (the model-exact step). `J` is measured ([`closed_loop_gain`]): `pL` extra runs, each
//! with `c` a small step along one target-space direction. For `J`'s eigenvalues
//! `λ_i` the iteration converges for `0 < β < 2 Re λ_i / |λ_i|²` for every `i`; the
//! default [`DEFAULT_GAIN`] is 1 (measured on the built-ins with ±20 % mass and inertia
//! error: see the docs' learning page).

use super::duration::prepare_stretched;
use super::outcome::{Episode, EpisodeError, Outcome};
use super::prepare::{enough_clearance, path_clearance, prepare_corrected};
use super::sample_loop::{run_planned, Planned};
use crate::scenario::Scenario;
use nalgebra::{DMatrix, Point2};

/// The default learning gain `β` (dimensionless): the model-exact step (the
/// scenario's default, [`crate::scenario::DEFAULT_LEARNING_GAIN`]).
pub const DEFAULT_GAIN: f64 = crate::scenario::DEFAULT_LEARNING_GAIN;

/// The step of `c` along each target-space direction when [`closed_loop_gain`]
/// measures `J` (m for positions, m/s for velocities): small against the model's
/// errors, large against the engine's rounding.
pub const PROBE_STEP: f64 = 1e-4;

/// One trial's figures (a row of `NAME_trials.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRow {
    /// The trial, from 1.
    pub trial: usize,
    /// The outcome of the trial.
    pub outcome: Outcome,
    /// Distance from the end-effector at `T` to the target, in m.
    pub position_error: f64,
    /// End-effector speed at `T` (the target is at rest), in m/s.
    pub velocity_error: f64,
    /// Largest via-point position error, in m (0 without via points).
    pub via_position_error: f64,
    /// Largest via-point velocity error, in m/s (0 without via points).
    pub via_velocity_error: f64,
    /// `‖e‖₂` over every target's position and velocity (m and m/s together).
    pub error_norm: f64,
    /// Effort of the executed command, `h Σ |ν(j)|²`, in m²/s³.
    pub effort: f64,
    /// Smallest whole-arm clearance in the trial, in m.
    pub min_clearance: f64,
    /// Samples with the safety filter changing the command (count).
    pub filter_interventions: usize,
    /// Samples in contact with an obstacle (count).
    pub contact_steps: usize,
}

/// What a run of trials gives: one row per trial and the last trial's episode.
#[derive(Clone, Debug)]
pub struct Trials {
    /// One row per trial run.
    pub rows: Vec<TrialRow>,
    /// The last trial's episode.
    pub last: Episode,
}

/// How many trials a run gets and at what gain, where a command (`run --trials`,
/// `sweep`, `fuzz`) overrides the scenario's `[learning]` table; `None` keeps the
/// scenario's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialSettings {
    /// Trials per run (count, ≥ 1; `None`: the scenario's `trials`).
    pub trials: Option<usize>,
    /// The learning gain `β` (dimensionless; `None`: the scenario's `gain`).
    pub gain: Option<f64>,
}

impl TrialSettings {
    /// Runs `scenario`: with more than one trial its trials ([`run_trials`]), the last
    /// trial's episode standing for the run, and their rows; else one episode
    /// ([`crate::run::run`], the same bytes as without learning) and no rows.
    pub fn run(
        &self,
        scenario: &Scenario,
    ) -> Result<(Episode, Option<Vec<TrialRow>>), EpisodeError> {
        let k = self.trials.unwrap_or(scenario.learning.trials);
        if k <= 1 {
            return super::sample_loop::run(scenario).map(|e| (e, None));
        }
        let t = run_trials(scenario, k, self.gain.unwrap_or(scenario.learning.gain))?;
        Ok((t.last, Some(t.rows)))
    }
}

/// How the runs of a campaign (`trajred fuzz`) learn, and the model error and sensor
/// noise they learn against; the default (none) changes nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialCampaign {
    /// The trials per run and their gain.
    pub learning: TrialSettings,
    /// Model error as a fraction (0.2: ±20 %; 0: the scenario's scales), run `i`
    /// getting the combination [`model_error`]`(fraction, i)`.
    pub model_error: f64,
    /// Sensor noise on `q`, standard deviation in rad (`None`: the scenario's).
    pub q_noise: Option<f64>,
}

impl TrialCampaign {
    /// Runs `scenario` as run `index` of the campaign: with its model error and noise,
    /// then [`TrialSettings::run`].
    pub fn run(
        &self,
        scenario: &Scenario,
        index: usize,
    ) -> Result<(Episode, Option<Vec<TrialRow>>), EpisodeError> {
        let mut s = scenario.clone();
        if self.model_error != 0.0 {
            (s.mass_scale, s.inertia_scale) = model_error(self.model_error, index);
        }
        if let Some(q) = self.q_noise {
            s.stress.q_noise = q;
        }
        self.learning.run(&s)
    }
}

/// The controller's mass and inertia scales of run `index` of a campaign with model
/// error `fraction` (e.g. 0.2 for ±20 %): the four sign combinations in turn,
/// `(1 − f, 1 − f), (1 − f, 1 + f), (1 + f, 1 − f), (1 + f, 1 + f)` for `index mod 4`
/// = 0, 1, 2, 3.
pub fn model_error(fraction: f64, index: usize) -> (f64, f64) {
    let sign = |low: bool| if low { -fraction } else { fraction };
    (1.0 + sign(index % 4 < 2), 1.0 + sign(index % 2 == 0))
}

/// The scenario of trial `k` (0-based): the sensor noise and torque disturbance drawn
/// afresh (seed `seed + k`), everything else the same.
fn trial_scenario(scenario: &Scenario, k: usize) -> Scenario {
    let mut s = scenario.clone();
    s.stress.seed = s.stress.seed.wrapping_add(k as u64);
    s
}

/// The errors `e = z_ref − z(w)` at the episode's targets, stacked as `z_ref` (eq. 17),
/// from the true state of its rows; `None` for a blocked run.
pub fn target_errors(episode: &Episode) -> Option<Vec<f64>> {
    if episode.blocked.is_some() {
        return None;
    }
    let task = episode.scenario.task_to(&episode.goal).ok()?;
    let mut e = task.reference();
    for (k, t) in task.targets().iter().enumerate() {
        let r = episode.rows.get(t.sample)?;
        let measured = [r.x.x, r.x.y, r.v.x, r.v.y];
        for (e, m) in e[4 * k..4 * k + 4].iter_mut().zip(measured) {
            *e -= m;
        }
    }
    Some(e)
}

/// The figures of trial `trial` (from 1) from its episode and target errors.
fn trial_row(trial: usize, e: &Episode, errors: Option<&[f64]>) -> TrialRow {
    let n = e.scenario.samples.min(e.rows.len() - 1);
    let at_t = &e.rows[n];
    let vias = |f: fn(&super::outcome::ViaResult) -> f64| e.vias.iter().map(f).fold(0.0, f64::max);
    TrialRow {
        trial,
        outcome: e.outcome,
        position_error: (at_t.x - e.goal).norm(),
        velocity_error: at_t.v.norm(),
        via_position_error: vias(|v| v.position_error),
        via_velocity_error: vias(|v| v.velocity_error),
        error_norm: errors.map_or(f64::NAN, |e| e.iter().map(|x| x * x).sum::<f64>().sqrt()),
        effort: e.scenario.dt * e.rows.iter().map(|r| r.a_cmd.norm_squared()).sum::<f64>(),
        min_clearance: e.min_clearance,
        filter_interventions: e.filter_interventions,
        contact_steps: e.contact_steps,
    }
}

/// Runs `trials` trials of `scenario` (at least one) with the learning gain `gain`
/// (`β`, dimensionless), see the module doc. A blocked run ends after its first trial.
///
/// **Step-size safeguard.** A trial whose error `‖e‖₂` exceeds the best trial's so far
/// adds no correction of its own: the gain halves and the next trial runs from the best
/// trial's correction, `c ← c_best + (β/2) e_best`, with the plan the best trial ran
/// (served or learned afresh, `served_clear`). Where the linear map
/// `e ↦ (I − βJ) e` holds this never acts before the noise floor; it keeps a trial that
/// went wrong (a plan learned afresh that the arm tracks worse) from compounding.
pub fn run_trials(scenario: &Scenario, trials: usize, gain: f64) -> Result<Trials, EpisodeError> {
    trials_at(scenario, trials, gain, true)
}

/// [`run_trials`] at the fixed gain `gain`, without the step-size safeguard: the raw
/// trial-to-trial map whose convergence `sweep --gains` measures against the theory.
pub fn run_trials_fixed(
    scenario: &Scenario,
    trials: usize,
    gain: f64,
) -> Result<Trials, EpisodeError> {
    trials_at(scenario, trials, gain, false)
}

/// The trial with the smallest error so far: its error norm, the correction it ran
/// with, its target errors, its episode and whether its correction was served.
struct Best {
    norm: f64,
    correction: Option<Vec<f64>>,
    errors: Vec<f64>,
    episode: Episode,
    served: bool,
}

/// [`run_trials`], with the step-size safeguard when `safeguard`.
fn trials_at(
    scenario: &Scenario,
    trials: usize,
    mut gain: f64,
    safeguard: bool,
) -> Result<Trials, EpisodeError> {
    let mut rows = Vec::with_capacity(trials);
    let mut correction: Option<Vec<f64>> = None;
    let mut held: Option<Point2<f64>> = None;
    // Every trial learns the same plan from the same start (the correction is served on
    // top of it): learn it once.
    let planned = prepare_stretched(scenario)?;
    let (mut previous, mut best) = (None::<Episode>, None::<Best>);
    let mut forced = None;
    loop {
        let s = trial_scenario(scenario, rows.len());
        let served = match (forced.take(), &correction, &previous) {
            (Some(served), ..) => served,
            (None, Some(c), Some(p)) => served_clear(scenario, &planned, c, p),
            _ => true,
        };
        let mut e = if served {
            run_planned(&s, planned.clone(), correction.as_deref(), held, None)?
        } else {
            let relearned = relearned(scenario, &planned, correction.as_deref())?;
            run_planned(&s, relearned, None, held, None)?
        };
        e.scenario = scenario.clone();
        let errors = target_errors(&e);
        rows.push(trial_row(rows.len() + 1, &e, errors.as_deref()));
        if rows.len() >= trials || errors.is_none() {
            return Ok(Trials { rows, last: e });
        }
        let Some(mut err) = errors.filter(|_| e.outcome != Outcome::Stopped) else {
            previous = Some(e);
            continue;
        };
        let norm = err.iter().map(|x| x * x).sum::<f64>().sqrt();
        match best.as_ref().filter(|b| safeguard && norm > b.norm) {
            Some(b) => {
                gain *= 0.5;
                correction.clone_from(&b.correction);
                err.clone_from(&b.errors);
                previous = Some(b.episode.clone());
                forced = Some(b.served);
            }
            None => {
                held = hold_point(&e, held, gain);
                let (correction, errors) = (correction.clone(), err.clone());
                best = Some(Best {
                    norm,
                    correction,
                    errors,
                    episode: e.clone(),
                    served,
                });
                previous = Some(e);
            }
        }
        let c = correction.get_or_insert_with(|| vec![0.0; err.len()]);
        for (c, e) in c.iter_mut().zip(&err) {
            *c += gain * e;
        }
    }
}

/// Whether the plan `planned` with the correction `c` served on top
/// ([`crate::plan::planner::Planner::correct_range`]) keeps the arm clear: the path
/// the arm is predicted to take, the served plan plus the tracking offset the previous
/// trial `previous` measured (true minus served position at each sample, which the
/// model error makes repeatable), clears every obstacle by half the margin (as a plan
/// must before motion, [`enough_clearance`]). When it does not, the trial re-learns the
/// plan with the correction inside it ([`relearned`]), so that the clearance learned is
/// the corrected plan's.
fn served_clear(scenario: &Scenario, planned: &Planned, c: &[f64], previous: &Episode) -> bool {
    let mut p = planned.0.controller.planner().clone();
    if !p.correct_range(c) {
        return true;
    }
    let rows = &previous.rows;
    let predicted = path_clearance(&p, |j| {
        let x = p.state(j).0;
        rows.get(j).map_or(x, |r| x + (r.x - r.x_plan))
    });
    predicted >= enough_clearance(scenario, &p)
}

/// The plan of `planned` learned afresh with the correction `c` inside it
/// ([`prepare_corrected`], on the stretched scenario when `planned` stretched it).
fn relearned(
    scenario: &Scenario,
    planned: &Planned,
    c: Option<&[f64]>,
) -> Result<Planned, EpisodeError> {
    let s = planned.1.as_ref().unwrap_or(scenario);
    Ok((prepare_corrected(s, c)?, planned.1.clone(), planned.2))
}

/// The point the next trial's hold after `T` holds the arm at (m), learned as the
/// targets are: `h_{k+1} = h_k + β (goal − x_end)`, with `x_end` the arm's position at
/// the end of trial `k`'s hold and `h_1` the goal. The correction of the targets moves
/// the plan's end (position and velocity) by `c`; a hold that kept tracking it would
/// settle `c` plus the model's static error away from the goal (the dynamic error at
/// `T` that `c` cancels is not the static one at rest). `None` (the plan's end, as
/// without learning) for a scene without a hold or a trial whose hold gave new motions.
fn hold_point(e: &Episode, held: Option<Point2<f64>>, gain: f64) -> Option<Point2<f64>> {
    let end = e.rows.last()?;
    if e.scenario.hold_samples == 0 || e.replans > 0 {
        return None;
    }
    Some(held.unwrap_or(e.goal) + gain * (e.goal - end.x))
}

/// The closed loop's target-space gain `J = ΦG_true (ΦG_model)†` (`pL × pL`), measured
/// from `pL + 1` runs: the column `i` is `(e(0) − e(δ uᵢ)) / δ` with `δ` =
/// [`PROBE_STEP`]. Every run draws the same noise, so it cancels in the differences.
/// `None` for a blocked run.
pub fn closed_loop_gain(scenario: &Scenario) -> Result<Option<DMatrix<f64>>, EpisodeError> {
    let planned = prepare_stretched(scenario)?;
    let base = run_planned(scenario, planned.clone(), None, None, None)?;
    let Some(e0) = target_errors(&base) else {
        return Ok(None);
    };
    let n = e0.len();
    let mut j = DMatrix::zeros(n, n);
    let mut c = vec![0.0; n];
    for i in 0..n {
        c.iter_mut().for_each(|x| *x = 0.0);
        c[i] = PROBE_STEP;
        let run = run_planned(scenario, planned.clone(), Some(&c), None, None)?;
        let Some(e) = target_errors(&run) else {
            return Ok(None);
        };
        for r in 0..n {
            j[(r, i)] = (e0[r] - e[r]) / PROBE_STEP;
        }
    }
    Ok(Some(j))
}

/// The spectral radius `ρ(I − β J)` of the trial-to-trial error map (see the module
/// doc): below 1 the trials converge, and `ρ` is the error's asymptotic ratio per trial.
pub fn spectral_radius(j: &DMatrix<f64>, gain: f64) -> f64 {
    let n = j.nrows();
    let m = DMatrix::<f64>::identity(n, n) - j * gain;
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}
