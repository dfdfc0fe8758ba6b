//! The null-space kernel of constraints that read the planned velocity and input as
//! well as the position: the regime constraints ([`crate::plan::regime`]) in the
//! active-set SQP ([`super`]).
//!
//! Per task axis, a constraint at sample `n` reads the input sequence `ν(0..N)` through
//! three functionals (eq. 6 summed, the ZOH double integrator from a zero start):
//!
//! ```text
//! P_n(i) = h²(n − i − ½)·[i < n]   (the position x(n)),
//! V_n(i) = h·[i < n]               (the velocity ẋ(n)),
//! U_n(i) = [i = n]                 (the input ν(n) held from sample n).
//! ```
//!
//! The null space's kernel of two of them is `k_Ξ(X_n, Y_s) = ⟨X_n, Y_s⟩ − u_X(n)ᵀ S⁻¹
//! u_Y(s)` with `u_X(n) = Φ X_n` (eqs. 22–23: `Φ` the targets' position and velocity
//! rows, `S = ΦΦᵀ`), every free product `⟨X_n, Y_s⟩` in closed form. `k_Ξ(P_n, P_s)` is
//! [`NullSpaceKernel`]'s. Each entry costs O(L); the tables of `u` and `S⁻¹u` are built
//! once (`3·(N + 1)·2L` entries each).
//!
//! [`NullSpaceKernel`]: crate::model::redundancy::NullSpaceKernel

use crate::model::redundancy::{free_position, free_velocity};
use nalgebra::DMatrix;

/// Which of a sample's quantities a functional reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Reads {
    /// The position `x(n)`.
    Position = 0,
    /// The velocity `ẋ(n)`.
    Velocity = 1,
    /// The input `ν(n)`.
    Input = 2,
}

/// The three functionals, in table order.
pub(crate) const READS: [Reads; 3] = [Reads::Position, Reads::Velocity, Reads::Input];

/// [`k_Ξ`](self) of position, velocity and input functionals for one task.
#[derive(Clone, Debug)]
pub(crate) struct StateKernel {
    h: f64,
    samples: usize,
    width: usize,
    /// `u_X(n)`, entry `((X·(N + 1) + n)·2L + r)`.
    u: Vec<f64>,
    /// `S⁻¹ u_X(n)`, same layout.
    s_u: Vec<f64>,
}

/// `⟨X_n, Y_s⟩` of the free double integrator with `N` inputs, sample time `h` (s).
fn free(h: f64, samples: usize, (x, n): (Reads, usize), (y, s): (Reads, usize)) -> f64 {
    use Reads::*;
    let below = |a: usize, b: usize| a < b;
    match (x, y) {
        (Position, Position) => h.powi(4) * free_position(n, s),
        (Position, Velocity) => h.powi(3) * free_velocity(s, n),
        (Velocity, Position) => h.powi(3) * free_velocity(n, s),
        (Velocity, Velocity) => h * h * n.min(s) as f64,
        (Position, Input) | (Input, Position) => {
            let (p, i) = if x == Position { (n, s) } else { (s, n) };
            if below(i, p) && i < samples {
                h * h * (p as f64 - i as f64 - 0.5)
            } else {
                0.0
            }
        }
        (Velocity, Input) | (Input, Velocity) => {
            let (v, i) = if x == Velocity { (n, s) } else { (s, n) };
            if below(i, v) && i < samples {
                h
            } else {
                0.0
            }
        }
        (Input, Input) => {
            if n == s && n < samples {
                1.0
            } else {
                0.0
            }
        }
    }
}

