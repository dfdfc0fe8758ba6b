//! The n-link chain model (`trajred::model::chain`) against independent references:
//!
//! * `n = 2`: the two-link arm's closed forms (`model::arm::Robot`), to 1e-12 relative,
//!   over random states.
//! * `n = 3..5`: an oracle written from the Lagrangian and nothing else: `M` from the
//!   kinetic energy `Σ ½ m_i |v_ci|² + ½ I_i ω_i²` with the centre-of-mass point
//!   Jacobians, `b` from the Christoffel symbols of central finite differences of that
//!   `M`, `g` from central finite differences of the potential energy; to 1e-7
//!   relative (the finite differences' error), with and without gravity.
//! * The forward dynamics conserves energy (RK4 of the free chain under gravity).
//! * The operational space (eqs. 2–4, 7): the commanded tip acceleration whatever the
//!   null-space torque, `J M⁻¹ Γ_N = 0`, `N² = N`.
//!
//! Errors are relative as `‖Δ‖ / max(‖ref‖, 1)` (AGREEMENTS, point 10).

use nalgebra::{DMatrix, DVector, Point2, Vector2};
use trajred::model::arm::{Link, Robot};
use trajred::model::chain::{Chain, JointVector};

use crate::common;
use common::Rng;

/// `‖Δ‖ / max(‖ref‖, 1)` over the entries given.
fn rel(a: &[f64], reference: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(reference).map(|(x, y)| (x - y).powi(2)).sum();
    let r: f64 = reference.iter().map(|y| y * y).sum();
    d.sqrt() / r.sqrt().max(1.0)
}

/// A random physical link.
fn link(rng: &mut Rng) -> Link {
    let length = rng.uniform(0.3, 1.5);
    Link {
        length,
        com: rng.uniform(0.0, length),
        mass: rng.uniform(0.1, 2.0),
        inertia: rng.uniform(0.005, 0.2),
        radius: 0.02,
    }
}

fn chain(rng: &mut Rng, n: usize) -> Chain {
    let links: Vec<Link> = (0..n).map(|_| link(rng)).collect();
    Chain::new(Point2::new(rng.signed(), rng.signed()), &links).unwrap()
}

fn state(rng: &mut Rng, n: usize, scale: f64) -> JointVector {
    Chain::joint_vector(&rng.vec(n).iter().map(|x| scale * x).collect::<Vec<_>>())
}

#[test]
fn two_links_equal_the_closed_forms() {
    let mut rng = Rng::new(19);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let robot = Robot {
            links: [link(&mut rng), link(&mut rng)],
            base: Point2::new(rng.signed(), rng.signed()),
        };
        let c = Chain::from_robot(&robot);
        let (q2, qd2) = (
            Vector2::new(3.0 * rng.signed(), 3.0 * rng.signed()),
            Vector2::new(5.0 * rng.signed(), 5.0 * rng.signed()),
        );
        let tau2 = Vector2::new(10.0 * rng.signed(), 10.0 * rng.signed());
        let (q, qd, tau) = (
            Chain::joint_vector(q2.as_slice()),
            Chain::joint_vector(qd2.as_slice()),
            Chain::joint_vector(tau2.as_slice()),
        );
        let g = 9.81;
        let m = c.mass_matrix(&q);
        let checks = [
            rel(
                &[c.tip(&q).x, c.tip(&q).y],
                robot.tip(&q2).coords.as_slice(),
            ),
            rel(
                c.pose(&q).points[1].coords.as_slice(),
                robot.elbow(&q2).coords.as_slice(),
            ),
            rel(
                &m.fixed_view::<2, 2>(0, 0)
                    .iter()
                    .copied()
                    .collect::<Vec<_>>(),
                robot.mass_matrix(&q2).as_slice(),
            ),
            rel(
                &c.bias(&q, &qd).as_slice()[..2],
                robot.bias(&q2, &qd2).as_slice(),
            ),
            rel(
                &c.gravity(&q, g).as_slice()[..2],
                robot.gravity(&q2, g).as_slice(),
            ),
            rel(
                &c.forward_dynamics(&q, &qd, &tau, g).as_slice()[..2],
                robot.forward_dynamics(&q2, &qd2, &tau2, g).as_slice(),
            ),
            rel(
                &c.jacobian(&q)
                    .fixed_view::<2, 2>(0, 0)
                    .iter()
                    .copied()
                    .collect::<Vec<_>>(),
                robot.jacobian(&q2).as_slice(),
            ),
            rel(
                c.jacobian_dot_qdot(&q, &qd).as_slice(),
                robot.jacobian_dot_qdot(&q2, &qd2).as_slice(),
            ),
        ];
        for (k, e) in checks.iter().enumerate() {
            assert!(*e < 1e-12, "check {k}: {e:e}");
            worst = worst.max(*e);
        }
        // Nothing leaks into the inactive entries.
        assert!(m
            .iter()
            .enumerate()
            .all(|(i, x)| (i % 6 < 2 && i / 6 < 2) || *x == 0.0));
        let nu = Vector2::new(rng.signed(), rng.signed());
        if let Some(want) = robot.operational_space_torque(&q2, &qd2, &nu, g) {
            let got = c
                .operational_space_torque(&q, &qd, &nu, &JointVector::zeros(), g)
                .unwrap();
            let e = rel(&got.as_slice()[..2], want.as_slice());
            assert!(e < 1e-9, "operational space torque {e:e}");
            let ops = c.operational_space(&q, &qd, g).unwrap();
            assert!(ops.projector.amax() < 1e-9, "N = 0 for n = m");
        }
    }
    println!("two links: worst relative difference {worst:e}");
}

