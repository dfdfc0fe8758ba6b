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
//!
//! **The planner's product `Ξ Gᵀ λ`** ([`Decomposition::projected_adjoint`]) needs no
//! forward sweep at all: from a zero start an input `v(i)` reaches the target sample `w`
//! with position `h² (w − i − ½) v(i)` and velocity `h v(i)` (eq. 6 summed), so
//!
//! ```text
//! (ΦG v)_l = [h² ((w_l − ½) S₀(w_l) − S₁(w_l)),  h S₀(w_l)],
//! S₀(w) = Σ_{i<w} v(i),   S₁(w) = Σ_{i<w} i v(i),
//! ```
//!
//! sums that the backward sweep of `Gᵀ λ` accumulates as it produces `v = Gᵀ λ`. With
//! `s = S⁻¹ ΦG v`, `((ΦG)ᵀ s)(i) = Σ_{l: w_l > i} h² (w_l − i − ½) s_x,l + h s_v,l` is
//! linear in `i` between consecutive targets, so the correction is one more pass: two
//! passes in all, O(N + L²).

use crate::model::lifted::LiftedModel;
use crate::model::task::Task;
use nalgebra::{DMatrix, DVector};

fn samples_len(task: &Task) -> usize {
    task.targets().len()
}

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
    /// Scratch of [`Decomposition::projected_adjoint`]: per axis and target, the suffix
    /// sums `Σ_{i ≥ w_l} v(i)` and `Σ_{i ≥ w_l} i v(i)`, then the correction's constant
    /// and slope on the segment that ends at `w_l` (`m·L` entries each).
    suffix0: Vec<f64>,
    suffix1: Vec<f64>,
    offset: Vec<f64>,
    slope: Vec<f64>,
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
            suffix0: vec![0.0; model.axes() * samples_len(task)],
            suffix1: vec![0.0; model.axes() * samples_len(task)],
            offset: vec![0.0; model.axes() * samples_len(task)],
            slope: vec![0.0; model.axes() * samples_len(task)],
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

    /// The number of targets `L`.
    pub fn target_count(&self) -> usize {
        self.samples.len()
    }

    /// The target samples `w_1 < … < w_L` (the state after input `w − 1`).
    pub fn target_samples(&self) -> &[usize] {
        &self.samples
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
            self.least_norm_axis(&mut axis_in, &mut axis_out);
            for (i, v) in axis_in.iter().enumerate() {
                nu[i * m + a] = *v;
            }
        }
        nu
    }

    /// One axis of `(ΦG)† c` (eq. 21, read as in ERRATA) for the `2L` target-space
    /// values in `self.c`, written to `axis_in` (N entries): solved with the Gram
    /// block's inverse, then one step of iterative refinement on the residual.
    fn least_norm_axis(&mut self, axis_in: &mut [f64], axis_out: &mut [f64]) {
        let rhs = self.c.clone();
        self.gram_inv.mul_to(&rhs, &mut self.s_c);
        self.phi_g_transpose_axis(self.s_c.as_slice(), axis_in);
        self.phi_g_axis(axis_in, axis_out);
        for (r, (want, got)) in self.c.iter_mut().zip(rhs.iter().zip(axis_out.iter())) {
            *r = want - got;
        }
        let correction = &self.gram_inv * &self.c;
        self.s_c += correction;
        self.phi_g_transpose_axis(self.s_c.as_slice(), axis_in);
    }

    /// `ν += (ΦG)† c` (eq. 21, read as in ERRATA): adds to the lifted input `nu`
    /// (m·N entries) the least-norm input that moves the target states by `c` (`p·L`
    /// entries, stacked as `z_ref` is, eq. 17). O(N·L) through the Gram block, as
    /// [`Decomposition::tracking_input`]; the point-to-point learning update of the
    /// paper's ref. \[7\] (the run layer's `trials` module).
    pub fn add_range_input(&mut self, c: &[f64], nu: &mut [f64]) {
        let (m, n) = (self.model.axes(), self.model.samples());
        let l_count = self.samples.len();
        let mut axis_in = vec![0.0; n];
        let mut axis_out = vec![0.0; 2 * l_count];
        for a in 0..m {
            for l in 0..l_count {
                self.c[2 * l] = c[l * 2 * m + a];
                self.c[2 * l + 1] = c[l * 2 * m + m + a];
            }
            self.least_norm_axis(&mut axis_in, &mut axis_out);
            for (i, v) in axis_in.iter().enumerate() {
                nu[i * m + a] += *v;
            }
        }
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

    /// `out = Ξ(ΦG) Gᵀ λ` (eqs. 13, 22–23): the adjoint sweep of
    /// [`LiftedModel::adjoint`] and the projection of [`Decomposition::project`] in two
    /// passes instead of four (see the module doc). `lambda` has `p·N` entries, `out`
    /// receives `m·N`. Allocates nothing.
    pub fn projected_adjoint(&mut self, lambda: &[f64], out: &mut [f64]) {
        match self.model.axes() {
            1 => self.projected_adjoint_axes::<1>(lambda, out),
            2 => self.projected_adjoint_axes::<2>(lambda, out),
            3 => self.projected_adjoint_axes::<3>(lambda, out),
            _ => {
                self.model.adjoint(lambda, out);
                self.project(out);
            }
        }
    }

    fn projected_adjoint_axes<const M: usize>(&mut self, lambda: &[f64], out: &mut [f64]) {
        let n = self.model.samples();
        let h = self.model.sample_time();
        let half_h2 = 0.5 * h * h;
        let h2 = h * h;
        let l_count = self.samples.len();
        debug_assert_eq!(lambda.len(), 2 * M * n);
        debug_assert_eq!(out.len(), M * n);
        // Pass 1, backward: v = Gᵀ λ (the co-state sweep of `LiftedModel::adjoint`), with
        // the running sums Σ v(i) and Σ i v(i) recorded where a target's window ends.
        let (mut mx, mut mv) = ([0.0; M], [0.0; M]);
        let (mut t0, mut t1) = ([0.0; M], [0.0; M]);
        let mut l = l_count;
        for (i, (o, lam)) in out
            .chunks_exact_mut(M)
            .zip(lambda.chunks_exact(2 * M))
            .enumerate()
            .rev()
        {
            if l > 0 && i + 1 == self.samples[l - 1] {
                l -= 1;
                for a in 0..M {
                    self.suffix0[a * l_count + l] = t0[a];
                    self.suffix1[a * l_count + l] = t1[a];
                }
            }
            let fi = i as f64;
            for a in 0..M {
                // μ(i) = Aᵀ μ(i+1) + λ(i+1), one addition on each co-state chain.
                mv[a] += h * mx[a] + lam[M + a];
                mx[a] += lam[a];
                let v = half_h2 * mx[a] + h * mv[a];
                o[a] = v;
                t0[a] += v;
                t1[a] += fi * v;
            }
        }
        // c = ΦG v per axis, s = S⁻¹ c, then the correction's constant and slope per
        // segment, accumulated from the last target backwards.
        let k = 2 * l_count;
        for a in 0..M {
            for l in 0..l_count {
                let w = self.samples[l] as f64;
                let s0 = t0[a] - self.suffix0[a * l_count + l];
                let s1 = t1[a] - self.suffix1[a * l_count + l];
                self.c[2 * l] = h2 * ((w - 0.5) * s0 - s1);
                self.c[2 * l + 1] = h * s0;
            }
            for r in 0..k {
                let mut acc = 0.0;
                for col in 0..k {
                    acc += self.gram_inv[(r, col)] * self.c[col];
                }
                self.s_c[r] = acc;
            }
            let (mut offset, mut slope) = (0.0, 0.0);
            for l in (0..l_count).rev() {
                let w = self.samples[l] as f64;
                offset += h2 * (w - 0.5) * self.s_c[2 * l] + h * self.s_c[2 * l + 1];
                slope -= h2 * self.s_c[2 * l];
                self.offset[a * l_count + l] = offset;
                self.slope[a * l_count + l] = slope;
            }
        }
        // Pass 2: v(i) −= ((ΦG)ᵀ s)(i), linear in i on [w_{l−1}, w_l); zero after w_L.
        let mut l = 0;
        for (i, o) in out.chunks_exact_mut(M).enumerate() {
            while l < l_count && i >= self.samples[l] {
                l += 1;
            }
            if l == l_count {
                break;
            }
            let fi = i as f64;
            for (a, v) in o.iter_mut().enumerate() {
                *v -= self.offset[a * l_count + l] + self.slope[a * l_count + l] * fi;
            }
        }
    }
}