impl StateKernel {
    /// The kernel for `samples` inputs of `h` (s) and targets at `targets` (the state
    /// after input `w − 1`); `None` when `S` is not positive definite. Allocates its
    /// tables.
    pub fn new(h: f64, samples: usize, targets: &[usize]) -> Option<Self> {
        let width = 2 * targets.len();
        let rows = |(r, n): (usize, usize)| {
            let w = targets[r / 2];
            let own = if r % 2 == 0 {
                Reads::Position
            } else {
                Reads::Velocity
            };
            (own, w, n)
        };
        let mut gram = DMatrix::zeros(width, width);
        for r in 0..width {
            for c in 0..width {
                let (x, w, _) = rows((r, 0));
                let (y, v, _) = rows((c, 0));
                gram[(r, c)] = free(h, samples, (x, w), (y, v));
            }
        }
        let gram_inv = gram.cholesky()?.inverse();
        let per = (samples + 1) * width;
        let mut u = vec![0.0; 3 * per];
        let mut s_u = vec![0.0; 3 * per];
        for (k, &reads) in READS.iter().enumerate() {
            for n in 0..=samples {
                let at = k * per + n * width;
                for r in 0..width {
                    let (x, w, _) = rows((r, n));
                    u[at + r] = free(h, samples, (x, w), (reads, n));
                }
                for r in 0..width {
                    s_u[at + r] = (0..width).map(|c| gram_inv[(r, c)] * u[at + c]).sum();
                }
            }
        }
        Some(Self {
            h,
            samples,
            width,
            u,
            s_u,
        })
    }

    /// `k_Ξ(X_n, Y_s)` for samples `0 ≤ n, s ≤ N` (units of the two functionals'
    /// product: s⁴ for two positions, s² for two inputs' …).
    pub fn at(&self, (x, n): (Reads, usize), (y, s): (Reads, usize)) -> f64 {
        let (w, per) = (self.width, (self.samples + 1) * self.width);
        let a = x as usize * per + n * w;
        let b = y as usize * per + s * w;
        let correction: f64 = self.u[a..a + w]
            .iter()
            .zip(&self.s_u[b..b + w])
            .map(|(p, q)| p * q)
            .sum();
        free(self.h, self.samples, (x, n), (y, s)) - correction
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lifted::LiftedModel;
    use crate::model::redundancy::Decomposition;
    use crate::model::task::{Target, Task};

    /// The functional `X_n` as an input vector of one axis.
    fn functional(h: f64, samples: usize, (x, n): (Reads, usize)) -> Vec<f64> {
        (0..samples)
            .map(|i| match x {
                Reads::Position if i < n => h * h * (n as f64 - i as f64 - 0.5),
                Reads::Velocity if i < n => h,
                Reads::Input if i == n => 1.0,
                _ => 0.0,
            })
            .collect()
    }

    /// Every entry agrees with `X_nᵀ Ξ Y_s` through the decomposition's own projection.
    #[test]
    fn kernel_matches_the_projection() {
        let (h, samples) = (0.01, 30);
        let targets = [12, 30];
        let task = Task::new(
            samples,
            1,
            targets
                .iter()
                .map(|&w| Target {
                    sample: w,
                    position: vec![0.0],
                    velocity: vec![0.0],
                })
                .collect(),
        )
        .unwrap();
        let mut d = Decomposition::new(LiftedModel::new(h, samples, 1), &task).unwrap();
        let k = StateKernel::new(h, samples, &targets).unwrap();
        for &x in &READS {
            for &y in &READS {
                for n in [0, 1, 5, 12, 13, 29, 30] {
                    for s in [0, 3, 11, 12, 20, 29, 30] {
                        let mut a = functional(h, samples, (x, n));
                        let b = functional(h, samples, (y, s));
                        let norm = |v: &[f64]| v.iter().map(|p| p * p).sum::<f64>().sqrt();
                        let scale = norm(&a) * norm(&b);
                        d.project(&mut a);
                        let dense: f64 = a.iter().zip(&b).map(|(p, q)| p * q).sum();
                        let got = k.at((x, n), (y, s));
                        assert!(
                            (dense - got).abs() <= 1e-9 * scale,
                            "{x:?}{n} {y:?}{s}: {got} against {dense}"
                        );
                    }
                }
            }
        }
    }
}
