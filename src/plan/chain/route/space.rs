//! The joint space the n-link route searches ([`RouteSpace`]): which configurations
//! are free (every link clear by the route's threshold, `σ_min(J)` above the floor,
//! inside the sampling box), which straight joint-space edges are certified free (by
//! the Lipschitz bound of the module doc of [`super`]), and the goal configurations at
//! a tip position (damped least squares with a null-space push off the obstacles).

use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointMatrix, JointVector, MAX_LINKS};
use crate::rng::SplitMix64;
use nalgebra::{Matrix2, Point2};
use std::f64::consts::TAU;

/// Distances beyond the threshold by more than this are not asked exactly (m): a
/// capped distance only makes a certificate harder, never wrong.
const DISTANCE_CAP_M: f64 = 0.5;

/// Damping `λ` of the damped-least-squares IK step `Δq = Jᵀ(JJᵀ + λ²I)⁻¹ e`, in m.
pub const IK_DAMPING_M: f64 = 0.01;

/// A goal configuration's tip is within this of its position, in m.
pub const IK_TOLERANCE_M: f64 = 1e-9;

/// Iterations of one IK solve (count).
pub const IK_ITERATIONS: usize = 300;

/// The largest joint step of one IK iteration, in rad (max-norm).
const IK_STEP_RAD: f64 = 0.2;

/// The joint space of one search: the chain, its obstacles, the threshold and floor
/// a free configuration keeps, the sampling box, and the Lipschitz constants.
#[derive(Clone, Debug)]
pub struct RouteSpace<'a> {
    chain: &'a Chain,
    obstacles: &'a ChainClearance,
    /// Every link keeps at least this from every obstacle, in m.
    threshold: f64,
    /// `σ_min(J)` stays at least this, in m.
    floor: f64,
    /// Per joint, the sampling box `[lo, hi]`, in rad.
    bounds: [[f64; 2]; MAX_LINKS],
    /// Per joint, whether its box is its stops (else one turn, wrapped into).
    stops: [bool; MAX_LINKS],
    /// `reach[k][i] = Σ_{j=k..i} l_j` (m): how far joint `k` is from the far end of
    /// link `i`.
    reach: [[f64; MAX_LINKS]; MAX_LINKS],
    /// Configurations checked (count): the search's cost in clearance queries.
    pub checks: usize,
}

/// What a configuration clears: per link the least distance (capped, m) and
/// `σ_min(J)` (m).
#[derive(Clone, Copy, Debug)]
struct Margins {
    links: [f64; MAX_LINKS],
    singular: f64,
}

impl<'a> RouteSpace<'a> {
    /// The space of `chain` among `obstacles`: free configurations keep `threshold`
    /// (m) from every obstacle and `σ_min(J) ≥ floor` (m), within `bounds` (per joint
    /// `[lo, hi]` in rad, `stops[k]` when they are the joint's end stops rather than one
    /// turn to wrap into).
    pub fn new(
        chain: &'a Chain,
        obstacles: &'a ChainClearance,
        (threshold, floor): (f64, f64),
        (bounds, stops): ([[f64; 2]; MAX_LINKS], [bool; MAX_LINKS]),
    ) -> Self {
        let l = chain.links();
        let mut reach = [[0.0; MAX_LINKS]; MAX_LINKS];
        for (k, row) in reach.iter_mut().enumerate().take(chain.n()) {
            let mut sum = 0.0;
            for i in k..chain.n() {
                sum += l[i].length;
                row[i] = sum;
            }
        }
        RouteSpace {
            chain,
            obstacles,
            threshold,
            floor,
            bounds,
            stops,
            reach,
            checks: 0,
        }
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        self.chain
    }

    /// Number of joints.
    pub fn n(&self) -> usize {
        self.chain.n()
    }

    /// The route's distance from `a` to `b`: the bound `Σ_k reach_k |Δq_k|` (m) on
    /// how far the tip (or any point of the arm) moves along the straight edge.
    pub fn metric(&self, a: &JointVector, b: &JointVector) -> f64 {
        (0..self.n())
            .map(|k| self.reach[k][self.n() - 1] * (b[k] - a[k]).abs())
            .sum()
    }

    /// A configuration drawn uniformly from the box.
    pub fn sample(&self, rng: &mut SplitMix64) -> JointVector {
        let mut q = JointVector::zeros();
        for k in 0..self.n() {
            q[k] = rng.uniform(self.bounds[k][0], self.bounds[k][1]);
        }
        q
    }

    /// `q` with each wrapping joint taken into its box by whole turns, `None` when a
    /// joint lies outside its stops.
    pub fn in_box(&self, q: &JointVector) -> Option<JointVector> {
        let mut q = *q;
        for k in 0..self.n() {
            let [lo, hi] = self.bounds[k];
            if !self.stops[k] && (q[k] < lo || q[k] > hi) {
                q[k] = lo + (q[k] - lo).rem_euclid(TAU);
            }
            if q[k] < lo || q[k] > hi {
                return None;
            }
        }
        Some(q)
    }

