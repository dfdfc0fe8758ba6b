//! Moving obstacles in an n-link run (issue 19): the scene's clearance queries with
//! every obstacle on its known path ([`scene_clearance`]; the plan, its prediction, the
//! controller's clearance task and the rows' clearance all use it), and once per
//! sample ([`ChainMotion::at`]) the obstacles put where they are then in the engine (for
//! its contacts), in the safety filter (with their measured velocity, the predicted
//! acceleration and the margin for the rest, as the two-link filter takes them) and in
//! the rows' clearance. A static scene builds none of it and runs as before, bit for
//! bit.

use crate::control::safety::{ChainSafetyFilter, ObstacleKinematics};
use crate::geometry::chain::ChainClearance;
use crate::geometry::clearance::GeometryError;
use crate::geometry::motion::{ObstacleMotion, Prediction};
use crate::model::chain::Chain;
use crate::scenario::ChainRun;
use crate::sim::engine::{ChainEngine, ObstaclePoses};

/// The clearance queries of `chain` against the obstacles of `s`, each on its path.
pub(super) fn scene_clearance(
    chain: &Chain,
    s: &ChainRun,
) -> Result<ChainClearance, GeometryError> {
    Ok(ChainClearance::new(chain, &s.obstacles)?.with_motions(&s.motions))
}

/// True when an obstacle of `s` moves, appears or vanishes.
pub fn is_moving(s: &ChainRun) -> bool {
    s.motions.iter().any(ObstacleMotion::is_dynamic)
}

/// `filter` sized for the moving obstacles of `s` (unchanged in a static scene).
pub(super) fn sized_for_motion(filter: ChainSafetyFilter, s: &ChainRun) -> ChainSafetyFilter {
    if is_moving(s) {
        filter.with_moving_obstacles()
    } else {
        filter
    }
}

/// What the filter assumes of obstacle `k` of `s` at `t` (s): its measured (true)
/// velocity, the acceleration the prediction gives (the true one when `known`, else
/// 0) and the bound on what it leaves out (the motion's peak acceleration, 0 when
/// `known`), as the two-link controller gives its filter (B6)–(B8).
pub fn kinematics(s: &ChainRun, k: usize, t: f64) -> ObstacleKinematics {
    let m = &s.motions[k];
    if !m.present(t) {
        return ObstacleKinematics::default();
    }
    let mode = s.obstacle_prediction;
    ObstacleKinematics {
        velocity: m.motion.velocity(t),
        acceleration: m.predicted_acceleration(mode, t),
        unpredicted: match mode {
            Prediction::Known => 0.0,
            _ => m.motion.peak_acceleration(),
        },
    }
}

/// Gains `(k, d)` (1/s², 1/s) of the hold of a blocked run among moving obstacles:
/// gravity compensation with damping only (`k = 0`, `d` = 40 1/s, the static hold's
/// damping), so the arm stays where the safety filter pushes it instead of being pulled
/// back into the balls it evades. With the static hold's spring (400 1/s²) toward the
/// start pose, the spring held a link against one ball until a second one closed the gap
/// from the other side (`trajred fuzz --links 3 --moving --seed 1`, scene 132: −1.3 mm).
/// Like the two-link blocked run among moving obstacles, it evades rather than holds.
/// The price: with an inexact model, `ĝ`'s error makes the arm drift at `ΔΓ/(M̂ d)`.
const MOVING_HOLD_GAINS: (f64, f64) = (0.0, 40.0);

/// The gains of a blocked run's hold in `s`: `still` (the static hold's) unless an
/// obstacle moves, appears or vanishes ([`MOVING_HOLD_GAINS`]).
pub(super) fn hold_gains(s: &ChainRun, still: (f64, f64)) -> (f64, f64) {
    if is_moving(s) {
        MOVING_HOLD_GAINS
    } else {
        still
    }
}

/// The per-sample placing of a moving scene's obstacles.
#[derive(Clone, Debug)]
pub(super) struct ChainMotion {
    poses: ObstaclePoses,
}

impl ChainMotion {
    /// The placing for `s` in `engine` (built with its obstacles at their reference
    /// poses); `None` in a static scene.
    pub(super) fn new(s: &ChainRun, engine: &ChainEngine) -> Option<Self> {
        is_moving(s).then(|| Self {
            poses: engine.obstacle_poses(),
        })
    }

    /// Puts every obstacle where its path has it at `t` (s): in the engine, in the
    /// filter and in the rows' clearance `geometry`. Allocates nothing.
    pub(super) fn at(
        &self,
        s: &ChainRun,
        t: f64,
        (engine, filter, geometry): (&mut ChainEngine, &mut ChainSafetyFilter, &ChainClearance),
    ) {
        geometry.set_time(t);
        for k in 0..s.obstacles.len() {
            let offset = geometry.offset_at(k, t);
            engine.place_obstacle(&self.poses, k, offset);
            filter.set_obstacle(k, offset, kinematics(s, k, t));
        }
    }
}
