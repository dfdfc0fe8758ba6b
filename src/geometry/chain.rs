//! Whole-arm clearance of an n-link chain (`model::chain`): the exact signed distance of
//! every link capsule to every obstacle (the two-link [`ArmClearance`]'s parry queries,
//! on the chain's link segments), each pair's distance gradient in joint space (what
//! the `clearance` joint task pushes along, the paper's joint obstacle avoidance,
//! Sec. II), and the whole-arm clearance cost with its gradient:
//!
//! ```text
//! C(q)  = Σ_{links i, obstacles k} ½ (d_a − d_ik(q))₊²                 (m²)
//! ∂d/∂q = −J_p(q)ᵀ n      (J_p the Jacobian of the link's witness point, n the unit
//!                          normal from the link towards the obstacle)
//! ∇C    = Σ (d_a − d_ik)₊ J_pᵀ n                                       (m²/rad)
//! ```
//!
//! **Moving obstacles** ([`ChainClearance::with_motions`]): each obstacle is then
//! queried where its known path puts it at a time, `c(t) = c₀ + offset(t)`, and only
//! while it exists (`appear ≤ t ≤ vanish`). By translation invariance the query moves
//! the link segment by `−offset(t)` instead of the obstacle and the witness point back
//! by `+offset(t)`, so a query allocates nothing and changes nothing shared. The time is
//! an argument of the `_at` queries (the planner's sample `j` at `j·h`); the queries
//! without one (those of the joint task, which the controller and its prediction call)
//! see the obstacles at the time last set by [`ChainClearance::set_time`] (a `Cell`:
//! the prediction holds the clearance by shared reference). Without motions every
//! query is the static one, bit for bit.

use super::clearance::{ArmClearance, GeometryError};
use super::motion::ObstacleMotion;
use super::obstacle::Obstacle;
use crate::model::arm::Robot;
use crate::model::chain::{Chain, JointVector};
use nalgebra::{Point2, Vector2};
use std::cell::Cell;

/// Distance range asked when the exact value is wanted whatever it is, in m.
const FAR: f64 = 1.0e3;

/// One link–obstacle pair of a chain at a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainPair {
    /// The link, from 0 at the base.
    pub link: usize,
    /// The obstacle's index.
    pub obstacle: usize,
    /// Signed distance, in m (negative when overlapping).
    pub distance: f64,
    /// Witness point on the link's surface, in m.
    pub link_point: Point2<f64>,
    /// Unit normal from the link towards the obstacle.
    pub normal: Vector2<f64>,
}

/// Clearance queries of one chain against fixed obstacles, or obstacles on known
/// paths (module doc). Allocates nothing per query.
#[derive(Clone, Debug)]
pub struct ChainClearance {
    chain: Chain,
    queries: ArmClearance,
    /// Per obstacle, its motion; empty when every obstacle stands still.
    motions: Vec<ObstacleMotion>,
    /// The time the queries without a time argument see the obstacles at, in s.
    time: Cell<f64>,
}

impl ChainClearance {
    /// The queries of `chain` against `obstacles`. Errors: an obstacle without exact
    /// clearance geometry.
    pub fn new(chain: &Chain, obstacles: &[Obstacle]) -> Result<Self, GeometryError> {
        // The two-link queries serve any segment; their own arm is the chain's first
        // two links and is never asked.
        let l = chain.links();
        let robot = Robot {
            base: chain.base,
            links: [l[0], l[1]],
        };
        Ok(ChainClearance {
            chain: *chain,
            queries: ArmClearance::new(&robot, obstacles)?,
            motions: Vec::new(),
            time: Cell::new(0.0),
        })
    }

    /// The same queries with obstacle `k` on the path `motions[k]` (missing entries:
    /// still), module doc. Without a dynamic motion
    /// ([`ObstacleMotion::is_dynamic`]) nothing changes.
    pub fn with_motions(mut self, motions: &[ObstacleMotion]) -> Self {
        if motions.iter().any(ObstacleMotion::is_dynamic) {
            self.motions = (0..self.obstacle_count())
                .map(|k| motions.get(k).cloned().unwrap_or_default())
                .collect();
        }
        self
    }

    /// True when some obstacle moves, appears or vanishes.
    pub fn is_moving(&self) -> bool {
        !self.motions.is_empty()
    }