    fn margins(&mut self, q: &JointVector) -> Margins {
        self.checks += 1;
        let cap = self.threshold + DISTANCE_CAP_M;
        let mut links = [cap; MAX_LINKS];
        self.obstacles.for_each_pair_within(q, cap, |p| {
            links[p.link] = links[p.link].min(p.distance);
        });
        Margins {
            links,
            singular: self.chain.smallest_singular_value(q),
        }
    }

    /// `q` (in the box) is free: every link keeps the threshold, `σ_min(J)` the floor.
    pub fn free(&mut self, q: &JointVector) -> bool {
        let m = self.margins(q);
        m.singular >= self.floor && m.links[..self.n()].iter().all(|d| *d >= self.threshold)
    }

    /// Per link `i`, `B_i = Σ_{k≤i} reach[k][i] |Δq_k|` (m), and the bound on the
    /// change of `J` (m, spectral norm) for the whole edge `Δq`.
    fn bounds_of(&self, dq: &JointVector) -> ([f64; MAX_LINKS], f64) {
        let n = self.n();
        let mut b = [0.0; MAX_LINKS];
        for (i, bi) in b.iter_mut().enumerate().take(n) {
            *bi = (0..=i).map(|k| self.reach[k][i] * dq[k].abs()).sum();
        }
        // Column k of J is ẑ × (tip − p_k): it moves by at most B_{n−1} + B_{k−1}.
        let frobenius: f64 = (0..n)
            .map(|k| {
                let c = b[n - 1] + if k == 0 { 0.0 } else { b[k - 1] };
                c * c
            })
            .sum();
        (b, frobenius.sqrt())
    }

    /// The straight edge from `a` to `b` (both in the box) is certified free: every
    /// configuration on it keeps the threshold and the floor. Walks the edge by
    /// conservative advancement: from `s`, where every link clears the threshold by
    /// `g_i` and `σ_min(J)` the floor by `g_σ`, every `s' ≤ s + min(g_i/B_i, g_σ/B_J)` is
    /// certified (the bounds of the route's module doc); the edge is refused as soon as a gap is
    /// below `min_gap` (m), so an edge costs at most about `B/min_gap` checks.
    pub fn edge_free(&mut self, a: &JointVector, b: &JointVector, min_gap: f64) -> bool {
        let dq = b - a;
        let (bound, bound_j) = self.bounds_of(&dq);
        let mut s = 0.0_f64;
        loop {
            let m = self.margins(&(a + dq * s.min(1.0)));
            let gap_j = m.singular - self.floor;
            let mut advance = if bound_j > 0.0 {
                gap_j / bound_j
            } else {
                f64::INFINITY
            };
            let mut least = gap_j;
            for (d, b) in m.links.iter().zip(&bound).take(self.n()) {
                let gap = d - self.threshold;
                least = least.min(gap);
                if *b > 0.0 {
                    advance = advance.min(gap / b);
                }
            }
            if least < min_gap {
                return false;
            }
            if s >= 1.0 {
                return true;
            }
            s = (s + advance).min(1.0);
        }
    }

    /// A free configuration whose tip is at `target` (to [`IK_TOLERANCE_M`]), by
    /// damped least squares from `start` (rad), the null space pushed off the
    /// obstacles (the whole-arm clearance cost's gradient at `2×` the threshold); `None`
    /// when it does not converge or ends not free.
    pub fn solve(&mut self, target: &Point2<f64>, start: &JointVector) -> Option<JointVector> {
        let n = self.n();
        let activation = 2.0 * self.threshold;
        let reach = self.reach[0][n - 1];
        let mut q = *start;
        for it in 0..IK_ITERATIONS {
            let e = target - self.chain.tip(&q);
            let polish = it >= IK_ITERATIONS / 2;
            if e.norm() < IK_TOLERANCE_M && polish {
                break;
            }
            let j = self.chain.jacobian(&q);
            let damping = if polish { 0.0 } else { IK_DAMPING_M };
            let a = j * j.transpose() + Matrix2::identity() * damping * damping;
            let inv = a.try_inverse()?;
            let pinv = j.transpose() * inv;
            let mut dq = pinv * e;
            if !polish {
                let (_, g) = self.obstacles.cost_gradient(&q, activation);
                let null = JointMatrix::identity() - pinv * j;
                dq -= null * g * (0.5 / (reach * reach));
            }
            let peak = dq.amax();
            if peak > IK_STEP_RAD {
                dq *= IK_STEP_RAD / peak;
            }
            q += dq;
            for k in 0..n {
                if self.stops[k] {
                    q[k] = q[k].clamp(self.bounds[k][0], self.bounds[k][1]);
                }
            }
        }
        let q = self.in_box(&q)?;
        ((target - self.chain.tip(&q)).norm() < IK_TOLERANCE_M && self.free(&q)).then_some(q)
    }
}
