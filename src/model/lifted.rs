//! The lifted model of the task-space double integrator (eqs. 5–6, 9–13).
//!
//! Under perfect operational space control (eq. 4) each task axis obeys
//! `d/dt x = ẋ`, `d/dt ẋ = ν` (eq. 5, read as in ERRATA). Its exact zero-order-hold
//! discretisation at the sample time `h` is (eq. 6)
//!
//! ```text
//! z(j+1) = A z(j) + B ν(j),   A = [[I, hI], [0, I]],   B = [[h²/2 I], [h I]],
//! ```
//!
//! with `z = [x; ẋ] ∈ ℝᵖ`, `p = 2m`. Stacking `ν(0..N−1)` into `ν_T ∈ ℝ^{mN}` and
//! `z(1..N)` into `z_T ∈ ℝ^{pN}` gives `z_T = G ν_T + H z(0)` (eqs. 12–13, read as in
//! ERRATA): `G` is block lower-triangular Toeplitz with blocks `A^{j−1−i} B`, and
//! `H = [A; A²; …; Aᴺ]`.
//!
//! Neither `G` nor `H` is ever formed: [`LiftedModel::forward`] applies `G ν + H z(0)` as
//! a forward simulation and [`LiftedModel::adjoint`] applies `Gᵀ λ` as a backward sweep,
//! both O(N). The dense matrices live in [`crate::model::dense`], as test oracles only.
//!
//! Layout: `ν_T[i·m + a]` is axis `a` of `ν(i)`; `z_T[(j−1)·p + a]` is position axis `a`
//! of `z(j)` and `z_T[(j−1)·p + m + a]` its velocity.

/// The lifted double integrator over a horizon of `N` samples of `h` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftedModel {
    h: f64,
    samples: usize,
    axes: usize,
}

impl LiftedModel {
    /// A lifted model with sample time `h` (s), `samples` = N inputs `ν(0..N−1)` and
    /// `axes` = m task axes.
    ///
    /// ```
    /// use trajred::model::lifted::LiftedModel;
    /// let model = LiftedModel::new(0.1, 3, 1);
    /// // One unit input at sample 0, none after: x(3) = h²/2 + 2h·h = 0.025 m.
    /// let mut z = vec![0.0; 6];
    /// model.forward(&[1.0, 0.0, 0.0], &[0.0, 0.0], &mut z);
    /// assert!((z[4] - 0.025).abs() < 1e-15);
    /// assert!((z[5] - 0.1).abs() < 1e-15);
    /// ```
    pub fn new(h: f64, samples: usize, axes: usize) -> Self {
        Self { h, samples, axes }
    }

    /// The sample time `h`, in s.
    pub fn sample_time(&self) -> f64 {
        self.h
    }

    /// The number of samples `N`.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The number of task axes `m`.
    pub fn axes(&self) -> usize {
        self.axes
    }

    /// The state dimension `p = 2m`.
    pub fn state_dim(&self) -> usize {
        2 * self.axes
    }

    /// Length of a lifted input `ν_T`: `m·N`.
    pub fn input_len(&self) -> usize {
        self.axes * self.samples
    }

    /// Length of a lifted output `z_T`: `p·N`.
    pub fn output_len(&self) -> usize {
        self.state_dim() * self.samples
    }

    /// `z = G ν + H z0` (eqs. 9, 12): a forward simulation of eq. (6), O(N).
    ///
    /// `nu` has `m·N` entries, `z0 = [x(0); ẋ(0)]` has `p`, `z` receives `p·N`.
    pub fn forward(&self, nu: &[f64], z0: &[f64], z: &mut [f64]) {
        let (m, p, h) = (self.axes, self.state_dim(), self.h);
        debug_assert_eq!(nu.len(), self.input_len());
        debug_assert_eq!(z.len(), self.output_len());
        let half_h2 = 0.5 * h * h;
        for a in 0..m {
            let (mut x, mut v) = (z0[a], z0[m + a]);
            for i in 0..self.samples {
                let u = nu[i * m + a];
                x += h * v + half_h2 * u;
                v += h * u;
                z[i * p + a] = x;
                z[i * p + m + a] = v;
            }
        }
    }

    /// `out = Gᵀ λ`: the adjoint of [`LiftedModel::forward`] (with `z0 = 0`) as a
    /// backward sweep of the co-state `μ(i) = Aᵀ μ(i+1) + λ(i+1)`, `out(i) = Bᵀ μ(i)`, O(N).
    ///
    /// `lambda` has `p·N` entries (one per entry of `z(1..N)`), `out` receives `m·N`.
    pub fn adjoint(&self, lambda: &[f64], out: &mut [f64]) {
        let (m, p, h) = (self.axes, self.state_dim(), self.h);
        debug_assert_eq!(lambda.len(), self.output_len());
        debug_assert_eq!(out.len(), self.input_len());
        let half_h2 = 0.5 * h * h;
        for a in 0..m {
            let (mut mx, mut mv) = (0.0, 0.0);
            for i in (0..self.samples).rev() {
                // μ(i) = Aᵀ μ(i+1) + λ(i+1), with Aᵀ = [[1, 0], [h, 1]] per axis.
                mv += h * mx;
                mx += lambda[i * p + a];
                mv += lambda[i * p + m + a];
                out[i * m + a] = half_h2 * mx + h * mv;
            }
        }
    }
}