/// `Σ_{k<p} (A − k)(B − k)` for `p = min(n, s)`, `A = n − ½`, `B = s − ½`: the free
/// double integrator's `[P G₁ G₁ᵀ Pᵀ](n, s) / h⁴` (a position at sample `n` reached by
/// `h²(n − k − ½)` per unit input `k`, eq. 6 summed).
fn free_position(n: usize, s: usize) -> f64 {
    let p = n.min(s) as f64;
    let (a, b) = (n as f64 - 0.5, s as f64 - 0.5);
    p * a * b - (a + b) * p * (p - 1.0) / 2.0 + (p - 1.0) * p * (2.0 * p - 1.0) / 6.0
}

/// `Σ_{k<p} (s − k − ½)` for `p = min(w, s)`: the velocity at `w` against the position
/// at `s`, `[Φ_v G₁ G₁ᵀ Pᵀ](w, s) / h³`.
fn free_velocity(w: usize, s: usize) -> f64 {
    let p = w.min(s) as f64;
    p * (s as f64 - 0.5) - p * (p - 1.0) / 2.0
}

/// The position kernel of the null space for one task axis,
///
/// ```text
/// k_Ξ(n, s) = [P G₁ Ξ G₁ᵀ Pᵀ](n, s) = k(n, s) − u(n)ᵀ S⁻¹ u(s),
/// k(n, s) = h⁴ Σ_{k<min(n,s)} (n − k − ½)(s − k − ½),   u(n) = ΦG₁ G₁ᵀ Pᵀ e_n,
/// ```
///
/// in closed form (eqs. 6, 22–23): how far the planned position at sample `n` moves
/// per unit of the null-space input `Ξ Gᵀ Pᵀ e_s` pushed at sample `s`. Both axes share
/// it (`G = G₁ ⊗ I_m`). Each entry costs O(L); the table of `u` and `S⁻¹u` is built
/// once, O(N·L²).
#[derive(Clone, Debug)]
pub struct NullSpaceKernel {
    h4: f64,
    width: usize,
    u: Vec<f64>,
    s_u: Vec<f64>,
}

