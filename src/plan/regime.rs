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
//! - **joint speed** `v_max − |q̇ᵢ| ≥ 0`, `q̇ = J⁻¹ẋ` ([`JOINT_SPEED_MAX`], or
//!   `(1 − `[`LIMIT_MARGIN`]`)` of a set `velocity_limit_radps` when that is tighter).
//!
//! With the scenario's limits set ([`RegimeSettings::torque_limits`], …):
//!
//! - **joint angle** `min(qᵢ − lo − m, hi − m − qᵢ) ≥ 0`, `m` = [`JOINT_MARGIN`];
//! - **torque** `(1 − `[`LIMIT_MARGIN`]`)·limit − |Γᵢ| ≥ 0` with
//!   `Γ = M q̈ + b + g` (eq. 1) of the controller's estimated model at the planned state,
//!   `q̇ = J⁻¹ẋ`, `q̈ = J⁻¹(ν − J̇q̇)` (eqs. 2–4 for `m = n`): the torque an
//!   operational-space controller computes from the sampled planned state and holds
//!   over the sample. It depends on the input `ν(j)` directly ([`Term::dnu`]), which
//!   the planner pulls back by `Ξ` beside the state gradient's `ΞGᵀPᵀ`.
//!
//! The torque of sample `j` uses the input `ν(j)` held from it, so the torque bounds
//! cover samples `j = 0..N−1` (sample 0 only through `ν(0)`); the last sample, at rest
//! at the target, needs the holding torque `g(q_T)`, which the run judges before
//! moving. Every bound is loosened where the plan's fixed ends (its start, its targets'
//! poses) already break it ([`Regime::new`]).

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

/// The margin a plan keeps inside a torque or joint-speed limit, as a fraction of the
/// limit (dimensionless, 0.25 %): the plan's torque stays within 99.75 % of the limit,
/// so that the feedback terms have room before the motor saturates. The controller's
/// torque along a tracked plan differs from the plan's by about 0.05 % of the limit
/// (`fig1c` at 50 % of its peaks: ~1e-3 N·m of 2.153 N·m); at 0.25 % no run planned
/// within its limits of `fuzz --limits --seed 1 --count 20` (the oracle's scenes among
/// them) or of the limited `fig1c` runs saturates a motor; near the least duration,
/// where the optimum is steep in the limits, the plan's effort is 0.03–7.4 % above the
/// optimum at the exact limits on those scenes instead of 0.14–49 % at 1 %, except
/// where a limit lies just above the holding torque (docs/limits.md, "The torque
/// margin").
pub const LIMIT_MARGIN: f64 = 0.0025;

/// The margin a plan keeps inside a torque or speed limit while the least duration is
/// searched (dimensionless, 0.1 %): the question there is whether a plan within the
/// exact limits exists, so the plan aims just inside them, by twice the excess that
/// the augmented Lagrangian's feasibility tolerance allows a torque bound (0.05 % of
/// the limit, [`TORQUE_SCALE`]).
pub const SEARCH_MARGIN: f64 = 0.001;

/// The margin a plan keeps inside a joint's stops, in rad.
pub const JOINT_MARGIN: f64 = 0.01;

/// A torque constraint's value in metres per unit of its limit (m): an excess of 0.05 %
/// of the limit reads as the clearance's 5 µm feasibility tolerance.
pub const TORQUE_SCALE: f64 = 0.01;

/// The relative room (dimensionless, 1 %) by which [`Bound::holds_with_room`] asks a
/// bound to hold before the augmented Lagrangian skips its exact value: far more than
/// the round-off of the test.
pub const ROOM: f64 = 1.01;

/// Central-difference step of a torque constraint's joint-angle gradient, in rad (the
/// angle dependence is trigonometric; the speed and input dependence are exact).
const ANGLE_STEP: f64 = 1e-6;

/// The regime bounds a plan keeps (named constants above by default) and the
/// scenario's limits (none by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegimeSettings {
    /// `|sin q₂|` lower bound (dimensionless); 0 turns it off.
    pub sin_q2_min: f64,
    /// `|q̇ᵢ|` upper bound, in rad/s; `∞` turns it off.
    pub joint_speed_max: f64,
    /// Per joint, its torque limit (N·m).
    pub torque_limits: [Option<f64>; 2],
    /// Per joint, its stops `[lo, hi]` (rad; `q₂` relative to link 1).
    pub joint_limits: [Option<[f64; 2]>; 2],
    /// Per joint, its speed limit (rad/s).
    pub speed_limits: [Option<f64>; 2],
    /// Gravity along −y, in m/s² (for the torque bounds).
    pub gravity: f64,
    /// The margin the plan keeps inside a torque or speed limit, as a fraction of the
    /// limit (dimensionless; [`LIMIT_MARGIN`] by default, [`SEARCH_MARGIN`] when the
    /// least duration is searched).
    pub limit_margin: f64,
}

