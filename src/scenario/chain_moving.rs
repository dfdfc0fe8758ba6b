//! Moving obstacles in an n-link file (issue 19): the two-link motion keys of
//! `[[obstacles]]` (`motion`, `velocity_mps`, `amplitude_m`, `period_s`, `phase_rad`,
//! `[[obstacles.waypoints]]`, `appear_s`, `vanish_s`, [`super::motion`]) and
//! `[controller] obstacle_prediction` are read as for two links. What differs:
//!
//! - the n-link plan is made once, before motion, against the obstacles' known paths
//!   (there is no learning during the motion), so `[controller] online = "replan"` is
//!   refused in one line (exit status 2);
//! - an obstacle present at `t = 0` must leave the start arm clear there (every link,
//!   where its path puts it at `t = 0`), as for two links.

use super::chain::ChainScenario;
use super::raw::RawScenario;
use super::validate::Cx;
use super::ScenarioError;
use crate::geometry::chain::ChainClearance;
use crate::geometry::motion::{ObstacleMotion, Prediction};
use crate::geometry::obstacle::Obstacle;

impl Cx<'_> {
    /// The prediction of an n-link file's moving obstacles, after the checks of the
    /// module doc. A static scene is left as it was read.
    pub(super) fn chain_motions(
        &self,
        raw: &RawScenario,
        arm: &ChainScenario,
        obstacles: &[Obstacle],
        motions: &[ObstacleMotion],
    ) -> Result<Prediction, ScenarioError> {
        if raw.controller.online.as_deref() == Some("replan") {
            return Err(self.err(
                "controller.online",
                "\"replan\" needs n = 2: an n-link plan is made once, before motion, \
                 against the obstacles' known paths",
            ));
        }
        let prediction = self.prediction(&raw.controller)?;
        if !motions.iter().any(ObstacleMotion::is_dynamic) {
            return Ok(prediction);
        }
        let clearance = ChainClearance::new(&arm.chain, obstacles)
            .map_err(|e| {
                self.err(
                    &format!("obstacles[{}]", e.obstacle),
                    "has no exact geometry",
                )
            })?
            .with_motions(motions);
        let mut worst: Option<(usize, usize, f64)> = None;
        clearance.for_each_pair_within_at(&arm.start_q, 0.0, 0.0, |p| {
            if worst.is_none_or(|w| p.distance < w.2) {
                worst = Some((p.obstacle, p.link, p.distance));
            }
        });
        match worst {
            Some((k, link, d)) if d <= 0.0 => Err(self.err(
                &format!("obstacles[{k}]"),
                format!(
                    "overlaps the arm at its start pose at t = 0 (link {}, by {:.1} mm); \
                     obstacles must leave the start arm clear",
                    link + 1,
                    -1e3 * d
                ),
            )),
            _ => Ok(prediction),
        }
    }
}
