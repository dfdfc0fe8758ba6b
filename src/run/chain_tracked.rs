//! Stretched n-link runs the controller can track within the torque limits: the
//! two-link rollout check ([`super::tracked`]) for chains.
//!
//! The n-link plan keeps [`super::CHAIN_LIMIT_MARGIN`] inside every torque limit along
//! its predicted internal motion, but its shape does not depend on the limits (there is
//! no effort objective for n links), so a wider margin means a longer horizon. A
//! stretched run is therefore run once before motion in the engine with the
//! controller's own model as the arm ([`chain_saturates`]), and when a motor saturates
//! there, the horizon grows by 1, 2, 4, … ms (up to [`super::CHAIN_STRETCH_CAP`]`·T`)
//! until the rollout of its plan keeps every motor inside its limit. A run over its own
//! `T` keeps its plan (no horizon is its to change) and its saturated steps are
//! counted.

use super::chain::run_planned;
use super::chain_limits::{chain_feasible, ChainLimitUse, ChainPrepared, CHAIN_STRETCH_CAP};
use super::duration::resolution_samples;
use super::outcome::EpisodeError;
use crate::scenario::{ChainRun, MAX_SAMPLES};

/// True when a motor saturates in the rollout of `prepared` on the controller's own
/// model (the engine's chain is the estimate, the motor limits the scenario's).
pub fn chain_saturates(prepared: &ChainPrepared) -> Result<bool, EpisodeError> {
    let (s, controller, planning) = prepared;
    let mut own = s.clone();
    own.arm.chain = own.estimate();
    (own.mass_scale, own.inertia_scale) = (1.0, 1.0);
    let e = run_planned(
        &own,
        controller.clone(),
        *planning,
        ChainLimitUse::default(),
    )?;
    let n = own.arm.chain.n();
    Ok(e.rows
        .iter()
        .any(|r| (0..n).any(|i| r.tau_applied[i] != r.tau[i])))
}

/// The stretched run `prepared` of `s`, or the first longer horizon (by gaps of 1, 2,
/// 4, … ms) whose rollout saturates no motor (module doc), and the plans built.
pub(super) fn tracked_stretch(
    s: &ChainRun,
    prepared: ChainPrepared,
) -> Result<(ChainPrepared, usize), EpisodeError> {
    let cap = (CHAIN_STRETCH_CAP * s.samples).min(MAX_SAMPLES);
    let from = prepared.0.samples;
    let mut gap = resolution_samples(s.arm.dt);
    let (mut best, mut plans) = (prepared, 0);
    while chain_saturates(&best)? && from + gap <= cap {
        plans += 1;
        if let Some(p) = chain_feasible(s, from + gap)? {
            best = p;
        }
        gap *= 2;
    }
    Ok((best, plans))
}