/// The Lagrangian oracle: `M` from the kinetic energy of the centres of mass.
fn oracle_mass_matrix(c: &Chain, q: &JointVector) -> DMatrix<f64> {
    let n = c.n();
    let pose = c.pose(q);
    let mut m = DMatrix::zeros(n, n);
    for (i, l) in c.links().iter().enumerate() {
        let jc = c.point_jacobian_at(&pose, i, &c.center_of_mass(&pose, i));
        for a in 0..n {
            for b in 0..n {
                let w = if a <= i && b <= i { l.inertia } else { 0.0 };
                m[(a, b)] += l.mass * jc.column(a).dot(&jc.column(b)) + w;
            }
        }
    }
    m
}

fn shifted(q: &JointVector, k: usize, h: f64) -> JointVector {
    let mut out = *q;
    out[k] += h;
    out
}

/// `b_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k`, by central differences.
fn oracle_bias(c: &Chain, q: &JointVector, qd: &JointVector) -> DVector<f64> {
    let (n, h) = (c.n(), 1e-6);
    let dm: Vec<DMatrix<f64>> = (0..n)
        .map(|k| {
            (oracle_mass_matrix(c, &shifted(q, k, h)) - oracle_mass_matrix(c, &shifted(q, k, -h)))
                / (2.0 * h)
        })
        .collect();
    DVector::from_fn(n, |i, _| {
        let mut s = 0.0;
        for j in 0..n {
            for k in 0..n {
                s += (dm[k][(i, j)] - 0.5 * dm[i][(j, k)]) * qd[j] * qd[k];
            }
        }
        s
    })
}

fn potential(c: &Chain, q: &JointVector, g: f64) -> f64 {
    let pose = c.pose(q);
    (0..c.n())
        .map(|i| c.links()[i].mass * g * c.center_of_mass(&pose, i).y)
        .sum()
}

/// `g_i = ∂U/∂q_i`, by central differences.
fn oracle_gravity(c: &Chain, q: &JointVector, g: f64) -> DVector<f64> {
    let h = 1e-6;
    DVector::from_fn(c.n(), |k, _| {
        (potential(c, &shifted(q, k, h), g) - potential(c, &shifted(q, k, -h), g)) / (2.0 * h)
    })
}

