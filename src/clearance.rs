//! Exact clearance between the arm and the obstacles, and its gradient.
//!
//! The arm is two capsules: link `i` is the segment from its joint to the next joint
//! (or the tip) swept by a disc of radius `r_i`, so the end-effector tip is covered by
//! link 2's capsule. The clearance of a link–obstacle pair is parry's signed distance
//! (`query::contact`: positive when apart, minus the penetration depth when they
//! overlap), with witness point `p` on the link and unit normal `n` pointing from the
//! link to the obstacle. Moving the link point by `δ` changes the distance by `−n·δ`, so
//! (by the envelope theorem at the closest points)
//!
//! ```text
//! ∂d/∂q = −nᵀ J_p(q),
//! ```
//!
//! with `J_p` the Jacobian of the link point (see [`crate::arm::Robot::point_jacobian`]).
//! A cheap bounding-disc test skips the exact query for pairs that are certainly
//! farther apart than the distance asked for.
//!
//! The query runs on the *cores* of the shapes: each link's axis segment, and each
//! obstacle with a capsule reduced to its axis segment; the radii are subtracted
//! afterwards. Between polytopes (segments, rectangles, polygons) and points, parry's
//! GJK ends on an exact simplex, so distances and witness points are exact to round-off
//! instead of to GJK's tolerance on rounded shapes.

use crate::arm::Robot;
use crate::obstacle::{to_parry, Obstacle};
use nalgebra::{Point2, Vector2};
use parry2d::math::{Pose, Vector};
use parry2d::query;
use parry2d::shape::{Segment, SharedShape};

/// Signed distance between one arm link and one obstacle, with its witness data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairClearance {
    /// The link, 0 (from the base) or 1 (to the tip).
    pub link: usize,
    /// Index of the obstacle in the scenario's list.
    pub obstacle: usize,
    /// Signed distance, in m: negative when overlapping.
    pub distance: f64,
    /// Witness point on the link's surface, in m.
    pub link_point: Point2<f64>,
    /// Unit normal from the link towards the obstacle.
    pub normal: Vector2<f64>,
}

/// Why the arm–obstacle geometry cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryError {
    /// Index of the offending obstacle.
    pub obstacle: usize,
}

impl std::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "obstacle {} is not a strictly convex, counter-clockwise polygon",
            self.obstacle
        )
    }
}

impl std::error::Error for GeometryError {}

#[derive(Clone)]
struct ObstacleShape {
    pose: Pose,
    /// The obstacle less `inflate`: a capsule's axis segment, otherwise the shape itself.
    shape: SharedShape,
    /// Radius added back to the core's distance, in m.
    inflate: f64,
    center: Point2<f64>,
    bounding_radius: f64,
}

/// Arm–obstacle distance queries for one arm and a fixed set of obstacles.
#[derive(Clone)]
pub struct ArmClearance {
    robot: Robot,
    links: [Segment; 2],
    obstacles: Vec<ObstacleShape>,
}

impl std::fmt::Debug for ArmClearance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmClearance")
            .field("robot", &self.robot)
            .field("obstacles", &self.obstacles.len())
            .finish()
    }
}

/// Distance range asked of parry when the exact value is wanted whatever it is, in m.
const FAR: f64 = 1.0e3;

impl ArmClearance {
    /// Builds the link capsules of `robot` and the parry shapes of `obstacles`.
    pub fn new(robot: &Robot, obstacles: &[Obstacle]) -> Result<Self, GeometryError> {
        let links =
            [0, 1].map(|i| Segment::new(Vector::ZERO, Vector::new(robot.links[i].length, 0.0)));
        let obstacles = obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let (pose, shape, inflate) = match o {
                    Obstacle::Capsule { a, b, radius } => (
                        Pose::IDENTITY,
                        SharedShape::segment(to_parry(a), to_parry(b)),
                        *radius,
                    ),
                    _ => {
                        let (pose, shape) = o.parry_shape().ok_or(GeometryError { obstacle: k })?;
                        (pose, shape, 0.0)
                    }
                };
                Ok(ObstacleShape {
                    pose,
                    shape,
                    inflate,
                    center: o.center(),
                    bounding_radius: o.bounding_radius(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            robot: *robot,
            links,
            obstacles,
        })
    }

    /// The arm whose links are measured.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The number of obstacles.
    pub fn obstacle_count(&self) -> usize {
        self.obstacles.len()
    }

    /// A lower bound on the distance of link `i` at `q` to obstacle `k`, from the
    /// obstacle's bounding disc: cheap, and never above the exact value.
    pub fn lower_bound(&self, i: usize, k: usize, q: &nalgebra::Vector2<f64>) -> f64 {
        let (a, b) = self.robot.link_segment(i, q);
        let o = &self.obstacles[k];
        point_segment_distance(&o.center, &a, &b) - o.bounding_radius - self.robot.links[i].radius
    }

    /// Exact signed distance of link `i` at `q` to obstacle `k`, when it is at most
    /// `within` (m); `None` when it is certainly farther.
    pub fn pair(
        &self,
        i: usize,
        k: usize,
        q: &nalgebra::Vector2<f64>,
        within: f64,
    ) -> Option<PairClearance> {
        if self.lower_bound(i, k, q) > within {
            return None;
        }
        let (a, _) = self.robot.link_segment(i, q);
        let pose = Pose::new(to_parry(&a), self.robot.link_angle(i, q));
        let o = &self.obstacles[k];
        let radii = self.robot.links[i].radius + o.inflate;
        let c = query::contact(
            &pose,
            &self.links[i],
            &o.pose,
            o.shape.as_ref(),
            within + radii,
        )
        .ok()
        .flatten()?;
        let normal = Vector2::new(c.normal1.x, c.normal1.y);
        let on_axis = Point2::new(c.point1.x, c.point1.y);
        Some(PairClearance {
            link: i,
            obstacle: k,
            distance: c.dist - radii,
            link_point: on_axis + self.robot.links[i].radius * normal,
            normal,
        })
    }

    /// Calls `f` for every link–obstacle pair whose signed distance at `q` is at most
    /// `within` (m).
    pub fn for_each_pair_within(
        &self,
        q: &nalgebra::Vector2<f64>,
        within: f64,
        mut f: impl FnMut(&PairClearance),
    ) {
        for k in 0..self.obstacles.len() {
            for i in 0..2 {
                if let Some(p) = self.pair(i, k, q, within) {
                    f(&p);
                }
            }
        }
    }

    /// The exact minimum signed distance of the whole arm at `q` to any obstacle, in m;
    /// `+∞` without obstacles.
    pub fn min_distance(&self, q: &nalgebra::Vector2<f64>) -> f64 {
        self.closest(q).map_or(f64::INFINITY, |p| p.distance)
    }

    /// The closest link–obstacle pair at `q`, if there is any obstacle.
    pub fn closest(&self, q: &nalgebra::Vector2<f64>) -> Option<PairClearance> {
        let mut best: Option<PairClearance> = None;
        self.for_each_pair_within(q, FAR, |p| {
            if best.is_none_or(|b| p.distance < b.distance) {
                best = Some(*p);
            }
        });
        best
    }

    /// `∂d/∂q` of a pair's signed distance, in m/rad (see the module doc).
    pub fn gradient(&self, pair: &PairClearance, q: &nalgebra::Vector2<f64>) -> Vector2<f64> {
        let jp = self.robot.point_jacobian(pair.link, &pair.link_point, q);
        -(jp.transpose() * pair.normal)
    }
}

/// Distance from point `p` to the segment `a`–`b`, in m.
pub fn point_segment_distance(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).norm()
}