impl Default for RegimeSettings {
    fn default() -> Self {
        Self {
            sin_q2_min: SIN_Q2_MIN,
            joint_speed_max: JOINT_SPEED_MAX,
            torque_limits: [None; 2],
            joint_limits: [None; 2],
            speed_limits: [None; 2],
            gravity: 0.0,
            limit_margin: LIMIT_MARGIN,
        }
    }
}

impl RegimeSettings {
    /// The speed bound of `joint` (rad/s): the tighter of [`RegimeSettings::joint_speed_max`]
    /// and `(1 − `[`RegimeSettings::limit_margin`]`)` of its speed limit.
    pub fn speed_bound(&self, joint: usize) -> f64 {
        self.speed_limits[joint].map_or(self.joint_speed_max, |l| {
            self.joint_speed_max.min((1.0 - self.limit_margin) * l)
        })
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
    /// `min(q_joint − lo, hi − q_joint) ≥ 0`, in rad before scaling (margin included).
    JointAngle {
        /// The joint, 0 or 1.
        joint: usize,
        /// The lower bound, in rad.
        lo: f64,
        /// The upper bound, in rad.
        hi: f64,
    },
    /// `max − |Γ_joint| ≥ 0`, in N·m before scaling (margin included).
    Torque {
        /// The joint, 0 or 1.
        joint: usize,
        /// The bound, in N·m.
        max: f64,
    },
}

/// A constraint's value (m, after [`Bound::scale`]) and gradients at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// The value `c`, in m.
    pub c: f64,
    /// `∂c/∂q` at fixed tip velocity and input, in m/rad.
    pub dq: Vector2<f64>,
    /// `∂c/∂ẋ`, in s.
    pub dv: Vector2<f64>,
    /// `∂c/∂ν`, in s².
    pub dnu: Vector2<f64>,
}

/// The planned state of one sample as the bounds read it.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// The planned arm (inverse kinematics of the planned tip on the start's branch).
    pub arm: &'a ArmPoints,
    /// Its joint angles (rad), when computed up front ([`Sample::q`]).
    q: Option<Vector2<f64>>,
    /// `q₁` is unwrapped to lie within π of this, in rad.
    q1_near: f64,
    /// The planned tip velocity, in m/s.
    pub v: Vector2<f64>,
    /// The input held from this sample, in m/s² (`None` at the last sample).
    pub nu: Option<Vector2<f64>>,
}

impl<'a> Sample<'a> {
    /// The sample of `arm` with tip velocity `v` and input `nu`, its `q₁` unwrapped to
    /// lie within π of `q1_near` (rad).
    pub fn new(
        arm: &'a ArmPoints,
        v: Vector2<f64>,
        nu: Option<Vector2<f64>>,
        q1_near: f64,
    ) -> Self {
        Self {
            q: Some(joint_angles(arm, q1_near)),
            ..Self::without_angles(arm, v, nu, q1_near)
        }
    }

    /// As [`Sample::new`], its joint angles left to [`Sample::q`]: for bounds that
    /// never read them (the singularity margin and the joint speeds read the arm's
    /// points), so that a sample costs no `atan2`.
    fn without_angles(
        arm: &'a ArmPoints,
        v: Vector2<f64>,
        nu: Option<Vector2<f64>>,
        q1_near: f64,
    ) -> Self {
        Self {
            arm,
            q: None,
            q1_near,
            v,
            nu,
        }
    }

    /// Its joint angles (`q₁` unwrapped near the start's), in rad.
    pub fn q(&self) -> Vector2<f64> {
        self.q
            .unwrap_or_else(|| joint_angles(self.arm, self.q1_near))
    }

    /// The joint speeds `q̇ = J⁻¹ẋ` (rad/s) through the arm points' Jacobian; `None`
    /// at a singular one.
    fn joint_speeds(&self) -> Option<Vector2<f64>> {
        Some(self.arm.jacobian().try_inverse()? * self.v)
    }

