//! The structured O(N) operators against their dense definitions (the oracle in
//! `trajred::model::dense`), and the algebraic properties of the null-space projector.

use nalgebra::{DMatrix, DVector};
use trajred::model::dense;
use trajred::model::lifted::LiftedModel;
use trajred::model::redundancy::Decomposition;
use trajred::model::task::{Target, Task};

use crate::common;
use common::Rng;

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n.max(f64::MIN_POSITIVE)
}

/// Tasks used throughout: a final at-rest target, plus via points.
fn tasks(n: usize, rng: &mut Rng) -> Vec<Task> {
    let mut out = Vec::new();
    let at = |sample, rng: &mut Rng| Target {
        sample,
        position: rng.vec(2),
        velocity: rng.vec(2),
    };
    out.push(
        Task::new(
            n,
            2,
            vec![Target {
                sample: n,
                position: vec![0.25, 0.0],
                velocity: vec![0.0, 0.0],
            }],
        )
        .unwrap(),
    );
    out.push(Task::new(n, 2, vec![at(n / 3, rng), at(n / 2 + 1, rng), at(n, rng)]).unwrap());
    out.push(Task::new(n, 2, vec![at(2, rng), at(4, rng), at(n - 3, rng)]).unwrap());
    out
}

#[test]
fn forward_and_adjoint_equal_dense_g_and_h() {
    let mut rng = Rng::new(1);
    for &(n, m) in &[(5usize, 1usize), (17, 2), (40, 2), (33, 3)] {
        let model = LiftedModel::new(0.013, n, m);
        let g = dense::lifted_g(&model);
        let hm = dense::lifted_h(&model);
        let nu = rng.vec(m * n);
        let z0 = rng.vec(2 * m);
        let mut z = vec![0.0; 2 * m * n];
        model.forward(&nu, &z0, &mut z);
        let want = &g * DVector::from_vec(nu.clone()) + &hm * DVector::from_vec(z0.clone());
        assert!(rel(&z, want.as_slice()) < 1e-12, "forward n={n} m={m}");

        let lambda = rng.vec(2 * m * n);
        let mut out = vec![0.0; m * n];
        model.adjoint(&lambda, &mut out);
        let want = g.transpose() * DVector::from_vec(lambda);
        assert!(rel(&out, want.as_slice()) < 1e-12, "adjoint n={n} m={m}");
    }
}

#[test]
fn tracking_input_and_projector_equal_dense_definitions() {
    let mut rng = Rng::new(2);
    for &n in &[12usize, 25, 40] {
        let model = LiftedModel::new(0.015, n, 2);
        let g = dense::lifted_g(&model);
        let hm = dense::lifted_h(&model);
        for task in tasks(n, &mut rng) {
            let phi = dense::selection(&model, &task);
            let phi_g = &phi * &g;
            let pinv = dense::phi_g_pinv(&phi_g);
            let xi = dense::null_projector(&phi_g);
            let mut dec = Decomposition::new(model, &task).unwrap();

            // ν_R* = (ΦG)† (z_ref − ΦH z0), eq. (21).
            let z0 = rng.vec(4);
            let z_ref = DVector::from_vec(task.reference());
            let free = &phi * &hm * DVector::from_vec(z0.clone());
            let want = &pinv * (&z_ref - free);
            let nu_r = dec.tracking_input(&task, &z0);
            assert!(rel(&nu_r, want.as_slice()) < 1e-12, "ν_R* n={n}");

            // It meets the targets exactly: Φ(Gν + Hz0) = z_ref.
            let mut z = vec![0.0; model.output_len()];
            model.forward(&nu_r, &z0, &mut z);
            let reached = &phi * DVector::from_vec(z);
            let scale = z_ref.norm().max(1.0);
            assert!((reached - &z_ref).norm() / scale < 1e-12, "targets n={n}");

            // Ξ v against the dense projector.
            let v = rng.vec(model.input_len());
            let want = &xi * DVector::from_vec(v.clone());
            let mut got = v.clone();
            dec.project(&mut got);
            assert!(rel(&got, want.as_slice()) < 1e-12, "Ξv n={n}");

            // The structured ΦG agrees with the dense one.
            let want = &phi_g * DVector::from_vec(v.clone());
            assert!(rel(&dec.target_states(&v), want.as_slice()) < 1e-12);
        }
    }
}

#[test]
fn projector_is_symmetric_idempotent_and_annihilated_by_phi_g() {
    let mut rng = Rng::new(3);
    let n = 30;
    let model = LiftedModel::new(0.02, n, 2);
    let g = dense::lifted_g(&model);
    for task in tasks(n, &mut rng) {
        let mut dec = Decomposition::new(model, &task).unwrap();
        // Assemble Ξ column by column from the structured operator.
        let k = model.input_len();
        let mut xi = DMatrix::zeros(k, k);
        for c in 0..k {
            let mut e = vec![0.0; k];
            e[c] = 1.0;
            dec.project(&mut e);
            xi.set_column(c, &DVector::from_vec(e));
        }
        let phi_g = dense::selection(&model, &task) * &g;
        let norm = xi.norm();
        assert!((&xi * &xi - &xi).norm() / norm < 1e-12, "Ξ² = Ξ");
        assert!((xi.transpose() - &xi).norm() / norm < 1e-12, "Ξᵀ = Ξ");
        assert!((&phi_g * &xi).norm() / phi_g.norm() < 1e-12, "ΦGΞ = 0");
        // rank(Ξ) = mN − pL (eq. 23): its trace, since it is a projector.
        let rank = k - 4 * task.targets().len();
        assert!((xi.trace() - rank as f64).abs() < 1e-9);
    }
}

#[test]
fn tasks_without_redundancy_are_rejected_with_the_offending_target() {
    let t = |sample| Target {
        sample,
        position: vec![0.0, 0.0],
        velocity: vec![0.0, 0.0],
    };
    let err = Task::new(50, 2, vec![t(1)]).unwrap_err().to_string();
    assert!(err.contains("target 0") && err.contains("start"), "{err}");
    let err = Task::new(50, 2, vec![t(10), t(11)])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("target 1") && err.contains("target 0"),
        "{err}"
    );
    let err = Task::new(50, 2, vec![t(51)]).unwrap_err().to_string();
    assert!(err.contains("outside"), "{err}");
    assert!(Task::new(50, 2, vec![t(2), t(4), t(50)]).is_ok());
}