    /// Sets the time (s) the queries without a time argument see the obstacles at.
    pub fn set_time(&self, t: f64) {
        self.time.set(t);
    }

    /// Obstacle `k`'s displacement from its reference centre at `t` (s), m; `None`
    /// when it does not exist then.
    pub fn offset_at(&self, k: usize, t: f64) -> Option<Vector2<f64>> {
        match self.motions.get(k) {
            None => Some(Vector2::zeros()),
            Some(m) if m.present(t) => Some(m.motion.offset(t)),
            Some(_) => None,
        }
    }

    /// Number of obstacles.
    pub fn obstacle_count(&self) -> usize {
        self.queries.obstacle_count()
    }

    /// Calls `f` for every link–obstacle pair whose signed distance at `q` is at most
    /// `within` (m): obstacles in order, links from the base for each.
    /// Obstacles where they are at the time last set ([`ChainClearance::set_time`]).
    pub fn for_each_pair_within(&self, q: &JointVector, within: f64, f: impl FnMut(&ChainPair)) {
        self.for_each_pair_within_at(q, self.time.get(), within, f);
    }

    /// [`ChainClearance::for_each_pair_within`] with every obstacle where its path puts
    /// it at `t` (s); one that does not exist then has no pairs.
    pub fn for_each_pair_within_at(
        &self,
        q: &JointVector,
        t: f64,
        within: f64,
        f: impl FnMut(&ChainPair),
    ) {
        self.for_each_pair_within_moved(q, within, |k| self.offset_at(k, t), f);
    }

    /// [`ChainClearance::for_each_pair_within`] with obstacle `k` displaced by
    /// `offset(k)` (m) from its reference centre, absent where it is `None`.
    pub fn for_each_pair_within_moved(
        &self,
        q: &JointVector,
        within: f64,
        offset: impl Fn(usize) -> Option<Vector2<f64>>,
        mut f: impl FnMut(&ChainPair),
    ) {
        let pose = self.chain.pose(q);
        let links = self.chain.links();
        for k in 0..self.obstacle_count() {
            let Some(shift) = offset(k) else { continue };
            let still = shift == Vector2::zeros();
            for (i, link) in links.iter().enumerate() {
                let mut segment = (pose.points[i], pose.points[i + 1]);
                if !still {
                    segment = (segment.0 - shift, segment.1 - shift);
                }
                if let Some((distance, mut link_point, normal)) =
                    self.queries.segment_pair(segment, link.radius, k, within)
                {
                    if !still {
                        link_point += shift;
                    }
                    f(&ChainPair {
                        link: i,
                        obstacle: k,
                        distance,
                        link_point,
                        normal,
                    });
                }
            }
        }
    }

    /// The exact minimum signed distance of the whole chain at `q` to any obstacle, in
    /// m; `+∞` without obstacles.
    pub fn min_distance(&self, q: &JointVector) -> f64 {
        let mut best = f64::INFINITY;
        self.for_each_pair_within(q, FAR, |p| best = best.min(p.distance));
        best
    }

    /// [`ChainClearance::min_distance`] with the obstacles where they are at `t` (s).
    pub fn min_distance_at(&self, q: &JointVector, t: f64) -> f64 {
        let mut best = f64::INFINITY;
        self.for_each_pair_within_at(q, t, FAR, |p| best = best.min(p.distance));
        best
    }

    /// `∂d/∂q = −J_pᵀ n` of a pair's signed distance at `q`, in m/rad.
    pub fn gradient(&self, pair: &ChainPair, q: &JointVector) -> JointVector {
        let jp = self.chain.point_jacobian(pair.link, &pair.link_point, q);
        -(jp.transpose() * pair.normal)
    }

    /// The whole-arm clearance cost `C = Σ ½ (d_a − d)₊²` (m²) at `q` for the
    /// activation distance `activation` (m, `d_a`), and its gradient `∇C` (m²/rad).
    pub fn cost_gradient(&self, q: &JointVector, activation: f64) -> (f64, JointVector) {
        let (mut cost, mut grad) = (0.0, JointVector::zeros());
        self.for_each_pair_within(q, activation, |p| {
            let gap = activation - p.distance;
            if gap > 0.0 {
                cost += 0.5 * gap * gap;
                grad -= gap * self.gradient(p, q);
            }
        });
        (cost, grad)
    }
}
