//! The arm's regime along a plan: per-sample constraints `c(x_j, ẋ_j, ν_j) ≥ 0` that the
//! effort objective keeps with multipliers, in the same augmented Lagrangian (and KKT
//! test) as the clearance ([`crate::plan::planner`]).
//!
//! Each [`Bound`] is one scalar constraint per planned sample `j = 1..N`, evaluated on
//! the planned arm (closed-form inverse kinematics of `x(j)` on the start's elbow
//! branch, [`ArmPoints`]), the planned tip velocity `ẋ(j)` and the input `ν(j)` held
//! from that sample (zero at `j = N`). It returns its value and its gradient
//! ([`Term`]) with respect to the joint angles `q` (the planner maps it to the tip by
//! `∇ₓ = J⁻ᵀ ∇_q`), the tip velocity and the input. Every value is scaled to metres
//! ([`Bound::scale`]) so that one penalty weight `ρ` and the clearance's
//! [`crate::plan::planner::FEASIBILITY_TOLERANCE`] serve them all.
//!
//! The bounds, on by default for the effort objective ([`RegimeSettings::default`]):
//!
//! - **singularity margin** `s·sin q₂ − s_min ≥ 0` (`s` the sign of the start's branch):
//!   the manipulability `l₁l₂|sin q₂|` stays above [`SIN_Q2_MIN`] of its largest value.
//!   Since `|sin q₂| ≥ s_min` holds exactly on an annulus of tip radii strictly inside
//!   `|l₁ − l₂| ≤ r ≤ l₁ + l₂`, it keeps the plan inside the reach annulus too;
//! - **joint speed** `v_max − |q̇ᵢ| ≥ 0`, `q̇ = J⁻¹ẋ` ([`JOINT_SPEED_MAX`]).
//!
//! A torque bound `Γ = M q̈ + b + g` (q̈ from `ν` through `J` and `J̇`) is one more
//! [`Bound`] variant: its [`Term::dnu`] is the input gradient (zero for the bounds
//! here), to be pulled back by `Ξ` beside the state gradient's `ΞGᵀ`.

use crate::geometry::clearance::ArmPoints;
use crate::model::arm::{ElbowBranch, Robot};
use nalgebra::{Matrix2, Vector2};

/// Default singularity margin: `|sin q₂| ≥ 0.1` (dimensionless) at every planned
/// sample, the elbow at least 5.7° from stretched or folded. The operational-space
/// controller inverts `J` (`det J = l₁l₂ sin q₂`): at 0.1 a tip acceleration costs at
/// most 10× the joint acceleration it costs at the best pose, which the built-in
/// scenes' plans never come near.
pub const SIN_Q2_MIN: f64 = 0.1;

/// Default bound on planned joint speeds, in rad/s (≈ 190 rpm, a fast direct-drive
/// joint). Above it the feedback terms cannot follow the plan within the sample.
pub const JOINT_SPEED_MAX: f64 = 20.0;

/// The time over which a joint-speed excess is read as a tip displacement when
/// scaled to metres (see [`Bound::scale`]), in s.
pub const SPEED_SCALE_TIME: f64 = 1e-3;

/// The regime bounds a plan keeps (named constants above by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegimeSettings {
    /// `|sin q₂|` lower bound (dimensionless); 0 turns it off.
    pub sin_q2_min: f64,
    /// `|q̇ᵢ|` upper bound, in rad/s; `∞` turns it off.
    pub joint_speed_max: f64,
}

impl Default for RegimeSettings {
    fn default() -> Self {
        Self {
            sin_q2_min: SIN_Q2_MIN,
            joint_speed_max: JOINT_SPEED_MAX,
        }
    }
}

/// One scalar per-sample constraint `c ≥ 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// `sign · sin q₂ − min ≥ 0`, `sign` the start's branch (±1).
    Singularity {
        /// The bound on `|sin q₂|` (dimensionless).
        min: f64,
        /// ±1: the start's elbow branch.
        sign: f64,
    },
    /// `max − |q̇_joint| ≥ 0`, in rad/s before scaling.
    JointSpeed {
        /// The joint, 0 or 1.
        joint: usize,
        /// The bound, in rad/s.
        max: f64,
    },
}

/// A constraint's value (m, after [`Bound::scale`]) and gradients at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// The value `c`, in m.
    pub c: f64,
    /// `∂c/∂q` at fixed tip velocity, in m/rad.
    pub dq: Vector2<f64>,
    /// `∂c/∂ẋ`, in s.
    pub dv: Vector2<f64>,
    /// `∂c/∂ν`, in s².
    pub dnu: Vector2<f64>,
}

