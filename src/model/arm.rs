//! The two-link planar arm: kinematics, joint-space dynamics (eq. 1) and operational
//! space control (eqs. 2–4).
//!
//! Conventions: the base sits at [`Robot::base`]; `q1` is measured from the +x axis,
//! `q2` relative to link 1, both counter-clockwise positive. Gravity, when on, acts
//! along −y with magnitude `g` (m/s²). Each link's inertia is about its own centre of
//! mass (ERRATA, Table I), and its centre of mass lies on the link axis at
//! [`Link::com`] from the link's joint.
//!
//! Joint-space dynamics (eq. 1): `Γ = M(q) q̈ + b(q, q̇) + g(q)` with
//!
//! ```text
//! M11 = I1 + m1 c1² + I2 + m2 (l1² + c2² + 2 l1 c2 cos q2)
//! M12 = I2 + m2 (c2² + l1 c2 cos q2)
//! M22 = I2 + m2 c2²
//! b   = m2 l1 c2 sin q2 · [−(2 q̇1 q̇2 + q̇2²), q̇1²]
//! g   = g · [(m1 c1 + m2 l1) cos q1 + m2 c2 cos(q1+q2), m2 c2 cos(q1+q2)]
//! ```
//!
//! Operational space (Sec. II, read as in ERRATA): `Λ = (J M⁻¹ Jᵀ)⁻¹`,
//! `μ = Λ (J M⁻¹ b − J̇ q̇)`, `p = Λ J M⁻¹ g`, `F = Λ̂ ν + μ̂ + p̂` (eq. 4) and
//! `Γ = Jᵀ F` (eq. 3).
//!
//! Discrete-time operational space step ([`Robot::operational_space_torque_over_sample`]):
//! a torque held over a control sample `h` gives the tip the acceleration `ν` at the
//! state the torque is computed for, but the state moves during the sample. Evaluating
//! eqs. (2)–(4) at the predicted mid-sample state
//!
//! ```text
//! q̈ₚ = J⁻¹ (ν − J̇ q̇),   q_m = q + h/2 q̇ + h²/8 q̈ₚ,   q̇_m = q̇ + h/2 q̈ₚ,
//! Γ  = Jᵀ(q_m) (Λ(q_m) ν + μ(q_m, q̇_m) + p(q_m))
//! ```
//!
//! makes the mean tip acceleration over the sample `ν` up to `O(h²)` (midpoint rule), so
//! the held torque produces the zero-order-hold motion `x⁺ = x + h ẋ + h²/2 ν`,
//! `ẋ⁺ = ẋ + h ν` that the lifted model plans with.

use nalgebra::{Matrix2, Point2, Vector2};

/// One rigid link of the arm (Table I of the paper for the default values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// Length from this link's joint to the next joint (or the tip), in m.
    pub length: f64,
    /// Distance from this link's joint to its centre of mass, along the link, in m.
    pub com: f64,
    /// Mass, in kg.
    pub mass: f64,
    /// Moment of inertia about the centre of mass, in kg·m².
    pub inertia: f64,
    /// Radius of the link's capsule (collision geometry only, no mass), in m.
    pub radius: f64,
}

/// A two-link planar arm with a fixed base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Robot {
    /// Position of the base joint in the world, in m.
    pub base: Point2<f64>,
    /// The two links, from the base outwards.
    pub links: [Link; 2],
}

impl Default for Robot {
    /// The arm of Table I, with link capsules of radius 1.5 cm and the base at the origin.
    fn default() -> Self {
        Self {
            base: Point2::origin(),
            links: [
                Link {
                    length: 1.93,
                    com: 0.165,
                    mass: 0.31,
                    inertia: 0.0141,
                    radius: 0.015,
                },
                Link {
                    length: 1.52,
                    com: 0.19,
                    mass: 0.34,
                    inertia: 0.0188,
                    radius: 0.015,
                },
            ],
        }
    }
}