    /// The planned torque `Γ` (N·m, [`planned_torque`]) at the sample's joint angles
    /// for `robot` under gravity `g` (m/s²); `None` without an input or at a singular
    /// Jacobian.
    fn torque(&self, robot: &Robot, g: f64) -> Option<Vector2<f64>> {
        let q = self.q();
        let qd = robot.jacobian(&q).try_inverse()? * self.v;
        Some(planned_torque(robot, &q, &qd, &self.nu?, g)?.0)
    }
}

/// The joint angles of `arm` (rad), `q₁` unwrapped to lie within π of `q1_near`.
fn joint_angles(arm: &ArmPoints, q1_near: f64) -> Vector2<f64> {
    let (e, t) = (arm.elbow - arm.base, arm.tip - arm.elbow);
    let tau = std::f64::consts::TAU;
    let mut q1 = e.y.atan2(e.x);
    q1 -= tau * ((q1 - q1_near) / tau).round();
    let q2 = (e.x * t.y - e.y * t.x).atan2(e.dot(&t));
    Vector2::new(q1, q2)
}

/// `Γ = M q̈ + b + g` (eq. 1) at `q` with joint speeds `qd` and `q̈ = J⁻¹(ν − J̇q̇)`
/// (eqs. 2–4, `m = n`) for `robot` under gravity `g` (m/s²), in N·m, with `M J⁻¹`
/// (`∂Γ/∂ν`, kg·m); `None` at a singular Jacobian.
pub fn planned_torque(
    robot: &Robot,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    nu: &Vector2<f64>,
    g: f64,
) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let m_j_inv = robot.mass_matrix(q) * robot.jacobian(q).try_inverse()?;
    let gamma =
        m_j_inv * (nu - robot.jacobian_dot_qdot(q, qd)) + robot.bias(q, qd) + robot.gravity(q, g);
    Some((gamma, m_j_inv))
}

/// [`planned_torque`] at the tip velocity `v` (m/s): `q̇ = J⁻¹v`.
fn torque_at_tip_speed(
    robot: &Robot,
    q: &Vector2<f64>,
    v: &Vector2<f64>,
    nu: &Vector2<f64>,
    g: f64,
) -> Option<Vector2<f64>> {
    let qd = robot.jacobian(q).try_inverse()? * v;
    planned_torque(robot, q, &qd, nu, g).map(|t| t.0)
}

impl Bound {
    /// Metres per unit of the bound's own quantity: `l₂` for `sin q₂` (the tip moves
    /// about `l₂·Δ(sin q₂)` near the bound), `(l₁ + l₂)·`[`SPEED_SCALE_TIME`] for a
    /// joint speed, the lever arm beyond the joint (`l₁ + l₂` for joint 1, `l₂` for
    /// joint 2) for a joint angle, [`TORQUE_SCALE`]` / limit` for a torque.
    pub fn scale(&self, robot: &Robot) -> f64 {
        let [l1, l2] = [robot.links[0].length, robot.links[1].length];
        match *self {
            Bound::Singularity { .. } => l2,
            Bound::JointSpeed { .. } => (l1 + l2) * SPEED_SCALE_TIME,
            Bound::JointAngle { joint: 0, .. } => l1 + l2,
            Bound::JointAngle { .. } => l2,
            Bound::Torque { max, .. } => TORQUE_SCALE / max.max(f64::MIN_POSITIVE),
        }
    }

    /// The constraint's value alone at `s` (m; as [`Bound::term`]'s `c`, cheaper).
    pub fn value(&self, s: &Sample, (robot, g): (&Robot, f64), scale: f64) -> Option<f64> {
        match *self {
            Bound::JointSpeed { joint, max } => {
                Some(scale * (max - s.joint_speeds()?[joint].abs()))
            }
            Bound::Torque { joint, max } => Some(scale * (max - s.torque(robot, g)?[joint].abs())),
            _ => self.term(s, (robot, g), scale).map(|t| t.c),
        }
    }

    /// True when the bound surely holds with room at the sample of `room`, from a test
    /// without square roots or divisions: `|sin q₂| ≥ 1.005·min` on the start's branch
    /// (`(e × t)² ≥ `[`ROOM`]`·min²|e|²|t|²`, `e`, `t` the links' vectors), and
    /// `|q̇ᵢ| ≤ max/`[`ROOM`] (`|adj(J) ẋ|ᵢ ≤ max·|det J| / ROOM`). The joint-angle and
    /// torque bounds take no such test (false).
    #[inline]
    pub fn holds_with_room(&self, room: &Room) -> bool {
        match *self {
            Bound::Singularity { min, sign } => {
                sign * room.cross > 0.0 && room.cross * room.cross >= ROOM * min * min * room.e2t2
            }
            Bound::JointSpeed { joint, max } => {
                ROOM * room.adj_v[joint].abs() <= max * room.cross.abs()
            }
            _ => false,
        }
    }

