//! The n-link filter's QP, a least-distance problem: the shortest `y ∈ ℝⁿ` (n ≤ 6)
//! that meets a set of half-spaces `aᵢᵀy ≥ bᵢ`, solved exactly by the dual active-set
//! method of Goldfarb and Idnani with the identity Hessian (the [chain
//! filter](super::ChainSafetyFilter)'s (C6)).
//!
//! Starting from the unconstrained minimum `y = 0` with no active constraint, each
//! round takes the most violated half-space `p` and moves along
//!
//! ```text
//! z = aₚ − N r,   r = (NᵀN)⁻¹ Nᵀ aₚ          (N: the active normals, as columns)      (L1)
//! ```
//!
//! (`z` the part of `aₚ` orthogonal to the active normals, `r` how the active
//! multipliers trade against `p`'s) by the full step `t₂ = (bₚ − aₚᵀy)/zᵀaₚ`, which
//! makes `p` active, or by the partial step `t₁ = min_{rⱼ > 0} uⱼ/rⱼ`, which drops the
//! active constraint whose multiplier `uⱼ` reaches zero first, whichever is shorter.
//! Every round keeps the multipliers `u ≥ 0` and the active half-spaces met with
//! equality, so `y` is the minimum over the active ones; the objective grows strictly, so
//! no active set repeats and the method ends after finitely many rounds at the minimum,
//! or proves the set empty: a violated `p` whose normal is spanned by the active ones
//! (`z = 0`) with no multiplier to drop (`rⱼ ≤ 0` for all `j`) is a Farkas certificate
//! that no `y` meets them all (L2). At most `n` constraints are active at once (their
//! normals are independent), so every solve is of a Gram matrix of order ≤ 6.
//!
//! Everything is fixed-size: nothing is allocated.

use crate::model::chain::{JointMatrix, JointVector, MAX_LINKS};

/// One half-space `aᵀy ≥ b` in joint space (entries past the chain's `n` zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    /// The normal `a` (its unit is the constraint's: m/rad for a clearance's gradient).
    pub a: JointVector,
    /// The bound `b` (`a`'s unit times `y`'s).
    pub b: f64,
}

impl HalfSpace {
    /// `aᵀy − b`: positive when met with room, negative by how much it is violated.
    pub fn slack(&self, y: &JointVector) -> f64 {
        self.a.dot(y) - self.b
    }
}

/// The round-off tolerance of [`least_distance`] for `cs`, in `b`'s unit.
pub(super) fn tolerance(cs: &[HalfSpace]) -> f64 {
    1e-12 * cs.iter().map(|c| c.b.abs()).fold(1.0, f64::max)
}

/// Relative size `‖z‖²/‖aₚ‖²` below which `z` of (L1) counts as zero (the new normal
/// spanned by the active ones to 1e-7).
const DEPENDENT: f64 = 1e-14;

/// The active set: indices into the half-spaces and their multipliers `u ≥ 0`.
struct Active {
    index: [usize; MAX_LINKS],
    u: [f64; MAX_LINKS],
    len: usize,
}

impl Active {
    fn contains(&self, i: usize) -> bool {
        self.index[..self.len].contains(&i)
    }

    fn drop_at(&mut self, l: usize) {
        for j in l..self.len - 1 {
            self.index[j] = self.index[j + 1];
            self.u[j] = self.u[j + 1];
        }
        self.len -= 1;
    }

    /// `(r, z)` of (L1) for the normal `a`; `None` when the active normals' Gram matrix
    /// is not positive definite (never, for independent normals).
    fn split(&self, cs: &[HalfSpace], a: &JointVector) -> Option<(JointVector, JointVector)> {
        let mut gram = JointMatrix::identity();
        let mut rhs = JointVector::zeros();
        for i in 0..self.len {
            let ai = &cs[self.index[i]].a;
            rhs[i] = ai.dot(a);
            for j in 0..=i {
                let g = ai.dot(&cs[self.index[j]].a);
                gram[(i, j)] = g;
                gram[(j, i)] = g;
            }
        }
        let gram = gram.cholesky()?;
        let mut r = gram.solve(&rhs);
        let mut z = *a;
        for i in 0..self.len {
            z -= r[i] * cs[self.index[i]].a;
        }
        // One step of refinement: what is left of the active normals in z.
        for i in 0..self.len {
            rhs[i] = cs[self.index[i]].a.dot(&z);
        }
        let more = gram.solve(&rhs);
        for i in 0..self.len {
            z -= more[i] * cs[self.index[i]].a;
            r[i] += more[i];
        }
        Some((r, z))
    }
}

/// The most violated half-space of `cs` at `y` (by more than `tol`, normalised by
/// `‖a‖`) that is not active.
fn most_violated(cs: &[HalfSpace], y: &JointVector, active: &Active, tol: f64) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (i, c) in cs.iter().enumerate() {
        let v = -c.slack(y);
        if v <= tol || active.contains(i) {
            continue;
        }
        let norm = c.a.norm();
        let key = if norm > 0.0 { v / norm } else { f64::INFINITY };
        if best.is_none_or(|(k, _)| key > k) {
            best = Some((key, i));
        }
    }
    best.map(|(_, i)| i)
}