/// Sign of the elbow branch for inverse kinematics: the sign of `sin q2`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElbowBranch {
    /// `q2 ∈ (0, π)`: the elbow bends counter-clockwise.
    Positive,
    /// `q2 ∈ (−π, 0)`: the elbow bends clockwise.
    Negative,
}

impl ElbowBranch {
    /// The branch that the joint angles `q` lie on (`q2 = 0` counts as positive).
    pub fn of(q: &Vector2<f64>) -> Self {
        if q[1].sin() >= 0.0 {
            Self::Positive
        } else {
            Self::Negative
        }
    }
}

impl Link {
    /// The same link with its mass scaled by `mass_scale` and its inertia by
    /// `inertia_scale` (an estimated model under a model error).
    pub fn scaled(&self, mass_scale: f64, inertia_scale: f64) -> Self {
        Self {
            mass: self.mass * mass_scale,
            inertia: self.inertia * inertia_scale,
            ..*self
        }
    }
}

impl Robot {
    /// The same arm with its masses scaled by `mass_scale` and its inertias by
    /// `inertia_scale` (the controller's estimated model under a model error).
    pub fn scaled(&self, mass_scale: f64, inertia_scale: f64) -> Self {
        let mut out = *self;
        for link in &mut out.links {
            *link = link.scaled(mass_scale, inertia_scale);
        }
        out
    }

    /// Reach of the arm: the largest distance from the base to the tip, in m.
    pub fn reach(&self) -> f64 {
        self.links[0].length + self.links[1].length
    }

    /// Position of the elbow (joint 2), in m.
    pub fn elbow(&self, q: &Vector2<f64>) -> Point2<f64> {
        let l1 = self.links[0].length;
        self.base + l1 * Vector2::new(q[0].cos(), q[0].sin())
    }

    /// Position of the end-effector (the tip of link 2), in m.
    pub fn tip(&self, q: &Vector2<f64>) -> Point2<f64> {
        let l2 = self.links[1].length;
        let a = q[0] + q[1];
        self.elbow(q) + l2 * Vector2::new(a.cos(), a.sin())
    }

    /// End points of link `i`'s axis (joint, then next joint or tip), in m.
    pub fn link_segment(&self, i: usize, q: &Vector2<f64>) -> (Point2<f64>, Point2<f64>) {
        if i == 0 {
            (self.base, self.elbow(q))
        } else {
            (self.elbow(q), self.tip(q))
        }
    }

    /// Absolute angle of link `i` from the +x axis, in rad.
    pub fn link_angle(&self, i: usize, q: &Vector2<f64>) -> f64 {
        if i == 0 {
            q[0]
        } else {
            q[0] + q[1]
        }
    }

