//! Section 4: the scenarios run with a wrong estimated model.

use super::DynamicsError;
use crate::run::{self as episode, Outcome};
use crate::scenario::Scenario;

/// Section 4: one scenario run with a wrong estimated model.
#[derive(Clone, Debug, PartialEq)]
pub struct MismatchRow {
    /// The scenario's name.
    pub scenario: String,
    /// The scale of the estimated masses and inertias (1 = exact).
    pub scale: f64,
    /// How the run ended.
    pub outcome: Outcome,
    /// Distance from the final position to the target, in m.
    pub final_error: f64,
    /// Distance from the final position to the goal (the stop point when blocked), in m.
    pub goal_error: f64,
    /// Final end-effector speed, in m/s.
    pub final_speed: f64,
    /// Largest distance between the planned and the actual position, in m.
    pub peak_tracking_error: f64,
    /// Smallest arm–obstacle clearance over the run, in m (∞ without obstacles).
    pub min_clearance: f64,
    /// Number of control samples with an engine contact.
    pub contact_steps: usize,
}

/// Section 4: runs every scenario with every scale of the estimated model.
pub fn mismatch(scenarios: &[Scenario], scales: &[f64]) -> Result<Vec<MismatchRow>, DynamicsError> {
    if !scales.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(DynamicsError::Setting {
            name: "mismatch_scales",
            message: "each must be finite and > 0".into(),
        });
    }
    let mut rows = Vec::with_capacity(scenarios.len() * scales.len());
    for s in scenarios {
        for &scale in scales {
            let mut scenario = s.clone();
            scenario.mass_scale = scale;
            scenario.inertia_scale = scale;
            let e = episode::run(&scenario).map_err(|error| DynamicsError::Episode {
                scenario: s.name.clone(),
                error,
            })?;
            rows.push(MismatchRow {
                scenario: s.name.clone(),
                scale,
                outcome: e.outcome,
                final_error: e.final_error,
                goal_error: e.goal_error,
                final_speed: e.final_speed,
                peak_tracking_error: e.peak_tracking_error,
                min_clearance: e.min_clearance,
                contact_steps: e.contact_steps,
            });
        }
    }
    Ok(rows)
}