    /// The constraint at the planned sample `s`; `scale` from [`Bound::scale`];
    /// `dynamics` the estimated arm and gravity (m/s²) for a torque. `None` at a
    /// singular Jacobian, and for a torque without an input (the last sample).
    pub fn term(&self, s: &Sample, dynamics: (&Robot, f64), scale: f64) -> Option<Term> {
        let zero = Vector2::zeros();
        match *self {
            Bound::Singularity { min, sign } => {
                let (e, t) = (s.arm.elbow - s.arm.base, s.arm.tip - s.arm.elbow);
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
            Bound::JointSpeed { joint, max } => joint_speed_term(s, joint, max, scale),
            Bound::JointAngle { joint, lo, hi } => {
                let q = s.q();
                let (below, above) = (q[joint] - lo, hi - q[joint]);
                let mut dq = zero;
                dq[joint] = if below <= above { scale } else { -scale };
                Some(Term {
                    c: scale * below.min(above),
                    dq,
                    dv: zero,
                    dnu: zero,
                })
            }
            Bound::Torque { joint, max } => {
                let (robot, g) = dynamics;
                Some(TorqueJet::at(s, robot, g)?.term(joint, max, scale))
            }
        }
    }
}

/// [`Bound::JointSpeed`]'s term.
fn joint_speed_term(s: &Sample, joint: usize, max: f64, scale: f64) -> Option<Term> {
    let arm = s.arm;
    let j_inv = arm.jacobian().try_inverse()?;
    let qd = j_inv * s.v;
    let sign = qd[joint].signum();
    // ∂J/∂q₁ = −[tip − base, tip − elbow], ∂J/∂q₂ = −[tip − elbow, tip − elbow]
    // (the columns of J are the lever arms turned by 90°); ∂q̇/∂q_k = −J⁻¹ (∂J/∂q_k) q̇.
    let (r, t) = (arm.tip - arm.base, arm.tip - arm.elbow);
    let d1 = -Matrix2::new(r.x, t.x, r.y, t.y);
    let d2 = -Matrix2::new(t.x, t.x, t.y, t.y);
    let dq1 = -(j_inv * (d1 * qd))[joint];
    let dq2 = -(j_inv * (d2 * qd))[joint];
    let row = Vector2::new(j_inv[(joint, 0)], j_inv[(joint, 1)]);
    Some(Term {
        c: scale * (max - qd[joint].abs()),
        dq: -scale * sign * Vector2::new(dq1, dq2),
        dv: -scale * sign * row,
        dnu: Vector2::zeros(),
    })
}

/// What [`Bound::holds_with_room`] reads of one sample, computed once for all its
/// bounds: `e × t` (`= det J`, m²), `|e|²|t|²` (m⁴) and `adj(J) ẋ` (m²/s).
#[derive(Clone, Copy, Debug)]
pub struct Room {
    cross: f64,
    e2t2: f64,
    adj_v: Vector2<f64>,
}

impl Room {
    /// The room test's data at `s`.
    #[inline]
    pub fn at(s: &Sample) -> Self {
        let (e, t) = (s.arm.elbow - s.arm.base, s.arm.tip - s.arm.elbow);
        let r = s.arm.tip - s.arm.base;
        // J = [perp(r), perp(t)], so det J = r × t = e × t and
        // adj(J) = [[t.x, t.y], [−r.x, −r.y]] (rows: joints 1 and 2).
        let v = s.v;
        Self {
            cross: e.x * t.y - e.y * t.x,
            e2t2: e.norm_squared() * t.norm_squared(),
            adj_v: Vector2::new(t.x * v.x + t.y * v.y, -(r.x * v.x + r.y * v.y)),
        }
    }
}

/// The planned torque of one sample with its derivatives, shared by both joints'
/// torque bounds ([`Bound::Torque`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueJet {
    /// `Γ`, in N·m.
    pub gamma: Vector2<f64>,
    /// `∂Γ/∂q` at fixed tip velocity and input, in N·m/rad.
    pub dq: Matrix2<f64>,
    /// `∂Γ/∂ẋ`, in N·s.
    pub dv: Matrix2<f64>,
    /// `∂Γ/∂ν = M J⁻¹`, in kg·m.
    pub dnu: Matrix2<f64>,
}