#[test]
fn three_to_five_links_equal_the_lagrangian_oracle() {
    let mut rng = Rng::new(1903);
    let mut worst = [0.0f64; 4];
    for n in 3..=5 {
        for trial in 0..30 {
            let c = chain(&mut rng, n);
            let g = if trial % 2 == 0 { 9.81 } else { 0.0 };
            let (q, qd) = (state(&mut rng, n, 3.0), state(&mut rng, n, 4.0));
            let tau = state(&mut rng, n, 10.0);
            let m = c.mass_matrix(&q);
            let m_ref = oracle_mass_matrix(&c, &q);
            let m_got = m.view((0, 0), (n, n)).clone_owned();
            let b_ref = oracle_bias(&c, &q, &qd);
            let g_ref = oracle_gravity(&c, &q, g);
            let qdd_ref = m_ref
                .clone()
                .cholesky()
                .unwrap()
                .solve(&(DVector::from_column_slice(&tau.as_slice()[..n]) - &b_ref - &g_ref));
            let errors = [
                rel(m_got.as_slice(), m_ref.as_slice()),
                rel(&c.bias(&q, &qd).as_slice()[..n], b_ref.as_slice()),
                rel(&c.gravity(&q, g).as_slice()[..n], g_ref.as_slice()),
                rel(
                    &c.forward_dynamics(&q, &qd, &tau, g).as_slice()[..n],
                    qdd_ref.as_slice(),
                ),
            ];
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
        }
    }
    println!(
        "n = 3..5 vs the Lagrangian oracle: M {:.1e}, b {:.1e}, g {:.1e}, qdd {:.1e}",
        worst[0], worst[1], worst[2], worst[3]
    );
    assert!(worst[0] < 1e-12, "M: {:e}", worst[0]);
    for (name, w) in ["b", "g", "qdd"].iter().zip(&worst[1..]) {
        assert!(*w < 1e-7, "{name}: {w:e}");
    }
}

#[test]
fn the_free_chain_conserves_energy() {
    let mut rng = Rng::new(77);
    for n in [3, 4, 5, 6] {
        let c = chain(&mut rng, n);
        let (mut q, mut qd) = (state(&mut rng, n, 2.0), state(&mut rng, n, 2.0));
        let (g, h, zero) = (9.81, 2e-4, JointVector::zeros());
        let e0 = c.energy(&q, &qd, g);
        let f = |q: &JointVector, qd: &JointVector| (*qd, c.forward_dynamics(q, qd, &zero, g));
        for _ in 0..5000 {
            let (k1q, k1v) = f(&q, &qd);
            let (k2q, k2v) = f(&(q + 0.5 * h * k1q), &(qd + 0.5 * h * k1v));
            let (k3q, k3v) = f(&(q + 0.5 * h * k2q), &(qd + 0.5 * h * k2v));
            let (k4q, k4v) = f(&(q + h * k3q), &(qd + h * k3v));
            q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
            qd += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        let drift = (c.energy(&q, &qd, g) - e0).abs() / e0.abs().max(1.0);
        println!("n = {n}: relative energy drift after 1 s of RK4 at 0.2 ms: {drift:.1e}");
        assert!(drift < 1e-8, "n = {n}: {drift:e}");
    }
}

#[test]
fn the_null_space_torque_leaves_the_tip_alone() {
    let mut rng = Rng::new(5);
    for n in 3..=6 {
        for _ in 0..20 {
            let c = chain(&mut rng, n);
            let (q, qd) = (state(&mut rng, n, 3.0), state(&mut rng, n, 3.0));
            let tau = state(&mut rng, n, 20.0);
            let nu = Vector2::new(5.0 * rng.signed(), 5.0 * rng.signed());
            let g = 9.81;
            let Some(ops) = c.operational_space(&q, &qd, g) else {
                continue;
            };
            let gamma = ops.torque(&nu, &tau);
            let qdd = c.forward_dynamics(&q, &qd, &gamma, g);
            let acc = c.jacobian(&q) * qdd + c.jacobian_dot_qdot(&q, &qd);
            assert!(
                (acc - nu).norm() < 1e-8 * nu.norm().max(1.0),
                "{acc} vs {nu}"
            );
            let chol = c.mass_cholesky(&q).unwrap();
            let tip_from_null = c.jacobian(&q) * chol.solve(&ops.null_space_torque(&tau));
            assert!(tip_from_null.norm() < 1e-9 * tau.norm(), "{tip_from_null}");
            let p = ops.projector;
            assert!((p * p - p).amax() < 1e-9, "N² = N");
            // The internal motion is driven: Γ_N is not zero for a redundant chain.
            assert!(ops.null_space_torque(&tau).norm() > 1e-6 * tau.norm());
        }
    }
}
