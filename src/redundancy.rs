//! Tracking-relevant input and null space (eqs. 18–23).
//!
//! With `ΦG` the map from the lifted input to the target states, the input that meets
//! the targets with the least norm is (eq. 21, read as in ERRATA)
//!
//! ```text
//! ν_R* = (ΦG)ᵀ S⁻¹ (z_ref − Φ H z(0)),     S = ΦG (ΦG)ᵀ  (the Gram matrix),
//! ```
//!
//! and the projector onto the inputs that cannot disturb the targets is
//! `Ξ(ΦG) = I − (ΦG)ᵀ S⁻¹ ΦG` (eqs. 22–23), so `Ξ v = v − (ΦG)ᵀ S⁻¹ (ΦG v)`.
//!
//! Because `G = G₁ ⊗ I_m` acts on each task axis alike, `S` is block diagonal with one
//! `2L × 2L` block shared by all axes. `ΦG v` is a forward sweep that reads the state at
//! the target samples and `(ΦG)ᵀ c` a backward sweep whose co-state jumps at them, so
//! every product here costs O(N·L) time and no N×N matrix is formed.

use crate::lifted::LiftedModel;
use crate::task::Task;
use nalgebra::{DMatrix, DVector};

/// The range/null-space split of the lifted input for one task (eqs. 21–23).
#[derive(Clone, Debug)]
pub struct Decomposition {
    model: LiftedModel,
    /// Target samples `w_1 < … < w_L`.
    samples: Vec<usize>,
    /// Inverse of the per-axis Gram block `S = ΦG (ΦG)ᵀ`, ordered `[x(w_1), ẋ(w_1), …]`.
    gram_inv: DMatrix<f64>,
    /// Scratch: one axis of `ΦG v`, `2L` entries.
    c: DVector<f64>,
    /// Scratch: `S⁻¹ c`, `2L` entries.
    s_c: DVector<f64>,
}

impl Decomposition {
    /// Builds the Gram block for the task's target samples, O(N·L²) once.
    ///
    /// Returns `None` when `S` is not positive definite, which a [`Task`] that passed its
    /// own checks cannot cause.
    pub fn new(model: LiftedModel, task: &Task) -> Option<Self> {
        let samples: Vec<usize> = task.targets().iter().map(|t| t.sample).collect();
        let k = 2 * samples.len();
        let mut out = Self {
            model,
            samples,
            gram_inv: DMatrix::zeros(k, k),
            c: DVector::zeros(k),
            s_c: DVector::zeros(k),
        };
        let n = model.samples();
        let mut gram = DMatrix::zeros(k, k);
        let mut e = vec![0.0; k];
        let mut col = vec![0.0; n];
        let mut row = vec![0.0; k];
        for j in 0..k {
            e.iter_mut().for_each(|v| *v = 0.0);
            e[j] = 1.0;
            out.phi_g_transpose_axis(&e, &mut col);
            out.phi_g_axis(&col, &mut row);
            for (i, v) in row.iter().enumerate() {
                gram[(i, j)] = *v;
            }
        }
        out.gram_inv = gram.cholesky()?.inverse();
        Some(out)
    }

    /// The lifted model this split belongs to.
    pub fn model(&self) -> &LiftedModel {
        &self.model
    }

    /// One axis of `ΦG v` for a scalar input sequence `v` (N entries): `out[2l]` is the
    /// position and `out[2l+1]` the velocity at `w_l`, from a zero start.
    fn phi_g_axis(&self, v: &[f64], out: &mut [f64]) {
        let h = self.model.sample_time();
        let half_h2 = 0.5 * h * h;
        let (mut x, mut xd) = (0.0, 0.0);
        let mut l = 0;
        for (i, u) in v.iter().enumerate() {
            x += h * xd + half_h2 * u;
            xd += h * u;
            if l < self.samples.len() && i + 1 == self.samples[l] {
                out[2 * l] = x;
                out[2 * l + 1] = xd;
                l += 1;
            }
        }
    }

    /// One axis of `(ΦG)ᵀ c` (`c` has `2L` entries), written to `out` (N entries).
    fn phi_g_transpose_axis(&self, c: &[f64], out: &mut [f64]) {
        let h = self.model.sample_time();
        let half_h2 = 0.5 * h * h;
        let (mut mx, mut mv) = (0.0, 0.0);
        let mut l = self.samples.len();
        for i in (0..out.len()).rev() {
            mv += h * mx;
            if l > 0 && i + 1 == self.samples[l - 1] {
                l -= 1;
                mx += c[2 * l];
                mv += c[2 * l + 1];
            }
            out[i] = half_h2 * mx + h * mv;
        }
    }

