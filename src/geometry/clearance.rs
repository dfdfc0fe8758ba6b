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
//! with `J_p` the Jacobian of the link point (see [`crate::model::arm::Robot::point_jacobian`]).
//!
//! **Culling.** A cheap bounding-disc test skips the exact query for pairs that are
//! certainly farther apart than the distance asked for: with `c_k`, `R_k` the centre and
//! bounding radius of obstacle `k` and `a`–`b` the axis of link `i` (radius `r_i`),
//!
//! ```text
//! d(i, k) ≥ dist(c_k, [a, b]) − R_k − r_i,
//! ```
//!
//! so the pair is skipped when `dist(c_k, [a, b])² > (R_k + r_i + within)²`: a few
//! multiplications and no square root. Link 0 never leaves the disc of radius `l₁ + r₀`
//! about the base, so an obstacle farther than that is skipped for it by one comparison
//! with a bound computed once. Only the pairs that pass reach parry. Above
//! [`BVH_MIN_OBSTACLES`] obstacles a bounding-volume hierarchy (parry's `Bvh` over the
//! obstacles' bounding-disc boxes) hands link 1 only the obstacles near its grown axis
//! box, and link 0 walks a list sorted by its bound, so a query no longer visits every
//! obstacle.
//!
//! **Arm poses as points.** Every query here needs the arm only as three points: base,
//! elbow and tip ([`ArmPoints`]). The planner's samples are tip positions, and
//! [`ArmPoints::from_tip`] finds the elbow from the tip in closed form without any
//! trigonometric function, so the whole-arm cost never needs joint angles. The links are
//! handed to parry in world coordinates (identity pose).
//!
//! **Exact cores.** The query runs on the *cores* of the shapes: each link's axis
//! segment, and each obstacle with a capsule reduced to its axis segment; the radii are
//! subtracted afterwards. Between polytopes (segments, rectangles, polygons) and points,
//! parry's GJK ends on an exact simplex, so distances and witness points are exact to
//! round-off instead of to GJK's tolerance on rounded shapes (which left gradients
//! 8e-6 off their finite differences).

use crate::geometry::obstacle::{to_parry, Obstacle};
use crate::model::arm::{ElbowBranch, Robot};
use nalgebra::{Point2, Vector2};
use parry2d::bounding_volume::Aabb;
use parry2d::math::{Pose, Vector};
use parry2d::partitioning::{Bvh, BvhBuildStrategy};
use parry2d::query::epa::EPA;
use parry2d::query::gjk::{self, CsoPoint, GJKResult, VoronoiSimplex};
use parry2d::query::{self, Contact};
use parry2d::shape::{Ball, Capsule, ConvexPolygon, Cuboid, Segment, SharedShape, SupportMap};
use std::sync::Mutex;

/// The arm at one configuration as the points its links join: the base, the elbow and
/// the tip, in m. Link 0 is the segment base–elbow, link 1 elbow–tip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPoints {
    /// The base joint.
    pub base: Point2<f64>,
    /// The elbow joint.
    pub elbow: Point2<f64>,
    /// The end-effector tip.
    pub tip: Point2<f64>,
}

impl ArmPoints {
    /// The points of `robot` at joint angles `q` (forward kinematics).
    pub fn at(robot: &Robot, q: &Vector2<f64>) -> Self {
        Self {
            base: robot.base,
            elbow: robot.elbow(q),
            tip: robot.tip(q),
        }
    }

