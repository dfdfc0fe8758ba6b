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

use super::clearance::{ArmClearance, GeometryError};
use super::obstacle::Obstacle;
use crate::model::arm::Robot;
use crate::model::chain::{Chain, JointVector};
use nalgebra::{Point2, Vector2};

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

/// Clearance queries of one chain against fixed obstacles. Allocates nothing per query.
#[derive(Clone, Debug)]
pub struct ChainClearance {
    chain: Chain,
    queries: ArmClearance,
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
        })
    }

    /// Number of obstacles.
    pub fn obstacle_count(&self) -> usize {
        self.queries.obstacle_count()
    }

    /// Calls `f` for every link–obstacle pair whose signed distance at `q` is at most
    /// `within` (m): obstacles in order, links from the base for each.
    pub fn for_each_pair_within(
        &self,
        q: &JointVector,
        within: f64,
        mut f: impl FnMut(&ChainPair),
    ) {
        let pose = self.chain.pose(q);
        let links = self.chain.links();
        for k in 0..self.obstacle_count() {
            for (i, link) in links.iter().enumerate() {
                let segment = (pose.points[i], pose.points[i + 1]);
                if let Some((distance, link_point, normal)) =
                    self.queries.segment_pair(segment, link.radius, k, within)
                {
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
