//! The n-link Rapier chain (`sim::engine::ChainEngine`) against the analytic chain
//! model (`model::chain`), for n = 3..5 (and n = 2 against the two-link `Engine`):
//!
//! * Rapier's assembled `M(q)` equals the CRBA one to 1e-9 relative.
//! * From rest, one substep: the step's `q̈` is exactly `M⁻¹(Γ − g)` (1e-9 relative), as
//!   for the two-link arm (`tests/engine_dynamics.rs`).
//! * In motion, one substep of `h`: the step's `q̈` differs from the textbook one by the
//!   scheme's O(h |q̇|) (Rapier's linearly implicit Coriolis term), the same loose bound
//!   the two-link report states (`relative_error_per_step_turn_per_rad`; the two-link
//!   tests hold it first order in h): here at most 10 per rad of `h · max|q̇|`, and
//!   halving `h` halves it (ratio 1.8 to 2.2).
//! * The link bodies' poses equal the forward kinematics to 1e-12.

use nalgebra::{Point2, Vector2};
use trajred::model::arm::{Link, Robot};
use trajred::model::chain::{Chain, JointVector};
use trajred::sim::engine::{ChainEngine, Engine};

use crate::common;
use common::Rng;

fn rel(a: &[f64], reference: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(reference).map(|(x, y)| (x - y).powi(2)).sum();
    let r: f64 = reference.iter().map(|y| y * y).sum();
    d.sqrt() / r.sqrt().max(1.0)
}

fn chain(rng: &mut Rng, n: usize) -> Chain {
    let links: Vec<Link> = (0..n)
        .map(|_| {
            let length = rng.uniform(0.3, 1.2);
            Link {
                length,
                com: rng.uniform(0.0, length),
                mass: rng.uniform(0.2, 2.0),
                inertia: rng.uniform(0.01, 0.2),
                radius: 0.02,
            }
        })
        .collect();
    Chain::new(Point2::new(rng.signed(), rng.signed()), &links).unwrap()
}

fn random(rng: &mut Rng, n: usize, scale: f64) -> JointVector {
    Chain::joint_vector(&rng.vec(n).iter().map(|x| scale * x).collect::<Vec<_>>())
}

#[test]
fn the_chain_engine_matches_the_analytic_chain() {
    let mut rng = Rng::new(0x19);
    let h = 1e-3;
    let mut worst_ratio = 0.0f64;
    let (mut worst_m, mut worst_rest, mut worst_turn, mut worst_pose) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for n in 3..=5 {
        for trial in 0..12 {
            let c = chain(&mut rng, n);
            let g = if trial % 2 == 0 { 9.81 } else { 0.0 };
            let (q, qd, tau) = (
                random(&mut rng, n, 3.0),
                random(&mut rng, n, 2.0),
                random(&mut rng, n, 5.0),
            );
            let mut engine = ChainEngine::new(&c, &q, h, g)
                .unwrap()
                .with_substeps(1)
                .unwrap();
            assert_eq!(engine.n(), n);
            let m = engine.mass_matrix();
            worst_m = worst_m.max(rel(m.as_slice(), c.mass_matrix(&q).as_slice()));
            let pose = c.pose(&q);
            for (i, (origin, angle)) in engine.link_frames().iter().enumerate() {
                let wrapped = (pose.angles[i] - angle + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                worst_pose = worst_pose
                    .max((origin - pose.points[i]).norm())
                    .max(wrapped.abs());
            }
            engine.step(&tau);
            let zero = JointVector::zeros();
            worst_rest = worst_rest.max(rel(
                engine.last_acceleration().as_slice(),
                c.forward_dynamics(&q, &zero, &tau, g).as_slice(),
            ));
            engine.set_state(&q, &qd);
            assert!(
                (engine.state().0 - q).amax() < 1e-12 && (engine.state().1 - qd).amax() < 1e-12
            );
            engine.step(&tau);
            let reference = c.forward_dynamics(&q, &qd, &tau, g);
            let e = rel(engine.last_acceleration().as_slice(), reference.as_slice());
            worst_turn = worst_turn.max(e / (h * qd.amax()));
            let mut half = ChainEngine::new(&c, &q, 0.5 * h, g)
                .unwrap()
                .with_substeps(1)
                .unwrap();
            half.set_state(&q, &qd);
            half.step(&tau);
            let e_half = rel(half.last_acceleration().as_slice(), reference.as_slice());
            worst_ratio = worst_ratio.max((e / e_half - 2.0).abs());
        }
    }
    println!("n = 3..5: M {worst_m:.1e}, qdd from rest {worst_rest:.1e}, in motion {worst_turn:.2} per rad of h·max|qd| (halving h: ratio 2 ± {worst_ratio:.3}), poses {worst_pose:.1e}");
    assert!(worst_m <= 1e-9, "M {worst_m:e}");
    assert!(worst_rest <= 1e-9, "from rest {worst_rest:e}");
    assert!(worst_turn <= 10.0, "in motion {worst_turn}");
    assert!(worst_ratio <= 0.2, "first order: ratio 2 ± {worst_ratio}");
    assert!(worst_pose <= 1e-12, "poses {worst_pose:e}");
}

#[test]
fn two_links_step_as_the_two_link_engine_does() {
    let robot = Robot::default();
    let c = Chain::from_robot(&robot);
    let q0 = Vector2::new(0.4, 1.2);
    let mut two = Engine::new(&robot, &[], q0, 1e-3, 9.81).unwrap();
    let mut chain = ChainEngine::new(&c, &Chain::joint_vector(q0.as_slice()), 1e-3, 9.81).unwrap();
    for k in 0..300 {
        let tau = Vector2::new(0.3 * (k as f64 * 0.01).sin(), -0.1);
        two.step(&tau);
        chain.step(&Chain::joint_vector(tau.as_slice()));
    }
    let (q, qd) = chain.state();
    let d = (q.fixed_rows::<2>(0) - two.q())
        .amax()
        .max((qd.fixed_rows::<2>(0) - two.qd()).amax());
    println!("two links after 300 steps: |Δ| = {d:e}");
    assert!(d <= 1e-12, "{d:e}");
}