    /// The points of `robot` with its tip at `tip` on the elbow `branch`, or `None` when
    /// `tip` is out of reach: the closed-form inverse kinematics of
    /// [`Robot::inverse_kinematics`] without its angles. With `r = tip − base`,
    /// `c₂ = (|r|² − l₁² − l₂²)/(2 l₁ l₂)` and `s₂ = ±√(1 − c₂²)` (the branch's sign),
    ///
    /// ```text
    /// elbow = base + l₁/|r|² · ((l₁ + l₂ c₂) r − l₂ s₂ r⊥),   r⊥ = (−r_y, r_x),
    /// ```
    ///
    /// since the link-1 direction is `r/|r|` turned by `−atan2(l₂ s₂, l₁ + l₂ c₂)` and
    /// `|(l₁ + l₂ c₂, l₂ s₂)| = |r|`. The tip is in reach when `|c₂| ≤ 1`, as in the angle form.
    ///
    /// ```
    /// use nalgebra::Vector2;
    /// use trajred::model::arm::{ElbowBranch, Robot};
    /// use trajred::geometry::clearance::ArmPoints;
    /// let robot = Robot::default();
    /// let q = Vector2::new(0.4, 1.1);
    /// let pts = ArmPoints::from_tip(&robot, &robot.tip(&q), ElbowBranch::of(&q)).unwrap();
    /// assert!((pts.elbow - robot.elbow(&q)).norm() < 1e-14);
    /// ```
    #[inline]
    pub fn from_tip(robot: &Robot, tip: &Point2<f64>, branch: ElbowBranch) -> Option<Self> {
        let [l1, l2] = [robot.links[0].length, robot.links[1].length];
        let r = tip - robot.base;
        let d2 = r.norm_squared();
        let c2 = (d2 - (l1 * l1 + l2 * l2)) * (0.5 / (l1 * l2));
        if !(-1.0..=1.0).contains(&c2) {
            return None;
        }
        if d2 <= f64::MIN_POSITIVE {
            // Tip on the base (l₁ = l₂): every elbow direction fits; take the angle form's.
            let q = robot.inverse_kinematics(tip, branch, 0.0)?;
            return Some(Self::at(robot, &q));
        }
        let s2 = match branch {
            ElbowBranch::Positive => (1.0 - c2 * c2).sqrt(),
            ElbowBranch::Negative => -(1.0 - c2 * c2).sqrt(),
        };
        let (k, a, b) = (l1 / d2, l1 + l2 * c2, l2 * s2);
        let elbow = Point2::new(
            robot.base.x + k * (a * r.x + b * r.y),
            robot.base.y + k * (a * r.y - b * r.x),
        );
        Some(Self {
            base: robot.base,
            elbow,
            tip: *tip,
        })
    }

    /// [`ArmPoints::from_tip`] for many tips at once, in one pass without branches:
    /// `out[j]` receives the
    /// elbow of the tip `(tips[j·stride], tips[j·stride + 1])`, or NaN where the tip is
    /// out of reach or on the base, for which [`ArmPoints::from_tip`] decides.
    pub fn elbows_from_tips(
        robot: &Robot,
        branch: ElbowBranch,
        tips: &[f64],
        stride: usize,
        out: &mut [[f64; 2]],
    ) {
        let [l1, l2] = [robot.links[0].length, robot.links[1].length];
        let (bx, by) = (robot.base.x, robot.base.y);
        let sum_sq = l1 * l1 + l2 * l2;
        let inv = 0.5 / (l1 * l2);
        let sign = match branch {
            ElbowBranch::Positive => 1.0,
            ElbowBranch::Negative => -1.0,
        };
        for (e, t) in out.iter_mut().zip(tips.chunks_exact(stride)) {
            let (rx, ry) = (t[0] - bx, t[1] - by);
            let d2 = rx * rx + ry * ry;
            let c2 = (d2 - sum_sq) * inv;
            let s2 = sign * (1.0 - c2 * c2).sqrt();
            let (k, a, b) = (l1 / d2, l1 + l2 * c2, l2 * s2);
            // elbow = base + l₁/|r|² ((l₁ + l₂c₂) r − l₂s₂ r⊥), r⊥ = (−r_y, r_x).
            let ex = bx + k * (a * rx + b * ry);
            let ey = by + k * (a * ry - b * rx);
            let valid = c2.abs() <= 1.0 && d2 > f64::MIN_POSITIVE;
            *e = if valid { [ex, ey] } else { [f64::NAN; 2] };
        }
    }

    /// End points of link `i`'s axis (joint, then next joint or tip), in m.
    #[inline]
    pub fn segment(&self, i: usize) -> (Point2<f64>, Point2<f64>) {
        if i == 0 {
            (self.base, self.elbow)
        } else {
            (self.elbow, self.tip)
        }
    }

    /// Jacobian `∂p/∂q` of a world point `p` rigidly attached to link `i` (as
    /// [`Robot::point_jacobian`]), in m/rad.
    #[inline]
    pub fn point_jacobian(&self, i: usize, p: &Point2<f64>) -> nalgebra::Matrix2<f64> {
        let perp = |v: Vector2<f64>| Vector2::new(-v.y, v.x);
        let c1 = perp(p - self.base);
        let c2 = if i == 0 {
            Vector2::zeros()
        } else {
            perp(p - self.elbow)
        };
        nalgebra::Matrix2::from_columns(&[c1, c2])
    }