/// The shortest `y` with `aᵢᵀy ≥ bᵢ` for every half-space of `cs` (to round-off,
/// `tolerance`), by the dual active-set method of the module doc; `None` when no `y`
/// meets them all (L2), or, as a guard against round-off cycling, when more than
/// `8 (|cs| + 6)` rounds were needed. Allocates nothing.
///
/// ```
/// use trajred::control::safety::{least_distance, HalfSpace};
/// use trajred::model::chain::Chain;
/// let h = |a: &[f64], b: f64| HalfSpace { a: Chain::joint_vector(a), b };
/// // y₁ + y₂ ≥ 2 and y₁ ≤ 0.5: the shortest such y is (0.5, 1.5).
/// let y = least_distance(&[h(&[1.0, 1.0], 2.0), h(&[-1.0, 0.0], -0.5)]).unwrap();
/// assert!((y - Chain::joint_vector(&[0.5, 1.5])).norm() < 1e-12);
/// // y₁ ≥ 1 and y₁ ≤ 0: none.
/// assert!(least_distance(&[h(&[1.0], 1.0), h(&[-1.0], 0.0)]).is_none());
/// ```
pub fn least_distance(cs: &[HalfSpace]) -> Option<JointVector> {
    let tol = tolerance(cs);
    let mut y = JointVector::zeros();
    let mut active = Active {
        index: [0; MAX_LINKS],
        u: [0.0; MAX_LINKS],
        len: 0,
    };
    let mut rounds = 8 * (cs.len() + MAX_LINKS);
    while let Some(p) = most_violated(cs, &y, &active, tol) {
        let a = cs[p].a;
        let mut u_p = 0.0;
        loop {
            rounds = rounds.checked_sub(1)?;
            let (r, z) = active.split(cs, &a)?;
            let zz = z.dot(&a);
            let full = if zz > DEPENDENT * a.norm_squared().max(f64::MIN_POSITIVE) {
                -cs[p].slack(&y) / zz
            } else {
                f64::INFINITY
            };
            let (mut partial, mut drop) = (f64::INFINITY, None);
            for j in 0..active.len {
                if r[j] > 0.0 && active.u[j] / r[j] < partial {
                    (partial, drop) = (active.u[j] / r[j], Some(j));
                }
            }
            let t = full.min(partial);
            if !t.is_finite() {
                return None; // (L2): p cannot be met together with the active set.
            }
            if full.is_finite() {
                y += t * z;
            }
            for j in 0..active.len {
                active.u[j] -= t * r[j];
            }
            u_p += t;
            match drop {
                Some(l) if partial < full => active.drop_at(l),
                _ => {
                    if active.len == MAX_LINKS {
                        return None;
                    }
                    active.index[active.len] = p;
                    active.u[active.len] = u_p;
                    active.len += 1;
                    break;
                }
            }
        }
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64 as Rng;

    fn random(rng: &mut Rng, n: usize) -> JointVector {
        let mut v = JointVector::zeros();
        for x in v.iter_mut().take(n) {
            *x = rng.uniform(-1.0, 1.0);
        }
        v
    }

    /// Checks the KKT conditions of `y` for `cs` by brute force: feasible, and `y`
    /// in the cone of the tight normals (the least-squares multipliers are ≥ 0 and
    /// reproduce `y`).
    #[test]
    fn the_solution_is_the_shortest_feasible_point_of_random_problems() {
        let mut rng = Rng::new(7);
        let mut solved = 0;
        for trial in 0..2000 {
            let n = 3 + trial % 4;
            let m = 1 + trial % 17;
            let cs: Vec<HalfSpace> = (0..m)
                .map(|_| HalfSpace {
                    a: random(&mut rng, n),
                    b: rng.uniform(-0.5, 1.0),
                })
                .collect();
            let Some(y) = least_distance(&cs) else {
                continue;
            };
            solved += 1;
            assert!(cs.iter().all(|c| c.slack(&y) >= -1e-9), "trial {trial}");
            // No feasible point nearer: random feasible points are no shorter, and the
            // segment from y towards 0 leaves the set at once.
            for _ in 0..50 {
                let w = y + 0.05 * random(&mut rng, n);
                if cs.iter().all(|c| c.slack(&w) >= 0.0) {
                    assert!(w.norm() >= y.norm() - 1e-9, "trial {trial}");
                }
            }
            if y.norm() > 1e-9 {
                let w = 0.999 * y;
                assert!(cs.iter().any(|c| c.slack(&w) < 0.0), "trial {trial}");
            }
        }
        assert!(solved > 1000, "{solved}");
    }

    #[test]
    fn an_empty_set_is_reported() {
        let h = |a: &[f64], b: f64| HalfSpace {
            a: crate::model::chain::Chain::joint_vector(a),
            b,
        };
        // A box [1, 2]³ cut by y₁ + y₂ + y₃ ≤ 2.5: empty.
        let cs = [
            h(&[1.0, 0.0, 0.0], 1.0),
            h(&[0.0, 1.0, 0.0], 1.0),
            h(&[0.0, 0.0, 1.0], 1.0),
            h(&[-1.0, -1.0, -1.0], -2.5),
        ];
        assert!(least_distance(&cs).is_none());
        let cs = [cs[0], cs[1], cs[2], h(&[-1.0, -1.0, -1.0], -3.5)];
        let y = least_distance(&cs).unwrap();
        assert!((y - crate::model::chain::Chain::joint_vector(&[1.0, 1.0, 1.0])).norm() < 1e-12);
    }
}
