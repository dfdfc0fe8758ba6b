//! Dense definitions of the lifted operators, as printed in the paper.
//!
//! These form `G` (eq. 13), `H`, `Φ` (eq. 15), `(ΦG)†` (eq. 21) and `Ξ(ΦG)` (eq. 23) as
//! full matrices. They exist as the oracle that tests check the structured O(N) code
//! against at small N, and as the operators of the dense baseline of `trajred bench`
//! (`plan::DensePlanner`). Nothing on the controller's path uses them: their
//! cost is O(N²) memory and O(N²)–O(N³) time.

use crate::model::lifted::LiftedModel;
use crate::model::task::Task;
use nalgebra::DMatrix;

/// The per-step matrices `A` and `B` of eq. (6) for `m` axes.
pub fn step_matrices(h: f64, m: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::identity(2 * m, 2 * m);
    let mut b = DMatrix::zeros(2 * m, m);
    for i in 0..m {
        a[(i, m + i)] = h;
        b[(i, i)] = 0.5 * h * h;
        b[(m + i, i)] = h;
    }
    (a, b)
}

/// Dense `G` (eq. 13, read as in ERRATA): `pN × mN`, block `(j, i)` = `A^{j−i} B` for
/// `i ≤ j` (0-based block rows for `z(1..N)`).
pub fn lifted_g(model: &LiftedModel) -> DMatrix<f64> {
    let (m, p, n) = (model.axes(), model.state_dim(), model.samples());
    let (a, b) = step_matrices(model.sample_time(), m);
    let mut g = DMatrix::zeros(p * n, m * n);
    let mut ak_b = b.clone();
    for k in 0..n {
        for i in 0..n - k {
            let j = i + k;
            g.view_mut((j * p, i * m), (p, m)).copy_from(&ak_b);
        }
        ak_b = &a * ak_b;
    }
    g
}

/// Dense free response `H = [A; A²; …; Aᴺ]`: `pN × p`.
pub fn lifted_h(model: &LiftedModel) -> DMatrix<f64> {
    let (m, p, n) = (model.axes(), model.state_dim(), model.samples());
    let (a, _) = step_matrices(model.sample_time(), m);
    let mut h = DMatrix::zeros(p * n, p);
    let mut ak = a.clone();
    for j in 0..n {
        h.view_mut((j * p, 0), (p, p)).copy_from(&ak);
        ak = &a * ak;
    }
    h
}

/// Dense `Φ` (eq. 15): `pL × pN`, an identity block at each target sample.
pub fn selection(model: &LiftedModel, task: &Task) -> DMatrix<f64> {
    let (p, n) = (model.state_dim(), model.samples());
    let l = task.targets().len();
    let mut phi = DMatrix::zeros(p * l, p * n);
    for (k, t) in task.targets().iter().enumerate() {
        for r in 0..p {
            phi[(k * p + r, (t.sample - 1) * p + r)] = 1.0;
        }
    }
    phi
}

/// Dense right pseudo-inverse `(ΦG)† = (ΦG)ᵀ (ΦG (ΦG)ᵀ)⁻¹` (eq. 21, read as in ERRATA).
pub fn phi_g_pinv(phi_g: &DMatrix<f64>) -> DMatrix<f64> {
    let gram = phi_g * phi_g.transpose();
    let inv = gram
        .cholesky()
        .expect("ΦG has full row rank for a valid task")
        .inverse();
    phi_g.transpose() * inv
}

/// Dense null-space projector `Ξ(ΦG) = I − (ΦG)† ΦG` (eq. 23).
pub fn null_projector(phi_g: &DMatrix<f64>) -> DMatrix<f64> {
    null_projector_with(&phi_g_pinv(phi_g), phi_g)
}

/// Dense `Ξ(ΦG) = I − (ΦG)† ΦG` (eq. 23) from a pseudo-inverse `pinv` = `(ΦG)†` already
/// formed, built in place so that only one `mN × mN` matrix is allocated.
pub fn null_projector_with(pinv: &DMatrix<f64>, phi_g: &DMatrix<f64>) -> DMatrix<f64> {
    let mut xi = pinv * phi_g;
    xi.neg_mut();
    for i in 0..xi.nrows() {
        xi[(i, i)] += 1.0;
    }
    xi
}