    /// The end-effector Jacobian `J = ∂tip/∂q` (as [`Robot::jacobian`]), in m/rad.
    #[inline]
    pub fn jacobian(&self) -> nalgebra::Matrix2<f64> {
        self.point_jacobian(1, &self.tip)
    }
}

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
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("obstacle {obstacle} is not a strictly convex, counter-clockwise polygon")]
pub struct GeometryError {
    /// Index of the offending obstacle.
    pub obstacle: usize,
}

/// An obstacle's parry shape as its concrete type, so that the exact query is the
/// specialised parry function the generic dispatcher would pick, called directly.
#[derive(Clone)]
enum Geometry {
    Ball(Ball),
    Cuboid(Cuboid),
    Capsule(Capsule),
    Polygon(ConvexPolygon),
}

impl Geometry {
    fn of(shape: &SharedShape) -> Option<Self> {
        if let Some(b) = shape.as_ball() {
            Some(Geometry::Ball(*b))
        } else if let Some(c) = shape.as_cuboid() {
            Some(Geometry::Cuboid(*c))
        } else if let Some(c) = shape.as_capsule() {
            Some(Geometry::Capsule(*c))
        } else {
            shape.as_convex_polygon().cloned().map(Geometry::Polygon)
        }
    }
}

#[derive(Clone)]
struct ObstacleShape {
    pose: Pose,
    /// The pose and centre as built ([`ArmClearance::place`] moves from them).
    base_pose: Pose,
    base_center: Point2<f64>,
    /// False while the obstacle does not exist: its pairs are never found.
    present: bool,
    geometry: Geometry,
    center: Point2<f64>,
    bounding_radius: f64,
    /// Lower bound on the distance of link 0, in any pose, to this obstacle, in m: link 0
    /// lies within `l₁ + r₀` of the fixed base.
    link0_bound: f64,
}

/// Arm–obstacle distance queries for one arm and a fixed set of obstacles.
///
/// Holds the working memory of parry's penetration-depth algorithm (EPA), sized once
/// when built, so that queries allocate nothing (EPA only runs for a link overlapping a
/// cuboid, capsule or polygon; ball obstacles never need it).
pub struct ArmClearance {
    robot: Robot,
    obstacles: Vec<ObstacleShape>,
    epa: Mutex<EPA>,
    /// Bounding-volume hierarchy over the obstacles' bounding-disc boxes, built when
    /// there are more than [`BVH_MIN_OBSTACLES`] (link 1's queries).
    bvh: Option<Bvh>,
    /// The obstacles by increasing `link0_bound`, with it (link 0's queries, which
    /// stop at the first bound beyond the range).
    link0_order: Vec<(f64, usize)>,
}

/// Obstacle count above which the pair queries cull through a bounding-volume hierarchy
/// instead of testing every obstacle (below it, the linear scan is as fast and keeps
/// the obstacles' order).
pub const BVH_MIN_OBSTACLES: usize = 8;

impl Clone for ArmClearance {
    fn clone(&self) -> Self {
        let out = Self {
            robot: self.robot,
            obstacles: self.obstacles.clone(),
            epa: Mutex::new(EPA::new()),
            bvh: self.bvh.clone(),
            link0_order: self.link0_order.clone(),
        };
        out.warm_up();
        out
    }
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
        let obstacles = obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let (pose, shape) = o.parry_shape().ok_or(GeometryError { obstacle: k })?;
                Ok(ObstacleShape {
                    pose,
                    base_pose: pose,
                    base_center: o.center(),
                    present: true,
                    geometry: Geometry::of(&shape).ok_or(GeometryError { obstacle: k })?,
                    center: o.center(),
                    bounding_radius: o.bounding_radius(),
                    link0_bound: (o.center() - robot.base).norm()
                        - o.bounding_radius()
                        - robot.links[0].length
                        - robot.links[0].radius,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let bvh = (obstacles.len() > BVH_MIN_OBSTACLES).then(|| {
            let boxes: Vec<Aabb> = obstacles
                .iter()
                .map(|o| {
                    let (c, r) = (o.center, o.bounding_radius);
                    Aabb::new(Vector::new(c.x - r, c.y - r), Vector::new(c.x + r, c.y + r))
                })
                .collect();
            Bvh::from_leaves(BvhBuildStrategy::Binned, &boxes)
        });
        let mut link0_order: Vec<(f64, usize)> = obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| (o.link0_bound, k))
            .collect();
        link0_order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let out = Self {
            robot: *robot,
            obstacles,
            epa: Mutex::new(EPA::new()),
            bvh,
            link0_order,
        };
        out.warm_up();
        Ok(out)
    }

