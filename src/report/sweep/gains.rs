//! `trajred sweep --gains β₁,β₂,…`: the learning gain swept on one scene, each gain
//! learning across `K` trials from the same start ([`crate::run::trials`]).
//!
//! For each gain the trials' errors are kept, and beside them the theory's prediction:
//! the closed loop's target-space gain `J = ΦG_true (ΦG_model)†` is measured once
//! ([`closed_loop_gain`], `pL + 1` runs) and each gain's spectral radius
//! `ρ(I − βJ)` ([`spectral_radius`]) is the error's predicted ratio per trial; the
//! trials converge iff `ρ < 1`, i.e. `β` below the boundary
//! `β_max = min_i 2 Re λ_i / |λ_i|²` over the eigenvalues `λ_i` of `J` ([`boundary`]).
//! The gains run in parallel on rayon's current pool, each independent of the others,
//! and are kept in the order given, so the outputs are the same bytes on any thread
//! count.

use super::{setting_error, Setting, SettingError};
use crate::run::trials::{closed_loop_gain, run_trials_fixed, spectral_radius, TrialRow};
use crate::run::EpisodeError;
use crate::scenario::{Scenario, MAX_TRIALS};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Trials per gain unless `--trials` says otherwise (count).
pub const DEFAULT_TRIALS: usize = 5;

/// The largest gain a gain sweep takes (dimensionless): twice the model-exact step's
/// boundary, so the map shows where the trials diverge as well.
pub const MAX_GAIN: f64 = 4.0;

/// Most gains one sweep takes.
pub const MAX_GAINS: usize = 100;

/// Checks the gains (1 to [`MAX_GAINS`], each finite in (0, [`MAX_GAIN`]]) and the
/// trials (2 to [`MAX_TRIALS`]: one trial learns nothing).
pub fn check(gains: &[f64], trials: usize) -> Result<(), SettingError> {
    if gains.is_empty() || gains.len() > MAX_GAINS {
        return setting_error(Setting::Gains, format!("give from 1 to {MAX_GAINS} gains"));
    }
    if let Some(b) = gains
        .iter()
        .find(|b| !(b.is_finite() && **b > 0.0 && **b <= MAX_GAIN))
    {
        return setting_error(
            Setting::Gains,
            format!("{b} must be a finite number > 0 and ≤ {MAX_GAIN}"),
        );
    }
    if !(2..=MAX_TRIALS).contains(&trials) {
        return setting_error(
            Setting::Trials,
            format!("{trials} must be from 2 to {MAX_TRIALS} for a gain sweep (one trial learns nothing)"),
        );
    }
    Ok(())
}

/// One gain's trials.
#[derive(Clone, Debug, PartialEq)]
pub struct GainRun {
    /// The learning gain `β` (dimensionless).
    pub gain: f64,
    /// One row per trial.
    pub rows: Vec<TrialRow>,
    /// The predicted ratio per trial, `ρ(I − βJ)` (NaN when `J` could not be measured:
    /// a blocked scene).
    pub predicted: f64,
}

impl GainRun {
    /// The measured error ratio of the first two trials, `‖e₂‖ / ‖e₁‖` (NaN with one
    /// trial): the ratio before the noise floor and the second-order terms.
    pub fn measured(&self) -> f64 {
        match self.rows.as_slice() {
            [a, b, ..] => b.error_norm / a.error_norm,
            _ => f64::NAN,
        }
    }
}

/// A gain sweep: the closed-loop gain `J`, the boundary on `β` and each gain's trials.
#[derive(Clone, Debug)]
pub struct GainMap {
    /// The scene's name.
    pub name: String,
    /// The measured `J` (`None`: a blocked scene).
    pub j: Option<DMatrix<f64>>,
    /// The gains' runs, in the order given.
    pub runs: Vec<GainRun>,
}

impl GainMap {
    /// [`boundary`] of the measured `J` (NaN without one).
    pub fn boundary(&self) -> f64 {
        self.j.as_ref().map_or(f64::NAN, boundary)
    }
}

/// The largest gain for which the trials converge, `min_i 2 Re λ_i / |λ_i|²` over the
/// eigenvalues `λ_i` of `j` (∞ when none has a positive real part: no gain converges
/// then, and the minimum is over nothing that bounds it).
pub fn boundary(j: &DMatrix<f64>) -> f64 {
    j.complex_eigenvalues()
        .iter()
        .map(|l| 2.0 * l.re / l.norm_sqr())
        .fold(f64::INFINITY, f64::min)
}

/// Runs `trials` trials of `scenario` at each gain of `gains`, and measures `J` once.
pub fn run(scenario: &Scenario, gains: &[f64], trials: usize) -> Result<GainMap, EpisodeError> {
    let j = closed_loop_gain(scenario)?;
    let runs = gains
        .par_iter()
        .map(|&gain| {
            let t = run_trials_fixed(scenario, trials, gain)?;
            Ok(GainRun {
                gain,
                rows: t.rows,
                predicted: j.as_ref().map_or(f64::NAN, |j| spectral_radius(j, gain)),
            })
        })
        .collect::<Result<Vec<_>, EpisodeError>>()?;
    Ok(GainMap {
        name: scenario.name.clone(),
        j,
        runs,
    })
}