impl TorqueJet {
    /// The jet at `s` for `robot` under gravity `g` (m/s²): `∂Γ/∂ẋ = (∂Γ/∂q̇) J⁻¹` with
    /// `∂Γ/∂q̇` by a central difference of unit steps, exact since `Γ` is quadratic in
    /// `q̇`; `∂Γ/∂q` by a central difference of `ANGLE_STEP`. `None` without an input
    /// (the last sample) or at a singular Jacobian.
    pub fn at(s: &Sample, robot: &Robot, g: f64) -> Option<Self> {
        let nu = s.nu?;
        let q = s.q();
        let j_inv = robot.jacobian(&q).try_inverse()?;
        let qd = j_inv * s.v;
        let (gamma, dnu) = planned_torque(robot, &q, &qd, &nu, g)?;
        let mut d_qd = Matrix2::zeros();
        let mut dq = Matrix2::zeros();
        for k in 0..2 {
            let mut e = Vector2::zeros();
            e[k] = 1.0;
            let plus = planned_torque(robot, &q, &(qd + e), &nu, g)?.0;
            let minus = planned_torque(robot, &q, &(qd - e), &nu, g)?.0;
            d_qd.set_column(k, &(0.5 * (plus - minus)));
            e[k] = ANGLE_STEP;
            let plus = torque_at_tip_speed(robot, &(q + e), &s.v, &nu, g)?;
            let minus = torque_at_tip_speed(robot, &(q - e), &s.v, &nu, g)?;
            dq.set_column(k, &((plus - minus) / (2.0 * ANGLE_STEP)));
        }
        Some(Self {
            gamma,
            dq,
            dv: d_qd * j_inv,
            dnu,
        })
    }

    /// The term of the bound `|Γ_joint| ≤ max` (scaled by `scale`, m per N·m).
    fn term(&self, joint: usize, max: f64, scale: f64) -> Term {
        let sign = -scale * self.gamma[joint].signum();
        let row = |m: &Matrix2<f64>| Vector2::new(m[(joint, 0)], m[(joint, 1)]);
        Term {
            c: scale * (max - self.gamma[joint].abs()),
            dq: sign * row(&self.dq),
            dv: sign * row(&self.dv),
            dnu: sign * row(&self.dnu),
        }
    }
}

/// The regime constraints of one plan: its bounds and their scales, and the estimated
/// arm and gravity the torque bounds read.
#[derive(Clone, Debug, PartialEq)]
pub struct Regime {
    bounds: Vec<(Bound, f64)>,
    /// Some bound reads the joint angles (a joint-angle or a torque bound).
    reads_angles: bool,
    robot: Robot,
    gravity: f64,
    q1_near: f64,
}