    /// Sizes the EPA working memory for every later query, when some obstacle may need
    /// it. In 2-D each EPA iteration adds one vertex, two edges and at most one net
    /// entry to its queue, and parry stops after 101 iterations; two deeply overlapping
    /// discs (a round Minkowski difference, which EPA refines edge by edge without
    /// reaching its 100 ε tolerance) take all of them, so the capacity they leave is
    /// the largest any query can need.
    fn warm_up(&self) {
        if self
            .obstacles
            .iter()
            .all(|o| matches!(o.geometry, Geometry::Ball(_)))
        {
            return;
        }
        let disc = Capsule::new(Vector::ZERO, Vector::ZERO, 1.0);
        let pose = Pose::from_translation(Vector::new(0.1, 0.05));
        let _ = self.support_map_contact(&pose, &disc, &Ball::new(1.0), FAR);
    }

    /// Drops the bounding-volume hierarchy, so that obstacles may be moved by
    /// [`ArmClearance::place`] (every query then scans the obstacles in order). Call once
    /// at set-up: it frees memory.
    pub fn make_movable(&mut self) {
        self.bvh = None;
    }

    /// Moves obstacle `k` (translation only) so that its centre is `center` (m), and
    /// sets whether it exists (`present`; an absent obstacle has no pairs). Allocates
    /// nothing. Only for a clearance made movable ([`ArmClearance::make_movable`]): the
    /// hierarchy, if any, would keep the old place.
    #[inline]
    pub fn place(&mut self, k: usize, center: Point2<f64>, present: bool) {
        let robot = self.robot;
        let o = &mut self.obstacles[k];
        let offset = center - o.base_center;
        o.pose = o.base_pose;
        o.pose.translation += Vector::new(offset.x, offset.y);
        o.center = center;
        o.present = present;
        o.link0_bound = (center - robot.base).norm()
            - o.bounding_radius
            - robot.links[0].length
            - robot.links[0].radius;
    }

    /// The centre of obstacle `k` where it is now (m), and whether it exists.
    pub fn center(&self, k: usize) -> (Point2<f64>, bool) {
        let o = &self.obstacles[k];
        (o.center, o.present)
    }