impl Bound {
    /// Metres per unit of the bound's own quantity: `l₂` for `sin q₂` (the tip moves
    /// about `l₂·Δ(sin q₂)` near the bound), `(l₁ + l₂)·`[`SPEED_SCALE_TIME`] for a
    /// joint speed.
    pub fn scale(&self, robot: &Robot) -> f64 {
        let [l1, l2] = [robot.links[0].length, robot.links[1].length];
        match self {
            Bound::Singularity { .. } => l2,
            Bound::JointSpeed { .. } => (l1 + l2) * SPEED_SCALE_TIME,
        }
    }

    /// The constraint at the planned arm `arm` with tip velocity `v` (m/s); `None` at a
    /// singular Jacobian. `scale` from [`Bound::scale`].
    pub fn term(&self, arm: &ArmPoints, v: &Vector2<f64>, scale: f64) -> Option<Term> {
        let (e, t) = (arm.elbow - arm.base, arm.tip - arm.elbow);
        let zero = Vector2::zeros();
        match *self {
            Bound::Singularity { min, sign } => {
                let (l1, l2) = (e.norm(), t.norm());
                let sin = (e.x * t.y - e.y * t.x) / (l1 * l2);
                let cos = e.dot(&t) / (l1 * l2);
                Some(Term {
                    c: scale * (sign * sin - min),
                    dq: Vector2::new(0.0, scale * sign * cos),
                    dv: zero,
                    dnu: zero,
                })
            }
            Bound::JointSpeed { joint, max } => {
                let j = arm.jacobian();
                let j_inv = j.try_inverse()?;
                let qd = j_inv * v;
                let s = qd[joint].signum();
                // ∂J/∂q₁ = −[tip − base, tip − elbow], ∂J/∂q₂ = −[tip − elbow, tip − elbow]
                // (the columns of J are the lever arms turned by 90°);
                // ∂q̇/∂q_k = −J⁻¹ (∂J/∂q_k) q̇.
                let r = arm.tip - arm.base;
                let d1 = -Matrix2::new(r.x, t.x, r.y, t.y);
                let d2 = -Matrix2::new(t.x, t.x, t.y, t.y);
                let dq1 = -(j_inv * (d1 * qd))[joint];
                let dq2 = -(j_inv * (d2 * qd))[joint];
                let row = Vector2::new(j_inv[(joint, 0)], j_inv[(joint, 1)]);
                Some(Term {
                    c: scale * (max - qd[joint].abs()),
                    dq: -scale * s * Vector2::new(dq1, dq2),
                    dv: -scale * s * row,
                    dnu: zero,
                })
            }
        }
    }
}

/// The regime constraints of one plan: its bounds and their scales.
#[derive(Clone, Debug, PartialEq)]
pub struct Regime {
    bounds: Vec<(Bound, f64)>,
}

impl Regime {
    /// The bounds of `settings` for `robot` starting at `q0` on its branch, loosened
    /// where the fixed ends of the plan already break them: `s_min` to 90 % of the
    /// smallest `|sin q₂|` of `ends` (the start and the targets' poses), the speed bound
    /// to 110 % of the start's fastest joint `qd0` (rad/s).
    pub fn new(
        settings: &RegimeSettings,
        robot: &Robot,
        q0: &Vector2<f64>,
        ends: &[Vector2<f64>],
        qd0: &Vector2<f64>,
    ) -> Self {
        let sign = match ElbowBranch::of(q0) {
            ElbowBranch::Positive => 1.0,
            ElbowBranch::Negative => -1.0,
        };
        let least_end = ends
            .iter()
            .chain(std::iter::once(q0))
            .map(|q| q[1].sin().abs())
            .fold(f64::INFINITY, f64::min);
        let min = settings.sin_q2_min.min(0.9 * least_end);
        let max = settings.joint_speed_max.max(1.1 * qd0.amax());
        let mut bounds = Vec::new();
        if min > 0.0 {
            bounds.push(Bound::Singularity { min, sign });
        }
        if max.is_finite() {
            bounds.extend((0..2).map(|joint| Bound::JointSpeed { joint, max }));
        }
        let bounds = bounds.into_iter().map(|b| (b, b.scale(robot))).collect();
        Self { bounds }
    }

    /// Constraints per planned sample (count).
    pub fn per_sample(&self) -> usize {
        self.bounds.len()
    }

    /// The bounds, each with its scale (m per unit).
    pub fn bounds(&self) -> &[(Bound, f64)] {
        &self.bounds
    }
}
