//! The sampled-data barrier: the clearance predicted at the next sample, and over the
//! braking that follows it, from the joint-space motion the held command gives
//! (the [module doc](super), *The step actually taken*, (S1)–(S4)).

use super::{Constraint, ObstacleKinematics, SafetyFilter, FAR};
use crate::geometry::clearance::{ArmClearance, PairClearance};
use nalgebra::{Matrix2, Vector2};

/// The share of the joint-acceleration bound `q̈̄` that the stop of (S2) uses
/// (dimensionless): the rest is left for the model's errors.
pub const BRAKING_SHARE: f64 = 0.5;

/// The least rate `u = ∇d(q_f)·q̈` (m/s², the part of the clearance's acceleration
/// that the joint accelerations make) over the coming sample of `h` s for which the
/// predicted gap `H + ½h²u` above the safety distance (m, with an obstacle's predicted
/// motion over the sample already in it) covers what the arm's stop after the sample
/// costs (S2)–(S3): the arm's own closing at `−(v + h u)` (m/s) for the stop's
/// half-time `k` (s; the stop runs every joint down at one rate, so every pair loses
/// `rate · k`):
///
/// ```text
/// H + ½h²u + k·min(0, v + h u) ≥ 0.
/// ```
///
/// The left side is increasing and piecewise linear in `u`. An obstacle's own closing
/// after the sample is not in it (module doc, (S4)): it is (B8)'s.
///
/// ```
/// use trajred::control::safety::least_push;
/// let h = 1e-3;
/// // At rest 1 mm above the safety distance with a 20 ms stop: a push towards it of
/// // up to 1 mm / (½h² + kh) = 95 m/s² still leaves the stop.
/// assert!((least_push(1e-3, 0.0, h, 0.01) + 95.238).abs() < 1e-3);
/// // Closing at 1 m/s with 0.5 mm to go and a 10 ms stop (5 mm): brake.
/// assert!(least_push(0.5e-3, -1.0, h, 5e-3) > 0.0);
/// ```
pub fn least_push(gap: f64, rate: f64, h: f64, k: f64) -> f64 {
    let linear = -2.0 * gap / (h * h);
    if rate + h * linear >= 0.0 {
        return linear;
    }
    -(gap + k * rate) / (0.5 * h * h + k * h)
}

/// The half-time `k` (s) of (S2)'s stop after a sample of `h` s: every joint run down
/// at [`BRAKING_SHARE`]` · q̈̄` (`bound`, rad/s²) from at most `‖q̇⁺‖∞ ≤ ‖q̇‖∞ + h q̈̄`
/// (`fastest`, rad/s, is `‖q̇‖∞`), so `k = ‖q̇⁺‖∞ / (2 β q̈̄)`.
///
/// ```
/// use trajred::control::safety::stop_half_time;
/// // 2 rad/s, 1000 rad/s² over a 1 ms sample: up to 3 rad/s after it, stopped at
/// // half the bound in 6 ms, so k = 3 ms.
/// assert!((stop_half_time(2.0, 1000.0, 1e-3) - 3e-3).abs() < 1e-15);
/// ```
pub fn stop_half_time(fastest: f64, bound: f64, h: f64) -> f64 {
    0.5 * (fastest + h * bound) / (BRAKING_SHARE * bound)
}

/// The controller's model of the joint accelerations at one sample: `q̈ = J⁻¹ν − β`
/// with `β = J⁻¹J̇q̇` (rad/s²), from which the bound and the barriers are written in
/// the command `ν`.
#[derive(Clone, Copy, Debug)]
pub struct JointMap {
    /// The end-effector Jacobian `J`, in m/rad.
    pub j: Matrix2<f64>,
    /// `J⁻¹`, in rad/m.
    pub j_inv: Matrix2<f64>,
    /// The velocity-product term `J̇q̇`, in m/s².
    pub jdqd: Vector2<f64>,
}

impl JointMap {
    /// The half-plane `aᵀν ≥ b` of `e·q̈ ≥ c` (e in any unit, c in its unit times rad/s²).
    fn half_plane(&self, e: &Vector2<f64>, c: f64) -> (Vector2<f64>, f64) {
        (
            self.j_inv.transpose() * e,
            c + e.dot(&(self.j_inv * self.jdqd)),
        )
    }