    /// [`ArmClearance::pair`] with obstacle `k` moved by `shift` (m) from where it is:
    /// by translation invariance, the pair of the arm moved by `−shift` (the witness
    /// point moved back). The gradient of the result ([`ArmClearance::gradient`] at
    /// `q`) is that of the moved obstacle.
    pub fn pair_shifted(
        &self,
        i: usize,
        k: usize,
        q: &nalgebra::Vector2<f64>,
        within: f64,
        shift: &Vector2<f64>,
    ) -> Option<PairClearance> {
        let arm = ArmPoints::at(&self.robot, q);
        let moved = ArmPoints {
            base: arm.base - shift,
            elbow: arm.elbow - shift,
            tip: arm.tip - shift,
        };
        self.pair_core(i, k, &moved, within).map(|mut p| {
            p.link_point += shift;
            p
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
        self.pair_at(i, k, &ArmPoints::at(&self.robot, q), within)
    }

    /// [`ArmClearance::pair`] for the arm given as points.
    #[inline]
    pub fn pair_at(
        &self,
        i: usize,
        k: usize,
        arm: &ArmPoints,
        within: f64,
    ) -> Option<PairClearance> {
        let o = &self.obstacles[k];
        if i == 0 && o.link0_bound > within {
            return None;
        }
        self.pair_core(i, k, arm, within)
    }

    /// [`ArmClearance::pair_at`] without the link-0 bound (which assumes the arm's base).
    #[inline]
    fn pair_core(&self, i: usize, k: usize, arm: &ArmPoints, within: f64) -> Option<PairClearance> {
        let (distance, link_point, normal) =
            self.segment_pair(arm.segment(i), self.robot.links[i].radius, k, within)?;
        Some(PairClearance {
            link: i,
            obstacle: k,
            distance,
            link_point,
            normal,
        })
    }

    /// Exact signed distance (m) of the capsule of radius `radius` (m) around the
    /// segment `a`–`b` (m, any link of any arm, such as an n-link chain's) to obstacle
    /// `k`, with the witness point on the capsule's surface and the unit normal towards
    /// the obstacle, when it is at most `within` (m); `None` when it is certainly
    /// farther or the obstacle does not exist. Allocates nothing.
    #[inline]
    pub fn segment_pair(
        &self,
        (a, b): (Point2<f64>, Point2<f64>),
        radius: f64,
        k: usize,
        within: f64,
    ) -> Option<(f64, Point2<f64>, Vector2<f64>)> {
        let o = &self.obstacles[k];
        if !o.present {
            return None;
        }
        let reach = o.bounding_radius + radius + within;
        if reach < 0.0 || segment_beyond(&o.center, &a, &b, reach) {
            return None;
        }
        self.exact((a, b), o, radius, within)
    }

    /// parry's signed distance of the link axis `a`–`b` (radius `radius`) to `o` when at
    /// most `within`: what `query::contact` returns, through the function its dispatcher
    /// would choose. The link capsule is built in world coordinates, so the link's pose
    /// is the identity and the obstacle's pose is the relative pose.
    #[inline]
    fn exact(
        &self,
        (a, b): (Point2<f64>, Point2<f64>),
        o: &ObstacleShape,
        radius: f64,
        within: f64,
    ) -> Option<(f64, Point2<f64>, Vector2<f64>)> {
        // The query runs on the cores: the link's axis segment against the obstacle, a
        // capsule obstacle reduced to its axis segment; the radii are added back. Between
        // polytopes (segments, rectangles, polygons) and points GJK ends on an exact
        // simplex, so the distance and witness are exact to round-off, not to GJK's
        // tolerance on rounded shapes.
        let axis = Segment::new(to_parry(&a), to_parry(&b));
        let (c, inflate) = match &o.geometry {
            Geometry::Ball(ball) => (
                query::details::contact_convex_polyhedron_ball(
                    &o.pose,
                    &axis,
                    ball,
                    within + radius,
                )?,
                0.0,
            ),
            Geometry::Cuboid(g) => (
                self.support_map_contact(&o.pose, &axis, g, within + radius)?,
                0.0,
            ),
            Geometry::Capsule(g) => (
                self.support_map_contact(&o.pose, &axis, &g.segment, within + radius + g.radius)?,
                g.radius,
            ),
            Geometry::Polygon(g) => (
                self.support_map_contact(&o.pose, &axis, g, within + radius)?,
                0.0,
            ),
        };
        let normal = Vector2::new(c.normal1.x, c.normal1.y);
        Some((
            c.dist - (radius + inflate),
            Point2::new(c.point1.x, c.point1.y) + radius * normal,
            normal,
        ))
    }

    /// `query::details::contact_support_map_support_map` (GJK, then EPA when the
    /// shapes overlap), with EPA's working memory kept in `self` instead of allocated
    /// for every overlapping query.
    fn support_map_contact<G1: SupportMap, G: SupportMap>(
        &self,
        pos12: &Pose,
        g1: &G1,
        g2: &G,
        prediction: f64,
    ) -> Option<Contact> {
        let mut simplex = VoronoiSimplex::new();
        let dir = pos12.translation.try_normalize().unwrap_or(Vector::X);
        simplex.reset(CsoPoint::from_shapes(pos12, g1, g2, dir));
        let mut result = gjk::closest_points(pos12, g1, g2, prediction, true, &mut simplex);
        if result == GJKResult::Intersection {
            let mut epa = self.epa.lock().unwrap_or_else(|e| e.into_inner());
            result = match epa.closest_points(pos12, g1, g2, &simplex) {
                Some((p1, p2, n)) => GJKResult::ClosestPoints(p1, p2, n),
                None => GJKResult::NoIntersection(Vector::X),
            };
        }
        match result {
            GJKResult::ClosestPoints(point1, point2_1, normal1) => {
                let dist = (point2_1 - point1).dot(normal1);
                let point2 = pos12.inverse_transform_point(point2_1);
                let normal2 = pos12.rotation.inverse() * -normal1;
                Some(Contact::new(point1, point2, normal1, normal2, dist))
            }
            _ => None,
        }
    }

    /// Calls `f` for every link–obstacle pair whose signed distance at `q` is at most
    /// `within` (m).
    pub fn for_each_pair_within(
        &self,
        q: &nalgebra::Vector2<f64>,
        within: f64,
        f: impl FnMut(&PairClearance),
    ) {
        self.for_each_pair_within_at(&ArmPoints::at(&self.robot, q), within, f)
    }

    /// [`ArmClearance::for_each_pair_within`] for the arm given as points: obstacles in
    /// order, link 0 before link 1 for each. Allocates nothing.
    ///
    /// With more than [`BVH_MIN_OBSTACLES`] obstacles: link 0's pairs first, from the
    /// obstacles whose link-0 bound (see the module doc) is within range, taken from a
    /// list sorted by that bound once; then link 1's, from the bounding-volume hierarchy's
    /// obstacles whose bounding-disc box meets the link's axis box grown by
    /// `r₁ + within` (a box that holds every point within `r₁ + within` of the axis, so
    /// no pair within range is culled), in the hierarchy's order. A query then costs
    /// O(log K + hits) instead of O(K) for K obstacles.
    #[inline]
    pub fn for_each_pair_within_at(
        &self,
        arm: &ArmPoints,
        within: f64,
        mut f: impl FnMut(&PairClearance),
    ) {
        if let Some(bvh) = &self.bvh {
            // Link 0 stays within l₁ + r₀ of the base: only the obstacles whose bound
            // is in range, nearest first.
            for &(bound, k) in &self.link0_order {
                if bound > within {
                    break;
                }
                if let Some(p) = self.pair_at(0, k, arm, within) {
                    f(&p);
                }
            }
            let (a, b) = arm.segment(1);
            let grow = self.robot.links[1].radius + within;
            let query = Aabb::new(
                Vector::new(a.x.min(b.x) - grow, a.y.min(b.y) - grow),
                Vector::new(a.x.max(b.x) + grow, a.y.max(b.y) + grow),
            );
            for k in bvh.intersect_aabb(&query) {
                if let Some(p) = self.pair_at(1, k as usize, arm, within) {
                    f(&p);
                }
            }
            return;
        }
        for k in 0..self.obstacles.len() {
            for i in 0..2 {
                if let Some(p) = self.pair_at(i, k, arm, within) {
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
        Self::gradient_at(pair, &ArmPoints::at(&self.robot, q))
    }

    /// [`ArmClearance::gradient`] for the arm given as points.
    #[inline]
    pub fn gradient_at(pair: &PairClearance, arm: &ArmPoints) -> Vector2<f64> {
        let jp = arm.point_jacobian(pair.link, &pair.link_point);
        -(jp.transpose() * pair.normal)
    }
}

/// Distance from point `p` to the segment `a`–`b`, in m.
pub fn point_segment_distance(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    point_segment_distance_sq(p, a, b).sqrt()
}

/// True when the point `p` is farther than `reach` (m, ≥ 0) from the segment `a`–`b`,
/// decided on squares without a division or a square root: beyond the ends it compares
/// `|p − a|²` or `|p − b|²` with `reach²`, in between `((b − a) × (p − a))²` with
/// `reach² |b − a|²`.
#[inline]
pub fn segment_beyond(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>, reach: f64) -> bool {
    let ab = b - a;
    let ap = p - a;
    let r2 = reach * reach;
    let t = ap.dot(&ab);
    if t <= 0.0 {
        return ap.norm_squared() > r2;
    }
    let len2 = ab.norm_squared();
    if t >= len2 {
        return (p - b).norm_squared() > r2;
    }
    let cross = ab.perp(&ap);
    cross * cross > r2 * len2
}

/// Squared distance from point `p` to the segment `a`–`b`, in m².
#[inline]
pub fn point_segment_distance_sq(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).norm_squared()
}

#[cfg(test)]
mod tests;
