//! Section 4: the scenarios run with a wrong estimated model.

use super::DynamicsError;
use crate::run::{self as episode, Episode, Outcome};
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
    /// For a `missed` run, the quantities that failed against their tolerance
    /// ([`missed_by`]); empty otherwise.
    pub missed_by: String,
}

/// What a run that ended `missed` failed, against the scenario's tolerances: the final
/// error (`error 1.234 mm > 1 mm`), the final speed (`speed 10.006 mm/s > 10 mm/s`) and
/// the via points not met (`via 0 missed`), joined by `, `; empty for other outcomes.
pub fn missed_by(e: &Episode) -> String {
    if e.outcome != Outcome::Missed {
        return String::new();
    }
    let s = &e.scenario;
    let mut failed = Vec::new();
    if e.final_error > s.position_tolerance {
        failed.push(format!(
            "error {:.3} mm > {} mm",
            e.final_error * 1e3,
            s.position_tolerance * 1e3
        ));
    }
    if e.final_speed > s.speed_tolerance {
        failed.push(format!(
            "speed {:.3} mm/s > {} mm/s",
            e.final_speed * 1e3,
            s.speed_tolerance * 1e3
        ));
    }
    failed.extend(
        e.vias
            .iter()
            .enumerate()
            .filter(|(_, v)| !v.met)
            .map(|(k, _)| format!("via {k} missed")),
    );
    failed.join(", ")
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
                missed_by: missed_by(&e),
            });
        }
    }
    Ok(rows)
}
