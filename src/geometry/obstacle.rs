//! Obstacles: convex shapes fixed in the world, described in world coordinates (m, rad).
//!
//! Each obstacle becomes one parry shape with a pose; the same shape is used by the
//! planner's clearance queries and by the engine's fixed colliders, so both see the
//! same geometry.

use nalgebra::{Point2, Vector2};
use parry2d::math::{Pose, Vector};
use parry2d::shape::SharedShape;

/// A fixed convex obstacle, in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    /// A disc.
    Ball {
        /// Centre, in m.
        center: Point2<f64>,
        /// Radius, in m.
        radius: f64,
    },
    /// A rectangle, rotated counter-clockwise by `angle` about its centre.
    Cuboid {
        /// Centre, in m.
        center: Point2<f64>,
        /// Half width and half height before rotation, in m.
        half_extents: Vector2<f64>,
        /// Rotation, in rad.
        angle: f64,
    },
    /// All points within `radius` of the segment `a`–`b`.
    Capsule {
        /// First end of the axis, in m.
        a: Point2<f64>,
        /// Second end of the axis, in m.
        b: Point2<f64>,
        /// Radius, in m.
        radius: f64,
    },
    /// A convex polygon, vertices in counter-clockwise order.
    Polygon {
        /// Vertices, in m, counter-clockwise, at least three, strictly convex.
        vertices: Vec<Point2<f64>>,
    },
}

/// Converts a nalgebra point to parry's vector type.
pub(crate) fn to_parry(p: &Point2<f64>) -> Vector {
    Vector::new(p.x, p.y)
}

impl Obstacle {
    /// The shape kind as written in scenario files and `summary.json`.
    pub fn kind(&self) -> &'static str {
        match self {
            Obstacle::Ball { .. } => "ball",
            Obstacle::Cuboid { .. } => "cuboid",
            Obstacle::Capsule { .. } => "capsule",
            Obstacle::Polygon { .. } => "polygon",
        }
    }

    /// A representative centre: the centre of a ball or cuboid, the middle of a capsule's
    /// axis, the vertex average of a polygon, in m.
    pub fn center(&self) -> Point2<f64> {
        match self {
            Obstacle::Ball { center, .. } | Obstacle::Cuboid { center, .. } => *center,
            Obstacle::Capsule { a, b, .. } => nalgebra::center(a, b),
            Obstacle::Polygon { vertices } => {
                let sum = vertices
                    .iter()
                    .fold(Vector2::zeros(), |acc, v| acc + v.coords);
                Point2::from(sum / vertices.len() as f64)
            }
        }
    }

    /// Radius of a disc about [`Obstacle::center`] that contains the whole obstacle, in m.
    pub fn bounding_radius(&self) -> f64 {
        let c = self.center();
        match self {
            Obstacle::Ball { radius, .. } => *radius,
            Obstacle::Cuboid { half_extents, .. } => half_extents.norm(),
            Obstacle::Capsule { a, radius, .. } => (a - c).norm() + radius,
            Obstacle::Polygon { vertices } => {
                vertices.iter().map(|v| (v - c).norm()).fold(0.0, f64::max)
            }
        }
    }

    /// The same obstacle moved by `offset` (m), its angle kept.
    pub fn translated(&self, offset: &Vector2<f64>) -> Obstacle {
        match self {
            Obstacle::Ball { center, radius } => Obstacle::Ball {
                center: center + offset,
                radius: *radius,
            },
            Obstacle::Cuboid {
                center,
                half_extents,
                angle,
            } => Obstacle::Cuboid {
                center: center + offset,
                half_extents: *half_extents,
                angle: *angle,
            },
            Obstacle::Capsule { a, b, radius } => Obstacle::Capsule {
                a: a + offset,
                b: b + offset,
                radius: *radius,
            },
            Obstacle::Polygon { vertices } => Obstacle::Polygon {
                vertices: vertices.iter().map(|v| v + offset).collect(),
            },
        }
    }

    /// The parry shape and its world pose. `None` for a polygon that is not strictly
    /// convex and counter-clockwise (scenario validation rejects those first).
    pub fn parry_shape(&self) -> Option<(Pose, SharedShape)> {
        Some(match self {
            Obstacle::Ball { center, radius } => (
                Pose::from_translation(to_parry(center)),
                SharedShape::ball(*radius),
            ),
            Obstacle::Cuboid {
                center,
                half_extents,
                angle,
            } => (
                Pose::new(to_parry(center), *angle),
                SharedShape::cuboid(half_extents.x, half_extents.y),
            ),
            Obstacle::Capsule { a, b, radius } => (
                Pose::IDENTITY,
                SharedShape::capsule(to_parry(a), to_parry(b), *radius),
            ),
            Obstacle::Polygon { vertices } => {
                if !is_strictly_convex_ccw(vertices) {
                    return None;
                }
                let points: Vec<Vector> = vertices.iter().map(to_parry).collect();
                (Pose::IDENTITY, SharedShape::convex_polyline(points)?)
            }
        })
    }
}

/// True when `vertices` (at least three) turn left at every corner, by more than
/// round-off, and the polygon encloses a positive area.
pub fn is_strictly_convex_ccw(vertices: &[Point2<f64>]) -> bool {
    let n = vertices.len();
    if n < 3 {
        return false;
    }
    let scale = vertices.iter().map(|v| v.coords.norm()).fold(1.0, f64::max);
    let mut area2 = 0.0;
    for i in 0..n {
        let a = vertices[i];
        let b = vertices[(i + 1) % n];
        let c = vertices[(i + 2) % n];
        let cross = (b - a).perp(&(c - b));
        if cross <= 1e-12 * scale * scale {
            return false;
        }
        area2 += a.coords.perp(&b.coords);
    }
    area2 > 0.0
}
