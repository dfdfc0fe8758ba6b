//! Clearance gradients from parry's witness points and normals against central finite
//! differences, for every obstacle shape, at seeded random poses.

use nalgebra::{Point2, Vector2};
use trajred::geometry::clearance::ArmClearance;
use trajred::geometry::obstacle::Obstacle;
use trajred::model::arm::Robot;
use trajred::plan::cost::{CostKind, ObstacleCost};

use crate::common;
use common::Rng;

/// One obstacle of each kind, placed near the arm's workspace around `c`.
fn shapes(c: Point2<f64>, rng: &mut Rng) -> Vec<Obstacle> {
    let a = rng.uniform(-3.0, 3.0);
    vec![
        Obstacle::Ball {
            center: c,
            radius: rng.uniform(0.03, 0.2),
        },
        Obstacle::Cuboid {
            center: c,
            half_extents: Vector2::new(rng.uniform(0.03, 0.2), rng.uniform(0.03, 0.2)),
            angle: a,
        },
        Obstacle::Capsule {
            a: c + Vector2::new(a.cos(), a.sin()) * 0.1,
            b: c - Vector2::new(a.cos(), a.sin()) * 0.1,
            radius: rng.uniform(0.02, 0.1),
        },
        Obstacle::Polygon {
            vertices: (0..5)
                .map(|k| {
                    let t = a + k as f64 * std::f64::consts::TAU / 5.0;
                    c + 0.12 * Vector2::new(t.cos(), t.sin())
                })
                .collect(),
        },
    ]
}

#[test]
fn clearance_gradient_matches_central_differences_for_every_shape() {
    let robot = Robot::default();
    let mut rng = Rng::new(7);
    let mut checked = [0usize; 4];
    let mut worst: f64 = 0.0;
    while checked.iter().any(|&c| c < 25) {
        let q = Vector2::new(rng.uniform(-3.0, 3.0), rng.uniform(0.3, 2.8));
        // An obstacle near a random point of a random link, at a random side offset.
        let link = (rng.uniform(0.0, 2.0) as usize).min(1);
        let (a, b) = robot.link_segment(link, &q);
        let along = a + (b - a) * rng.uniform(0.1, 0.9);
        let side = Vector2::new(-(b - a).y, (b - a).x).normalize();
        let c = along + side * rng.uniform(-0.35, 0.35);
        for (kind, o) in shapes(c, &mut rng).into_iter().enumerate() {
            let cl = ArmClearance::new(&robot, std::slice::from_ref(&o)).unwrap();
            for i in 0..2 {
                let Some(p) = cl.pair(i, 0, &q, 10.0) else {
                    continue;
                };
                // Stay away from kinks: where the other link, or another feature, is about
                // as close, the distance is not differentiable.
                if p.distance.abs() < 1e-3 {
                    continue;
                }
                let g = cl.gradient(&p, &q);
                let eps = 1e-6;
                let mut fd = Vector2::zeros();
                let mut smooth = true;
                for k in 0..2 {
                    let mut dq = Vector2::zeros();
                    dq[k] = eps;
                    let (Some(plus), Some(minus)) = (
                        cl.pair(i, 0, &(q + dq), 10.0),
                        cl.pair(i, 0, &(q - dq), 10.0),
                    ) else {
                        smooth = false;
                        break;
                    };
                    fd[k] = (plus.distance - minus.distance) / (2.0 * eps);
                    // Skip points where the witness jumps between features (non-smooth).
                    if (plus.link_point - minus.link_point).norm() > 1e-3 {
                        smooth = false;
                    }
                }
                if !smooth {
                    continue;
                }
                let err = (g - fd).norm() / g.norm().max(1e-3);
                worst = worst.max(err);
                assert!(
                    err < 1e-6,
                    "{} link {i} q={q:?}: analytic {g:?} vs fd {fd:?} (rel {err:e}, d = {})",
                    o.kind(),
                    p.distance
                );
                checked[kind] += 1;
            }
        }
    }
    println!("checked {checked:?} pairs, worst relative error {worst:e}");
}

#[test]
fn whole_arm_cost_gradient_matches_central_differences() {
    // The cost's gradient with respect to the planned positions, through IK and J⁻ᵀ.
    let robot = Robot::default();
    let q0 = Vector2::new(std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2);
    let start = robot.tip(&q0);
    let mut rng = Rng::new(11);
    let mut checked = 0;
    for _ in 0..200 {
        let x = start + Vector2::new(rng.uniform(0.0, 0.25), rng.uniform(-0.08, 0.08));
        let c = start + Vector2::new(rng.uniform(0.05, 0.2), rng.uniform(-0.05, 0.05));
        for o in shapes(c, &mut rng) {
            let obstacles = [o];
            let cl = ArmClearance::new(&robot, &obstacles).unwrap();
            let mut cost = ObstacleCost::new(CostKind::WholeArm, 0.01, 0.02, cl, &obstacles, q0, 1);
            let z = [x.x, x.y, 0.0, 0.0];
            let mut g = [0.0; 4];
            let value = cost.evaluate(&z, &mut g);
            if value < 1e-8 {
                continue;
            }
            let eps = 1e-7;
            let mut fd = [0.0; 2];
            for k in 0..2 {
                let mut zp = z;
                let mut zm = z;
                zp[k] += eps;
                zm[k] -= eps;
                let mut tmp = [0.0; 4];
                fd[k] = (cost.evaluate(&zp, &mut tmp) - cost.evaluate(&zm, &mut tmp)) / (2.0 * eps);
            }
            let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
            let err = ((g[0] - fd[0]).powi(2) + (g[1] - fd[1]).powi(2)).sqrt() / gn.max(1e-9);
            // The cost is C¹ but only piecewise C²: allow finite-difference truncation.
            assert!(err < 1e-4, "cost gradient {g:?} vs fd {fd:?}");
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} samples with an active cost");
}