impl Regime {
    /// The bounds of `settings` for `robot` (the controller's estimate) starting at `q0`
    /// on its branch, loosened where the fixed ends of the plan already break them:
    /// `s_min` to 90 % of the smallest `|sin q₂|` of `ends` (the targets' poses) and
    /// the start, the speed bound to 110 % of the start's fastest joint `qd0` (rad/s),
    /// a joint's stops (with [`JOINT_MARGIN`]) to the ends' angles, a torque bound
    /// (`(1 − m)·limit`, `m` = [`RegimeSettings::limit_margin`]) up to the holding
    /// torque at the last end.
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
        let fixed = || ends.iter().chain(std::iter::once(q0));
        let least_end = fixed()
            .map(|q| q[1].sin().abs())
            .fold(f64::INFINITY, f64::min);
        let min = settings.sin_q2_min.min(0.9 * least_end);
        let mut bounds = Vec::new();
        if min > 0.0 {
            bounds.push(Bound::Singularity { min, sign });
        }
        for joint in 0..2 {
            let max = settings.speed_bound(joint).max(1.1 * qd0[joint].abs());
            if max.is_finite() {
                bounds.push(Bound::JointSpeed { joint, max });
            }
        }
        for joint in 0..2 {
            let Some([lo, hi]) = settings.joint_limits[joint] else {
                continue;
            };
            let lo = fixed().fold(lo + JOINT_MARGIN, |m, q| m.min(q[joint]));
            let hi = fixed().fold(hi - JOINT_MARGIN, |m, q| m.max(q[joint]));
            bounds.push(Bound::JointAngle { joint, lo, hi });
        }
        let holding = ends.last().map(|q| robot.gravity(q, settings.gravity));
        for joint in 0..2 {
            let Some(limit) = settings.torque_limits[joint] else {
                continue;
            };
            let hold = holding.map_or(0.0, |h| h[joint].abs()).min(limit);
            let max = ((1.0 - settings.limit_margin) * limit).max(hold);
            bounds.push(Bound::Torque { joint, max });
        }
        let reads_angles = bounds
            .iter()
            .any(|b| matches!(b, Bound::JointAngle { .. } | Bound::Torque { .. }));
        let bounds = bounds.into_iter().map(|b| (b, b.scale(robot))).collect();
        Self {
            bounds,
            reads_angles,
            robot: *robot,
            gravity: settings.gravity,
            q1_near: q0[0],
        }
    }

    /// Constraints per planned sample (count).
    pub fn per_sample(&self) -> usize {
        self.bounds.len()
    }

    /// The bounds, each with its scale (m per unit).
    pub fn bounds(&self) -> &[(Bound, f64)] {
        &self.bounds
    }

    /// Some bound depends on the input `ν` (a torque bound).
    pub fn reads_input(&self) -> bool {
        self.bounds
            .iter()
            .any(|(b, _)| matches!(b, Bound::Torque { .. }))
    }

    /// The sample of `arm` with tip velocity `v` (m/s) and input `nu` (m/s²).
    pub fn sample<'a>(
        &self,
        arm: &'a ArmPoints,
        v: Vector2<f64>,
        nu: Option<Vector2<f64>>,
    ) -> Sample<'a> {
        if self.reads_angles {
            Sample::new(arm, v, nu, self.q1_near)
        } else {
            Sample::without_angles(arm, v, nu, self.q1_near)
        }
    }

    /// Bound `b`'s term at `s` ([`Bound::term`] with this regime's dynamics); a torque
    /// bound's jet is computed once per sample into `jet` and read from there.
    pub fn term(&self, b: usize, s: &Sample, jet: &mut Option<TorqueJet>) -> Option<Term> {
        let (bound, scale) = self.bounds.get(b)?;
        if let Bound::Torque { joint, max } = *bound {
            if jet.is_none() {
                *jet = TorqueJet::at(s, &self.robot, self.gravity);
            }
            return jet.map(|j| j.term(joint, max, *scale));
        }
        bound.term(s, (&self.robot, self.gravity), *scale)
    }

    /// Bound `b`'s value at `s` ([`Bound::value`]), in m.
    pub fn value(&self, b: usize, s: &Sample) -> Option<f64> {
        let (bound, scale) = self.bounds.get(b)?;
        bound.value(s, (&self.robot, self.gravity), *scale)
    }

    /// True when every bound at `s` is flat in the augmented Lagrangian: none carries a
    /// multiplier (`lambda`, one per bound) and each holds with room
    /// ([`Bound::holds_with_room`]); [`Regime::values`] would give `+∞` throughout.
    #[inline]
    pub fn flat_at(&self, s: &Sample, lambda: &[f64]) -> bool {
        if lambda.iter().any(|l| *l != 0.0) {
            return false;
        }
        let room = Room::at(s);
        self.bounds.iter().all(|(b, _)| b.holds_with_room(&room))
    }

    /// Every bound's value at `s` ([`Regime::value`], m; `+∞` where undefined) into
    /// `out` (one entry per bound), the joint speeds and the torque that several bounds
    /// read computed once for the sample. A bound without a multiplier (`lambda`, one
    /// per bound, zero) that holds with room ([`Bound::holds_with_room`]) is flat in the
    /// augmented Lagrangian, and its value is not needed: `+∞` there too, as for a
    /// clearance constraint with no obstacle near. Allocates nothing.
    #[inline]
    pub fn values(&self, s: &Sample, lambda: &[f64], out: &mut [f64]) {
        let mut speeds = None;
        let mut torque = None;
        let room = Room::at(s);
        for (((bound, scale), c), l) in self.bounds.iter().zip(out.iter_mut()).zip(lambda) {
            if *l == 0.0 && bound.holds_with_room(&room) {
                *c = f64::INFINITY;
                continue;
            }
            let value = match *bound {
                Bound::JointSpeed { joint, max } => (*speeds
                    .get_or_insert_with(|| s.joint_speeds()))
                .map(|qd| scale * (max - qd[joint].abs())),
                Bound::Torque { joint, max } => (*torque
                    .get_or_insert_with(|| s.torque(&self.robot, self.gravity)))
                .map(|gamma| scale * (max - gamma[joint].abs())),
                _ => bound.value(s, (&self.robot, self.gravity), *scale),
            };
            *c = value.unwrap_or(f64::INFINITY);
        }
    }
}
