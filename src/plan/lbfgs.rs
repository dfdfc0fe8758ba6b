//! The L-BFGS memory of the effort objective ([`crate::plan::planner`]): a ring buffer
//! of curvature pairs `s = Δν_N`, `y = Δ∇Φ` and the two-loop recursion that turns a
//! gradient into a quasi-Newton direction (Nocedal and Wright, *Numerical
//! Optimization*, 2nd ed., algorithm 7.4), with the initial Hessian `H₀ = γI`,
//! `γ = sᵀy/yᵀy` of the newest pair (or a given `γ₀` while the memory is empty).
//!
//! Every buffer is allocated once, in [`Lbfgs::new`]; pushing a pair, taking a
//! direction and resetting allocate nothing.

/// A pair is kept only when `sᵀy > CURVATURE_PAIR_TOLERANCE · |s| |y|` (a relative
/// curvature condition, dimensionless): a pair of nearly orthogonal or negatively
/// curved steps would make `H` indefinite.
pub const CURVATURE_PAIR_TOLERANCE: f64 = 1e-12;

/// The stored pairs, newest at `head − 1` (mod the memory), and the two-loop's scratch.
#[derive(Clone, Debug)]
pub(crate) struct Lbfgs {
    s: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    sy: Vec<f64>,
    alpha: Vec<f64>,
    len: usize,
    head: usize,
    /// `γ₀` of `H₀ = γ₀ I` while no pair is stored (units of `ν_N` per unit of `∇Φ`).
    gamma0: f64,
}

impl Lbfgs {
    /// An empty memory of `memory` pairs of vectors of length `n`, with `H₀ = gamma0·I`
    /// until a pair is stored.
    pub fn new(n: usize, memory: usize, gamma0: f64) -> Self {
        Self {
            s: vec![vec![0.0; n]; memory],
            y: vec![vec![0.0; n]; memory],
            sy: vec![0.0; memory],
            alpha: vec![0.0; memory],
            len: 0,
            head: 0,
            gamma0,
        }
    }

    /// Forgets every pair (the next direction is `−γ₀ g`).
    pub fn reset(&mut self) {
        self.len = 0;
    }

    /// Divides `γ₀` by `factor` (the objective's curvature grew by about that much).
    pub fn shrink_initial(&mut self, factor: f64) {
        self.gamma0 /= factor;
    }

    /// `dir = −H grad` by the two-loop recursion over the stored pairs.
    pub fn direction(&mut self, grad: &[f64], dir: &mut [f64]) {
        dir.copy_from_slice(grad);
        let m = self.s.len();
        for k in 0..self.len {
            let i = (self.head + m - 1 - k) % m;
            let a = dot(&self.s[i], dir) / self.sy[i];
            self.alpha[i] = a;
            dir.iter_mut()
                .zip(&self.y[i])
                .for_each(|(d, y)| *d -= a * y);
        }
        let gamma = if self.len > 0 {
            let i = (self.head + m - 1) % m;
            self.sy[i] / dot(&self.y[i], &self.y[i])
        } else {
            self.gamma0
        };
        dir.iter_mut().for_each(|d| *d *= gamma);
        for k in (0..self.len).rev() {
            let i = (self.head + m - 1 - k) % m;
            let b = dot(&self.y[i], dir) / self.sy[i];
            let a = self.alpha[i];
            dir.iter_mut()
                .zip(&self.s[i])
                .for_each(|(d, s)| *d += (a - b) * s);
        }
        dir.iter_mut().for_each(|d| *d = -*d);
    }

    /// Stores the pair of a step `t·dir` that moved the gradient from `grad` to
    /// `grad_new`: `s = t·dir`, `y = grad_new − grad`, kept (the oldest pair dropped when
    /// the memory is full) when it meets [`CURVATURE_PAIR_TOLERANCE`].
    pub fn push(&mut self, t: f64, dir: &[f64], grad_new: &[f64], grad: &[f64]) {
        let m = self.s.len();
        let i = self.head;
        for ((s, y), (d, (g1, g0))) in self.s[i]
            .iter_mut()
            .zip(self.y[i].iter_mut())
            .zip(dir.iter().zip(grad_new.iter().zip(grad)))
        {
            *s = t * d;
            *y = g1 - g0;
        }
        let sy = dot(&self.s[i], &self.y[i]);
        if sy
            > CURVATURE_PAIR_TOLERANCE
                * dot(&self.y[i], &self.y[i]).sqrt()
                * dot(&self.s[i], &self.s[i]).sqrt()
        {
            self.sy[i] = sy;
            self.head = (self.head + 1) % m;
            self.len = (self.len + 1).min(m);
        }
    }
}

/// `aᵀb` with eight independent partial sums (a sequential sum waits on every add's
/// latency; this one lets the adds overlap), in a fixed order, so deterministic.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a quadratic `½xᵀAx` with `A` diagonal, pairs from exact steps make the
    /// direction at `x` approach the Newton step `−x` (`H → A⁻¹` on the pairs' span).
    #[test]
    fn direction_on_a_quadratic_is_the_newton_step() {
        let a = [1.0, 2.0, 4.0];
        let mut memory = Lbfgs::new(3, 4, 1.0);
        let mut dir = [0.0; 3];
        memory.direction(&[1.0, 2.0, 4.0], &mut dir);
        assert_eq!(dir, [-1.0, -2.0, -4.0]);
        // Unit steps along each axis: y = A s.
        for k in 0..3 {
            let mut step = [0.0; 3];
            step[k] = 1.0;
            let mut grad_new = [0.0; 3];
            grad_new[k] = a[k];
            memory.push(1.0, &step, &grad_new, &[0.0; 3]);
        }
        let x = [0.5, -1.0, 2.0];
        let g: Vec<f64> = x.iter().zip(&a).map(|(x, a)| a * x).collect();
        memory.direction(&g, &mut dir);
        for (d, x) in dir.iter().zip(&x) {
            assert!((d + x).abs() < 1e-12, "{d} against {}", -x);
        }
        memory.reset();
        memory.direction(&g, &mut dir);
        assert_eq!(dir, [-0.5, 2.0, -8.0]);
    }

    /// A pair without positive curvature is not stored.
    #[test]
    fn a_pair_of_negative_curvature_is_dropped() {
        let mut memory = Lbfgs::new(2, 2, 0.5);
        memory.push(1.0, &[1.0, 0.0], &[-1.0, 0.0], &[0.0, 0.0]);
        let mut dir = [0.0; 2];
        memory.direction(&[2.0, 2.0], &mut dir);
        assert_eq!(dir, [-1.0, -1.0]);
    }
}