impl NullSpaceKernel {
    /// `k_Ξ(n, s)` for samples `1 ≤ n, s ≤ N`, in m per (m/s²) · s⁴ (that is, s⁴).
    pub fn at(&self, n: usize, s: usize) -> f64 {
        let w = self.width;
        let (un, us) = (&self.u[(n - 1) * w..n * w], &self.s_u[(s - 1) * w..s * w]);
        let correction: f64 = un.iter().zip(us).map(|(a, b)| a * b).sum();
        self.h4 * free_position(n, s) - correction
    }
}

impl Decomposition {
    /// The null space's position kernel ([`NullSpaceKernel`]) of this task. Allocates
    /// its table (`2·N·2L` entries).
    pub fn null_space_kernel(&self) -> NullSpaceKernel {
        let n = self.model.samples();
        let h = self.model.sample_time();
        let width = 2 * self.samples.len();
        let mut u = vec![0.0; n * width];
        let mut s_u = vec![0.0; n * width];
        let (h3, h4) = (h * h * h, h * h * h * h);
        for s in 1..=n {
            let row = &mut u[(s - 1) * width..s * width];
            for (l, &w) in self.samples.iter().enumerate() {
                row[2 * l] = h4 * free_position(w, s);
                row[2 * l + 1] = h3 * free_velocity(w, s);
            }
            for r in 0..width {
                s_u[(s - 1) * width + r] = (0..width)
                    .map(|c| self.gram_inv[(r, c)] * u[(s - 1) * width + c])
                    .sum();
            }
        }
        NullSpaceKernel { h4, width, u, s_u }
    }
}