    /// `ν_R*` (eq. 21): the least-norm lifted input (m·N entries) that takes the start
    /// state `z0 = [x(0); ẋ(0)]` through every target of `task`.
    pub fn tracking_input(&mut self, task: &Task, z0: &[f64]) -> Vec<f64> {
        let (m, n, h) = (
            self.model.axes(),
            self.model.samples(),
            self.model.sample_time(),
        );
        let mut nu = vec![0.0; m * n];
        let mut axis_in = vec![0.0; n];
        let mut axis_out = vec![0.0; 2 * self.samples.len()];
        for a in 0..m {
            // z_ref − Φ H z(0): the free response at w is [x0 + w h v0, v0].
            for (l, t) in task.targets().iter().enumerate() {
                let w = t.sample as f64;
                self.c[2 * l] = t.position[a] - (z0[a] + w * h * z0[m + a]);
                self.c[2 * l + 1] = t.velocity[a] - z0[m + a];
            }
            let rhs = self.c.clone();
            // Solve, then one step of iterative refinement on the residual.
            self.gram_inv.mul_to(&rhs, &mut self.s_c);
            self.phi_g_transpose_axis(self.s_c.as_slice(), &mut axis_in);
            self.phi_g_axis(&axis_in, &mut axis_out);
            for (r, (want, got)) in self.c.iter_mut().zip(rhs.iter().zip(&axis_out)) {
                *r = want - got;
            }
            let correction = &self.gram_inv * &self.c;
            self.s_c += correction;
            self.phi_g_transpose_axis(self.s_c.as_slice(), &mut axis_in);
            for (i, v) in axis_in.iter().enumerate() {
                nu[i * m + a] = *v;
            }
        }
        nu
    }

    /// `ΦG ν` for a lifted input: the target states it reaches from a zero start,
    /// stacked as `z_ref` is (`p·L` entries, eq. 16).
    pub fn target_states(&self, nu: &[f64]) -> Vec<f64> {
        let (m, n) = (self.model.axes(), self.model.samples());
        let l = self.samples.len();
        let mut out = vec![0.0; 2 * m * l];
        let mut axis_in = vec![0.0; n];
        let mut axis_out = vec![0.0; 2 * l];
        for a in 0..m {
            for (i, v) in axis_in.iter_mut().enumerate() {
                *v = nu[i * m + a];
            }
            self.phi_g_axis(&axis_in, &mut axis_out);
            for k in 0..l {
                out[k * 2 * m + a] = axis_out[2 * k];
                out[k * 2 * m + m + a] = axis_out[2 * k + 1];
            }
        }
        out
    }

    /// `v ← Ξ(ΦG) v` (eqs. 22–23) in place, O(N·L), without allocating.
    pub fn project(&mut self, v: &mut [f64]) {
        let (m, n) = (self.model.axes(), self.model.samples());
        let h = self.model.sample_time();
        let half_h2 = 0.5 * h * h;
        let l_count = self.samples.len();
        for a in 0..m {
            // c = ΦG v (this axis), forward sweep.
            let (mut x, mut xd) = (0.0, 0.0);
            let mut l = 0;
            for i in 0..n {
                let u = v[i * m + a];
                x += h * xd + half_h2 * u;
                xd += h * u;
                if l < l_count && i + 1 == self.samples[l] {
                    self.c[2 * l] = x;
                    self.c[2 * l + 1] = xd;
                    l += 1;
                }
            }
            self.gram_inv.mul_to(&self.c, &mut self.s_c);
            // v −= (ΦG)ᵀ S⁻¹ c, backward sweep.
            let (mut mx, mut mv) = (0.0, 0.0);
            let mut l = l_count;
            for i in (0..n).rev() {
                mv += h * mx;
                if l > 0 && i + 1 == self.samples[l - 1] {
                    l -= 1;
                    mx += self.s_c[2 * l];
                    mv += self.s_c[2 * l + 1];
                }
                v[i * m + a] -= half_h2 * mx + h * mv;
            }
        }
    }
}