    /// End-effector Jacobian `J(q) = ∂tip/∂q` (eq. 3), in m/rad.
    pub fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        self.point_jacobian(1, &self.tip(q), q)
    }

    /// Jacobian `∂p/∂q` of a world point `p` rigidly attached to link `i`, in m/rad.
    pub fn point_jacobian(&self, i: usize, p: &Point2<f64>, q: &Vector2<f64>) -> Matrix2<f64> {
        // A revolute joint at `o` moves `p` with velocity ω × (p − o) = perp(p − o) ω.
        let perp = |v: Vector2<f64>| Vector2::new(-v.y, v.x);
        let c1 = perp(p - self.base);
        let c2 = if i == 0 {
            Vector2::zeros()
        } else {
            perp(p - self.elbow(q))
        };
        Matrix2::from_columns(&[c1, c2])
    }

    /// `J̇(q, q̇) q̇`, the velocity-product part of the end-effector acceleration, in m/s².
    pub fn jacobian_dot_qdot(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Vector2<f64> {
        let [l1, l2] = [self.links[0].length, self.links[1].length];
        let a = q[0] + q[1];
        let w1 = qd[0];
        let w12 = qd[0] + qd[1];
        Vector2::new(
            -l1 * q[0].cos() * w1 * w1 - l2 * a.cos() * w12 * w12,
            -l1 * q[0].sin() * w1 * w1 - l2 * a.sin() * w12 * w12,
        )
    }

    /// Closed-form inverse kinematics of the tip position `x` on the given elbow branch,
    /// with `q1` unwrapped to lie within π of `q1_near`. `None` when `x` is out of reach.
    pub fn inverse_kinematics(
        &self,
        x: &Point2<f64>,
        branch: ElbowBranch,
        q1_near: f64,
    ) -> Option<Vector2<f64>> {
        let [l1, l2] = [self.links[0].length, self.links[1].length];
        let r = x - self.base;
        let c2 = (r.norm_squared() - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&c2) {
            return None;
        }
        let s2 = match branch {
            ElbowBranch::Positive => (1.0 - c2 * c2).sqrt(),
            ElbowBranch::Negative => -(1.0 - c2 * c2).sqrt(),
        };
        let q2 = s2.atan2(c2);
        let mut q1 = r.y.atan2(r.x) - (l2 * s2).atan2(l1 + l2 * c2);
        let tau = std::f64::consts::TAU;
        q1 -= tau * ((q1 - q1_near) / tau).round();
        Some(Vector2::new(q1, q2))
    }

    /// Joint-space inertia matrix `M(q)` (eq. 1), in kg·m².
    pub fn mass_matrix(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        let [a, b] = self.links;
        let c = q[1].cos();
        let m22 = b.inertia + b.mass * b.com * b.com;
        let m12 = m22 + b.mass * a.length * b.com * c;
        let m11 = a.inertia
            + a.mass * a.com * a.com
            + b.inertia
            + b.mass * (a.length * a.length + b.com * b.com + 2.0 * a.length * b.com * c);
        Matrix2::new(m11, m12, m12, m22)
    }

    /// Coriolis and centrifugal torques `b(q, q̇)` (eq. 1), in N·m.
    pub fn bias(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Vector2<f64> {
        let [a, b] = self.links;
        let hq = b.mass * a.length * b.com * q[1].sin();
        Vector2::new(
            -hq * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            hq * qd[0] * qd[0],
        )
    }

    /// Gravity torques `g(q)` (eq. 1) for gravity `g` (m/s², along −y), in N·m.
    pub fn gravity(&self, q: &Vector2<f64>, g: f64) -> Vector2<f64> {
        let [a, b] = self.links;
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let g2 = b.mass * b.com * c12 * g;
        Vector2::new((a.mass * a.com + b.mass * a.length) * c1 * g + g2, g2)
    }

    /// Forward dynamics: `q̈ = M⁻¹ (Γ − b − g)` (eq. 1), in rad/s².
    pub fn forward_dynamics(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
        g: f64,
    ) -> Vector2<f64> {
        let m = self.mass_matrix(q);
        let rhs = tau - self.bias(q, qd) - self.gravity(q, g);
        m.lu().solve(&rhs).unwrap_or_else(Vector2::zeros)
    }

    /// Eq. (1) integrated over one sample of `h` (s) with the torque `tau` (N·m) held,
    /// by `sub` classical Runge–Kutta (RK4) steps of `h/sub`, under gravity `g`
    /// (m/s²): the state `(q, q̇)` at the end of the sample, in rad and rad/s. The
    /// reference integrator of the engine checks (`trajred dynamics`, the tests).
    pub fn rk4_hold(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
        g: f64,
        h: f64,
        sub: usize,
    ) -> (Vector2<f64>, Vector2<f64>) {
        let f = |q: &Vector2<f64>, qd: &Vector2<f64>| (*qd, self.forward_dynamics(q, qd, tau, g));
        let (mut q, mut qd, d) = (*q, *qd, h / sub as f64);
        for _ in 0..sub {
            let (k1q, k1v) = f(&q, &qd);
            let (k2q, k2v) = f(&(q + 0.5 * d * k1q), &(qd + 0.5 * d * k1v));
            let (k3q, k3v) = f(&(q + 0.5 * d * k2q), &(qd + 0.5 * d * k2v));
            let (k4q, k4v) = f(&(q + d * k3q), &(qd + d * k3v));
            q += d / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
            qd += d / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        (q, qd)
    }

    /// Kinetic plus potential energy at the state `(q, q̇)` under gravity `g`, in J.
    pub fn energy(&self, q: &Vector2<f64>, qd: &Vector2<f64>, g: f64) -> f64 {
        let [a, b] = self.links;
        let kinetic = 0.5 * qd.dot(&(self.mass_matrix(q) * qd));
        let y1 = a.com * q[0].sin();
        let y2 = a.length * q[0].sin() + b.com * (q[0] + q[1]).sin();
        kinetic + g * (a.mass * y1 + b.mass * y2)
    }

    /// Operational space control (eqs. 2–4): the joint torques `Γ = Jᵀ (Λν + μ + p)` that
    /// give the tip the acceleration `ν` (m/s²) under this (estimated) model, in N·m.
    ///
    /// For `m = n` this equals `M J⁻¹ (ν − J̇q̇) + b + g` (ERRATA, Sec. II). `None` at a
    /// kinematic singularity (`sin q2 = 0`), where `Λ` does not exist.
    pub fn operational_space_torque(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        nu: &Vector2<f64>,
        g: f64,
    ) -> Option<Vector2<f64>> {
        let j = self.jacobian(q);
        let m_inv = self.mass_matrix(q).try_inverse()?;
        let lambda = (j * m_inv * j.transpose()).try_inverse()?;
        let mu = lambda * (j * m_inv * self.bias(q, qd) - self.jacobian_dot_qdot(q, qd));
        let p = lambda * j * m_inv * self.gravity(q, g);
        let force = lambda * nu + mu + p;
        Some(j.transpose() * force)
    }
}

impl Robot {
    /// The discrete-time operational space step: the torque (N·m), held over a control
    /// sample of `h` s, whose mean tip acceleration over the sample is `ν` (m/s²) under
    /// this (estimated) model. Eqs. (2)–(4) evaluated at the predicted mid-sample state
    /// `q_m = q + h/2 q̇ + h²/8 q̈ₚ`, `q̇_m = q̇ + h/2 q̈ₚ` with `q̈ₚ = J⁻¹(ν − J̇q̇)` (the
    /// [module documentation](self)). `h = 0` gives
    /// [`Robot::operational_space_torque`]. `None` at a kinematic singularity of the
    /// current or the mid-sample pose. Allocates nothing.
    pub fn operational_space_torque_over_sample(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        nu: &Vector2<f64>,
        g: f64,
        h: f64,
    ) -> Option<Vector2<f64>> {
        let qdd = self.jacobian(q).try_inverse()? * (nu - self.jacobian_dot_qdot(q, qd));
        let q_mid = q + 0.5 * h * qd + 0.125 * h * h * qdd;
        let qd_mid = qd + 0.5 * h * qdd;
        self.operational_space_torque(&q_mid, &qd_mid, nu, g)
    }
}

/// Below this `|sin q2|` the arm counts as near a kinematic singularity and
/// [`Robot::guarded_joint_acceleration`] damps the inverse of `J`. For the two-link arm
/// `|det J| = l1 l2 |sin q2|` (the exact case; `σ_min(J)` for n links): 0.05 is
/// `|det J|` ≤ 0.147 m² on the default arm, the elbow within 2.9° of straight or folded.
pub const SINGULAR_SIN_Q2: f64 = 0.05;

/// The damping `λ` (m) of the inverse of `J` at a singular pose (`sin q2 = 0`); it
/// falls to 0 at [`SINGULAR_SIN_Q2`] as `λ² = λ₀² (1 − (sin q2 / s̄)²)`, so the damped
/// inverse `Jᵀ(JJᵀ + λ²I)⁻¹` has a gain of at most `1/(2λ)` = 10 rad/m there.
pub const SINGULAR_DAMPING_M: f64 = 0.05;

impl Robot {
    /// How far the pose `q` is from a kinematic singularity: `|sin q2|` (the two-link
    /// exact case of `σ_min(J)`, `|det J| = l1 l2 |sin q2|`).
    pub fn singularity_measure(&self, q: &Vector2<f64>) -> f64 {
        q[1].sin().abs()
    }

    /// The joint accelerations (rad/s²) that give the tip the acceleration `ν` (m/s²),
    /// `q̈ = J⁻¹(ν − J̇q̇)`, guarded: below [`SINGULAR_SIN_Q2`] the damped inverse
    /// `Jᵀ(JJᵀ + λ²I)⁻¹` ([`SINGULAR_DAMPING_M`]) instead of `J⁻¹`, and the result
    /// scaled down along its direction so that `|q̈₁|, |q̈₂| ≤ bound` (rad/s²). Finite and
    /// bounded at every pose for a finite state and command; equal to the exact `q̈`
    /// where that is within the bound and the pose is not near a singularity.
    pub fn guarded_joint_acceleration(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        nu: &Vector2<f64>,
        bound: f64,
    ) -> Vector2<f64> {
        let j = self.jacobian(q);
        let rhs = nu - self.jacobian_dot_qdot(q, qd);
        let s = self.singularity_measure(q);
        let lambda2 = if s < SINGULAR_SIN_Q2 {
            SINGULAR_DAMPING_M.powi(2) * (1.0 - (s / SINGULAR_SIN_Q2).powi(2))
        } else {
            0.0
        };
        let qdd = if lambda2 > 0.0 {
            let jjt = j * j.transpose() + Matrix2::identity() * lambda2;
            jjt.try_inverse()
                .map_or_else(Vector2::zeros, |inv| j.transpose() * (inv * rhs))
        } else {
            j.try_inverse().map_or_else(Vector2::zeros, |inv| inv * rhs)
        };
        let peak = qdd.amax();
        if !peak.is_finite() {
            return Vector2::zeros();
        }
        if peak > bound {
            qdd * (bound / peak)
        } else {
            qdd
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_start_tip_matches_brief() {
        // Brief: q0 = (π/4, π/2) puts the end-effector at ≈ (0.290, 2.440) m.
        let r = Robot::default();
        let q = Vector2::new(std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2);
        let t = r.tip(&q);
        assert!(
            (t.x - 0.290).abs() < 1e-3 && (t.y - 2.440).abs() < 1e-3,
            "{t}"
        );
    }

    #[test]
    fn inverse_kinematics_inverts_forward() {
        let r = Robot::default();
        for &(a, b) in &[(0.3, 1.2), (2.0, -0.7), (-1.0, 2.5), (0.785, 1.571)] {
            let q = Vector2::new(a, b);
            let back = r
                .inverse_kinematics(&r.tip(&q), ElbowBranch::of(&q), a)
                .unwrap();
            assert!((back - q).norm() < 1e-12, "{q} -> {back}");
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let r = Robot::default();
        let q = Vector2::new(0.4, 1.1);
        let j = r.jacobian(&q);
        let eps = 1e-6;
        for k in 0..2 {
            let mut dq = Vector2::zeros();
            dq[k] = eps;
            let fd = (r.tip(&(q + dq)) - r.tip(&(q - dq))) / (2.0 * eps);
            assert!((fd - j.column(k)).norm() < 1e-8);
        }
    }

    #[test]
    fn operational_space_torque_gives_the_commanded_tip_acceleration() {
        let r = Robot::default();
        let q = Vector2::new(0.7, 1.3);
        let qd = Vector2::new(0.8, -1.9);
        let nu = Vector2::new(0.3, -2.0);
        let tau = r.operational_space_torque(&q, &qd, &nu, 9.81).unwrap();
        let qdd = r.forward_dynamics(&q, &qd, &tau, 9.81);
        let acc = r.jacobian(&q) * qdd + r.jacobian_dot_qdot(&q, &qd);
        assert!((acc - nu).norm() < 1e-10, "{acc} vs {nu}");
    }

    #[test]
    fn the_mid_sample_step_gives_the_zero_order_hold_tip_motion() {
        // Reference: the tip's zero-order-hold motion x⁺ = x + h ẋ + h²/2 ν, ẋ⁺ = ẋ + h ν
        // that the lifted model plans with, against the arm integrated exactly (RK4,
        // 100 steps) under the held torque. With the mean tip acceleration over the
        // sample equal to ν up to O(h²), the mid-sample step leaves an O(h³) velocity
        // miss, where the plain step (the torque of the sample's start state) leaves
        // O(h²); both leave O(h³) in position (midpoint rule: h³/12·ẍ' against h³/6·ẍ').
        let r = Robot::default();
        let q = Vector2::new(0.7, 1.3);
        let qd = Vector2::new(2.0, -3.0);
        let nu = Vector2::new(3.0, -20.0);
        let (x, v) = (r.tip(&q), r.jacobian(&q) * qd);
        let miss = |tau: Vector2<f64>, h: f64| {
            let (q1, qd1) = r.rk4_hold(&q, &qd, &tau, 9.81, h, 100);
            (
                (r.jacobian(&q1) * qd1 - (v + h * nu)).norm(),
                (r.tip(&q1) - (x + h * v + 0.5 * h * h * nu)).norm(),
            )
        };
        let mut last: Option<f64> = None;
        for h in [2e-3, 1e-3] {
            let mid = r
                .operational_space_torque_over_sample(&q, &qd, &nu, 9.81, h)
                .unwrap();
            let plain = r.operational_space_torque(&q, &qd, &nu, 9.81).unwrap();
            let ((v_mid, x_mid), (v_plain, x_plain)) = (miss(mid, h), miss(plain, h));
            assert!(
                v_mid < 0.05 * v_plain,
                "h = {h}: velocity miss {v_mid:e} vs {v_plain:e}"
            );
            assert!(
                x_mid < 0.7 * x_plain,
                "h = {h}: position miss {x_mid:e} vs {x_plain:e}"
            );
            if let Some(prev) = last {
                let order = (prev / v_mid).log2();
                assert!(order > 2.7, "velocity miss order {order}");
            }
            last = Some(v_mid);
        }
        let at_zero = r.operational_space_torque_over_sample(&q, &qd, &nu, 9.81, 0.0);
        assert_eq!(at_zero, r.operational_space_torque(&q, &qd, &nu, 9.81));
    }

    #[test]
    fn the_guarded_joint_acceleration_is_finite_and_bounded_at_a_singular_pose() {
        // |sin q2| = 1e-6: J⁻¹ would ask for ~1e6 times the command.
        let r = Robot::default();
        let q = Vector2::new(0.3, 1e-6);
        let qd = Vector2::new(2.0, -3.0);
        let nu = Vector2::new(50.0, -80.0);
        let qdd = r.guarded_joint_acceleration(&q, &qd, &nu, 1000.0);
        assert!(
            qdd.iter().all(|a| a.is_finite()) && qdd.amax() <= 1000.0,
            "{qdd}"
        );
        let exact = r.jacobian(&q).try_inverse().unwrap() * (nu - r.jacobian_dot_qdot(&q, &qd));
        assert!(exact.amax() > 1e5, "{exact}");
        // Away from singularities and within the bound: the exact inverse.
        let q = Vector2::new(0.7, 1.3);
        let exact = r.jacobian(&q).try_inverse().unwrap() * (nu - r.jacobian_dot_qdot(&q, &qd));
        assert_eq!(r.guarded_joint_acceleration(&q, &qd, &nu, 1000.0), exact);
    }
}
