//! Tests of the clearance queries: against parry's generic contact, the culling and the
//! hierarchy against the linear scan, and the arm points from the tip.

use super::*;

/// The crate's seeded SplitMix64: uniform numbers in [−1, 1).
struct Rng(crate::rng::SplitMix64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0.uniform(-1.0, 1.0)
    }
}

fn obstacles() -> Vec<Obstacle> {
    let c = Point2::new(0.42, 2.44);
    vec![
        Obstacle::Ball {
            center: c,
            radius: 0.05,
        },
        Obstacle::Cuboid {
            center: c + Vector2::new(0.1, -0.2),
            half_extents: Vector2::new(0.06, 0.03),
            angle: 0.4,
        },
        Obstacle::Capsule {
            a: c + Vector2::new(-0.2, 0.0),
            b: c + Vector2::new(-0.1, 0.1),
            radius: 0.03,
        },
        Obstacle::Polygon {
            vertices: [(0.0, 0.0), (0.08, 0.01), (0.09, 0.07), (0.02, 0.09)]
                .iter()
                .map(|&(x, y)| c + Vector2::new(x - 0.3, y - 0.3))
                .collect(),
        },
    ]
}

/// Joint angles whose arm passes near the obstacles above (tip within 0.4 m of the
/// ball, on the start's elbow branch).
fn near_configurations(rng: &mut Rng, robot: &Robot, count: usize) -> Vec<Vector2<f64>> {
    let q0 = Vector2::new(std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2);
    (0..count)
        .filter_map(|_| {
            let x = Point2::new(0.42 + 0.4 * rng.next(), 2.44 + 0.4 * rng.next());
            robot.inverse_kinematics(&x, ElbowBranch::of(&q0), q0[0])
        })
        .collect()
}

#[test]
fn pair_equals_parrys_generic_contact() {
    // Reference: `query::contact` through parry's dispatcher. On the shapes' cores in
    // the world frame (what `pair` queries) it must give the very same numbers; on
    // the rounded link capsule in its own frame (joint at the origin, along +x, posed
    // by the joint angles) the same up to GJK's tolerance on round shapes.
    let robot = Robot::default();
    let obs = obstacles();
    let clearance = ArmClearance::new(&robot, &obs).unwrap();
    let shapes: Vec<(Pose, SharedShape)> = obs.iter().map(|o| o.parry_shape().unwrap()).collect();
    let mut rng = Rng(crate::rng::SplitMix64::new(3));
    let mut compared = [0usize; 2];
    for q in near_configurations(&mut rng, &robot, 3000) {
        for (k, (pose2, shape)) in shapes.iter().enumerate() {
            for i in 0..2 {
                let l = robot.links[i];
                let (a, _) = robot.link_segment(i, &q);
                let pose1 = Pose::new(to_parry(&a), robot.link_angle(i, &q));
                let capsule = Capsule::new(Vector::ZERO, Vector::new(l.length, 0.0), l.radius);
                let want = query::contact(&pose1, &capsule, pose2, shape.as_ref(), 0.05).unwrap();
                let got = clearance.pair(i, k, &q, 0.05);
                let (a, b) = robot.link_segment(i, &q);
                // The cores: the link's axis, and a capsule obstacle's axis.
                let axis = Segment::new(to_parry(&a), to_parry(&b));
                let (core, inflate) = match &obs[k] {
                    Obstacle::Capsule { a, b, radius } => {
                        (SharedShape::segment(to_parry(a), to_parry(b)), *radius)
                    }
                    _ => (shape.clone(), 0.0),
                };
                let radii = l.radius + inflate;
                let same =
                    query::contact(&Pose::IDENTITY, &axis, pose2, core.as_ref(), 0.05 + radii)
                        .unwrap()
                        .map(|c| {
                            let n = Vector2::new(c.normal1.x, c.normal1.y);
                            let p = Point2::new(c.point1.x, c.point1.y) + l.radius * n;
                            (c.dist - radii, p.x, p.y, n.x, n.y)
                        });
                let mine = got.map(|g| {
                    let (p, n) = (g.link_point, g.normal);
                    (g.distance, p.x, p.y, n.x, n.y)
                });
                assert_eq!(same, mine, "obstacle {k} link {i} q {q:?}");
                match (want, got) {
                    (None, None) => {}
                    (Some(w), Some(g)) => {
                        compared[usize::from(w.dist < 0.0)] += 1;
                        let msg = format!(
                            "obstacle {k} link {i} q {q:?}: {} {:?} vs {} {:?}",
                            w.dist, w.normal1, g.distance, g.normal
                        );
                        assert!((w.dist - g.distance).abs() < 1e-8, "{msg}");
                        // GJK stops on round shapes when the distance has settled:
                        // its normal is then good to about √(Δd/r).
                        let wn = Vector2::new(w.normal1.x, w.normal1.y);
                        assert!((wn - g.normal).norm() < 1e-3, "{msg}");
                        // Witness points are unique up to sliding along a face
                        // normal to `n` (a link parallel to a cuboid side): both lie
                        // on the link's surface, on one line across `n`.
                        let wp = Point2::new(w.point1.x, w.point1.y);
                        let on_surface = point_segment_distance(&g.link_point, &a, &b);
                        assert!((on_surface - l.radius).abs() < 1e-9, "{msg}");
                        assert!((wp - g.link_point).dot(&g.normal).abs() < 1e-8, "{msg}");
                    }
                    (w, g) => {
                        // Only at the edge of the range may the two disagree.
                        let d = w.map(|c| c.dist).or(g.map(|p| p.distance)).unwrap();
                        assert!((d - 0.05).abs() < 1e-8, "{k} {i} {q}: {d}");
                    }
                }
            }
        }
    }
    assert!(compared[0] > 100 && compared[1] > 100, "{compared:?}");
}