/// The least-norm input over the remaining horizon (eq. 21 with `ΦG` restricted to the
/// inputs `j … w − 1`, one axis): its first value, in m/s², for a state deviation `dx`
/// (m), `dv` (m/s) from the plan at sample `j` and the next target `k = w − j ≥ 2`
/// samples of `h` (s) ahead. The inputs `u(m) = aₘᵀλ`, `aₘ = [h²(k − m − ½), h]`
/// (eq. 6 summed, from a zero start), with
///
/// ```text
/// S λ = −[dx + k h dv, dv],   S = Σₘ aₘ aₘᵀ = [h⁴(k³/3 − k/12), h³k²/2; h³k²/2, h²k],
/// ```
///
/// take the deviation to zero at `w` exactly; the restricted problem is
/// time-consistent (the rest of a least-norm input is the least-norm input of the
/// rest), so recomputing it each sample from the measured deviation still meets the
/// target. For large `k`, with `τ = kh`: `u ≈ −6dx/τ² − 4dv/τ`. `None` for `k < 2`
/// (one input cannot set both position and velocity).
///
/// ```
/// use trajred::model::redundancy::remaining_range_input;
/// let (h, mut dx, mut dv) = (0.001, 0.004, -0.05);
/// for k in (2..=80).rev() {
///     let u = remaining_range_input(h, k, dx, dv).unwrap();
///     dx += h * dv + 0.5 * h * h * u;
///     dv += h * u;
/// }
/// // one input is left: `−dv/h` zeroes the velocity and, the inputs being
/// // time-consistent, the position with it
/// assert!((dx + 0.5 * h * dv).abs() < 1e-10);
/// ```
pub fn remaining_range_input(h: f64, k: usize, dx: f64, dv: f64) -> Option<f64> {
    if k < 2 {
        return None;
    }
    let kf = k as f64;
    let (h2, h3) = (h * h, h * h * h);
    let s11 = h2 * h2 * (kf * kf * kf / 3.0 - kf / 12.0);
    let s12 = h3 * kf * kf / 2.0;
    let s22 = h2 * kf;
    let det = s11 * s22 - s12 * s12;
    let (r1, r2) = (-(dx + kf * h * dv), -dv);
    let l1 = (s22 * r1 - s12 * r2) / det;
    let l2 = (s11 * r2 - s12 * r1) / det;
    Some(h2 * (kf - 0.5) * l1 + h * l2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::task::Target;

    #[test]
    fn projected_adjoint_equals_adjoint_then_projection() {
        // The crate's seeded SplitMix64, uniform numbers in [−1, 1).
        let mut rng = crate::rng::SplitMix64::new(7);
        for (n, m, windows) in [
            (40, 2, vec![40]),
            (40, 2, vec![3, 17, 30]),
            (25, 1, vec![2, 25]),
            (30, 3, vec![12, 28]),
            (20, 4, vec![20]),
        ] {
            let model = LiftedModel::new(0.01, n, m);
            let targets = windows
                .iter()
                .map(|&w| Target {
                    sample: w,
                    position: (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect(),
                    velocity: (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect(),
                })
                .collect();
            let task = Task::new(n, m, targets).unwrap();
            let mut d = Decomposition::new(model, &task).unwrap();
            let lambda: Vec<f64> = (0..2 * m * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let mut want = vec![0.0; m * n];
            model.adjoint(&lambda, &mut want);
            d.project(&mut want);
            let mut got = vec![0.0; m * n];
            d.projected_adjoint(&lambda, &mut got);
            let scale = want.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for (i, (a, b)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-12 * scale,
                    "n={n} m={m} {windows:?} entry {i}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn null_space_kernel_equals_the_dense_product() {
        // Oracle: the dense G (eq. 13) and Ξ (eq. 23) of `crate::model::dense`.
        use crate::model::dense;
        let mut rng = crate::rng::SplitMix64::new(11);
        for (n, windows) in [(40, vec![40]), (36, vec![5, 20, 36]), (30, vec![12, 29])] {
            let model = LiftedModel::new(0.02, n, 2);
            let targets = windows
                .iter()
                .map(|&w| Target {
                    sample: w,
                    position: vec![rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                    velocity: vec![rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                })
                .collect();
            let task = Task::new(n, 2, targets).unwrap();
            let d = Decomposition::new(model, &task).unwrap();
            let kernel = d.null_space_kernel();
            let g = dense::lifted_g(&model);
            let phi = dense::selection(&model, &task);
            let xi = dense::null_projector(&(&phi * &g));
            let full = &g * &xi * g.transpose();
            let scale = full.amax();
            for a in 1..=n {
                for b in 1..=n {
                    // Row of the x position of sample a, column of sample b; both axes
                    // alike, and no coupling between them.
                    let want = full[(4 * (a - 1), 4 * (b - 1))];
                    let got = kernel.at(a, b);
                    assert!(
                        (got - want).abs() <= 1e-9 * scale,
                        "n={n} {windows:?} ({a}, {b}): {got} vs {want}"
                    );
                    assert!(
                        (full[(4 * (a - 1) + 1, 4 * (b - 1) + 1)] - want).abs() <= 1e-9 * scale
                    );
                    assert!(full[(4 * (a - 1), 4 * (b - 1) + 1)].abs() <= 1e-9 * scale);
                }
            }
        }
    }
}