    /// The command `ν = J q̈ + J̇q̇` (m/s²) of the joint accelerations `qdd` (rad/s²).
    fn command(&self, qdd: &Vector2<f64>) -> Vector2<f64> {
        self.j * qdd + self.jdqd
    }
}

impl SafetyFilter {
    /// The half-plane of the sampled-data barrier (S1)–(S4) for one pair at `(q, q̇)`,
    /// with `map` the controller's model of `q̈`. `None` when the pair is out of range at the drifted pose.
    pub fn step_constraint(
        &self,
        clearance: &ArmClearance,
        pair: &PairClearance,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        map: &JointMap,
    ) -> Option<Constraint> {
        let s = &self.settings;
        let h = self.epsilon;
        let m: ObstacleKinematics = self.motion_of(pair.obstacle);
        // (S1): the pose the arm drifts to in one sample, the obstacle where it will be.
        let q_f = q + h * qd;
        let drift = if m.is_still() {
            clearance.pair(pair.link, pair.obstacle, &q_f, FAR)?
        } else {
            let shift = h * m.velocity + 0.5 * h * h * m.acceleration;
            clearance.pair_shifted(pair.link, pair.obstacle, &q_f, FAR, &shift)?
        };
        let g_f = clearance.gradient(&drift, &q_f);
        // An arm already inside the safety distance is asked not to get closer (the
        // way back out is (B1)'s): the gap is counted from where it is.
        let deficit = (pair.distance - s.distance).min(0.0);
        let gap = drift.distance - s.distance - deficit - 0.5 * h * h * m.unpredicted;
        // (S2): the stop after the sample runs every joint down at `BRAKING_SHARE · q̈̄`
        // along `−q̇⁺`, in `‖q̇⁺‖∞ / (BRAKING_SHARE · q̈̄)`; `‖q̇⁺‖∞ ≤ ‖q̇‖∞ + h q̈̄`.
        let k = stop_half_time(qd.x.abs().max(qd.y.abs()), s.joint_accel_max, h);
        let u = least_push(gap, g_f.dot(qd), h, k);
        let (a, b) = map.half_plane(&g_f, u);
        Some(Constraint {
            a,
            b,
            link: pair.link,
            obstacle: pair.obstacle,
            distance: pair.distance,
        })
    }
}

/// The four half-planes in `ν` of the joint-acceleration bound `|q̈₁|, |q̈₂| ≤ q̈̄`
/// (`bound`, rad/s²).
pub(super) fn bound(map: &JointMap, bound: f64) -> [Constraint; 4] {
    [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)].map(|(x, y)| {
        let (a, b) = map.half_plane(&Vector2::new(x, y), -bound);
        Constraint {
            a,
            b,
            link: usize::MAX,
            obstacle: usize::MAX,
            distance: f64::INFINITY,
        }
    })
}

/// The worst normalised slack `min (aᵢᵀν − bᵢ)/‖aᵢ‖` of `nu` over `cs` (m/s²; +∞ for
/// none).
fn worst_slack(nu: &Vector2<f64>, cs: &[Constraint]) -> f64 {
    cs.iter()
        .filter(|c| c.a.norm_squared() > 0.0)
        .map(|c| c.slack(nu) / c.a.norm())
        .fold(f64::INFINITY, f64::min)
}

/// Braking as hard as the bound allows when no bounded command meets every sampled
/// barrier `cs`: of the bound's four corners and `hint` clipped into the bound, the
/// command whose worst normalised slack is largest (for one pair, the corner that
/// pushes its clearance apart hardest).
pub(super) fn brake(
    hint: &Vector2<f64>,
    map: &JointMap,
    bound: f64,
    cs: &[Constraint],
) -> Vector2<f64> {
    let qdd = map.j_inv * (hint - map.jdqd);
    let clip = |x: f64| x.clamp(-bound, bound);
    let mut best = map.command(&Vector2::new(clip(qdd.x), clip(qdd.y)));
    let mut best_slack = worst_slack(&best, cs);
    for (x, y) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let corner = map.command(&(bound * Vector2::new(x, y)));
        let slack = worst_slack(&corner, cs);
        if slack > best_slack {
            (best, best_slack) = (corner, slack);
        }
    }
    best
}