#[test]
fn cull_never_skips_a_pair_within_range() {
    let robot = Robot::default();
    let clearance = ArmClearance::new(&robot, &obstacles()).unwrap();
    let mut rng = Rng(crate::rng::SplitMix64::new(11));
    for q in near_configurations(&mut rng, &robot, 2000) {
        let arm = ArmPoints::at(&robot, &q);
        for k in 0..clearance.obstacle_count() {
            for i in 0..2 {
                let exact = clearance.exact(
                    arm.segment(i),
                    &clearance.obstacles[k],
                    robot.links[i].radius,
                    FAR,
                );
                let d = exact.unwrap().0;
                let culled = clearance.pair_at(i, k, &arm, 0.02).is_none();
                assert!(!culled || d > 0.02 - 1e-12, "{k} {i} {q}: {d}");
                assert!(clearance.lower_bound(i, k, &q) <= d + 1e-12);
            }
        }
    }
}

#[test]
fn the_hierarchy_finds_the_pairs_the_linear_scan_finds() {
    // 400 seeded balls and boxes around the arm's workspace: through the BVH, the
    // same pairs as testing every obstacle (as a set: the order differs).
    let robot = Robot::default();
    let mut rng = Rng(crate::rng::SplitMix64::new(17));
    let obs: Vec<Obstacle> = (0..400)
        .map(|k| {
            let center = Point2::new(0.6 + 0.8 * rng.next(), 2.2 + 0.6 * rng.next());
            if k % 2 == 0 {
                Obstacle::Ball {
                    center,
                    radius: 0.01 + 0.02 * rng.next().abs(),
                }
            } else {
                Obstacle::Cuboid {
                    center,
                    half_extents: Vector2::new(0.02, 0.01),
                    angle: rng.next(),
                }
            }
        })
        .collect();
    let clearance = ArmClearance::new(&robot, &obs).unwrap();
    assert!(clearance.bvh.is_some());
    let mut found = 0;
    for q in near_configurations(&mut rng, &robot, 300) {
        let arm = ArmPoints::at(&robot, &q);
        for within in [0.0, 0.01, 0.05] {
            let mut bvh = Vec::new();
            clearance.for_each_pair_within_at(&arm, within, |p| {
                bvh.push((p.obstacle, p.link, p.distance))
            });
            let mut all = Vec::new();
            for k in 0..obs.len() {
                for i in 0..2 {
                    if let Some(p) = clearance.pair_at(i, k, &arm, within) {
                        all.push((p.obstacle, p.link, p.distance));
                    }
                }
            }
            bvh.sort_by_key(|p| (p.0, p.1));
            assert_eq!(bvh, all, "{q} {within}");
            found += all.len();
        }
    }
    assert!(found > 100, "{found}");
}

#[test]
fn arm_points_from_the_tip_match_forward_kinematics() {
    let robot = Robot::default();
    let mut rng = Rng(crate::rng::SplitMix64::new(5));
    for _ in 0..1000 {
        let q = Vector2::new(3.0 * rng.next(), 3.0 * rng.next());
        let tip = robot.tip(&q);
        let pts = ArmPoints::from_tip(&robot, &tip, ElbowBranch::of(&q)).unwrap();
        assert!((pts.elbow - robot.elbow(&q)).norm() < 1e-12, "{q}");
        assert_eq!(pts.tip, tip);
        assert!((pts.jacobian() - robot.jacobian(&q)).norm() < 1e-12);
    }
    let far = Point2::new(robot.reach() + 0.01, 0.0);
    assert!(ArmPoints::from_tip(&robot, &far, ElbowBranch::Positive).is_none());
}
