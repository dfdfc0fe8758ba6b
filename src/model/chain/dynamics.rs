//! Joint-space dynamics of the chain (eq. 1): `M` by the composite-rigid-body
//! algorithm, `b` and `g` by recursive Newton–Euler, `q̈` by Cholesky (the planar
//! spatial algebra of the [module documentation](super)).

use super::{Chain, JointMatrix, JointVector, Pose, MAX_LINKS};
use nalgebra::{Cholesky, Matrix3, Point2, Vector3};

/// A planar motion vector `(ω, v_O)`: rad/s and m/s (or their rates).
type Motion = Vector3<f64>;
/// A planar force vector `(n_O, f)`: N·m and N.
type Force = Vector3<f64>;

/// `m1 × m2` for motion vectors: `(0, −ω1 v2y + ω2 v1y, ω1 v2x − ω2 v1x)`.
fn cross_motion(m1: &Motion, m2: &Motion) -> Motion {
    Motion::new(
        0.0,
        -m1[0] * m2[2] + m2[0] * m1[2],
        m1[0] * m2[1] - m2[0] * m1[1],
    )
}

/// `m ×* f` for a motion and a force vector: `(v_x f_y − v_y f_x, −ω f_y, ω f_x)`.
fn cross_force(m: &Motion, f: &Force) -> Force {
    Force::new(m[1] * f[2] - m[2] * f[1], -m[0] * f[2], m[0] * f[1])
}

/// The motion subspace of a revolute joint at `p` (m): `(1, p_y, −p_x)`.
fn joint_axis(p: &Point2<f64>) -> Motion {
    Motion::new(1.0, p.y, -p.x)
}

/// Spatial inertia about the world origin of a body of `mass` (kg) with centre of mass
/// `c` (m) and `inertia` (kg·m²) about it.
fn spatial_inertia(mass: f64, c: &Point2<f64>, inertia: f64) -> Matrix3<f64> {
    let (mx, my) = (mass * c.x, mass * c.y);
    Matrix3::new(
        inertia + mass * (c.x * c.x + c.y * c.y),
        -my,
        mx,
        -my,
        mass,
        0.0,
        mx,
        0.0,
        mass,
    )
}

impl Chain {
    /// Spatial inertia of link `i` about the world origin at `pose`.
    fn link_inertia(&self, pose: &Pose, i: usize) -> Matrix3<f64> {
        let l = &self.links[i];
        spatial_inertia(l.mass, &self.center_of_mass(pose, i), l.inertia)
    }

    /// Joint-space inertia matrix `M(q)` (eq. 1), in kg·m², by the composite-rigid-body
    /// algorithm: `M_ij = S_iᵀ I^C_j S_j` (`i ≤ j`) with `I^C_j = Σ_{k ≥ j} I_k`. The
    /// active `n × n` block; zeros outside it.
    pub fn mass_matrix(&self, q: &JointVector) -> JointMatrix {
        let pose = self.pose(q);
        let mut m = JointMatrix::zeros();
        let mut composite = Matrix3::zeros();
        for j in (0..self.n).rev() {
            composite += self.link_inertia(&pose, j);
            let force = composite * joint_axis(&pose.points[j]);
            for i in 0..=j {
                let mij = joint_axis(&pose.points[i]).dot(&force);
                m[(i, j)] = mij;
                m[(j, i)] = mij;
            }
        }
        m
    }

    /// Inverse dynamics by recursive Newton–Euler: the torques (N·m) that give the
    /// accelerations `qdd` (rad/s²) at `(q, q̇)` under gravity `g` (m/s², along −y),
    /// `M q̈ + b + g` of eq. (1).
    pub fn inverse_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
        g: f64,
    ) -> JointVector {
        let pose = self.pose(q);
        let mut forces = [Force::zeros(); MAX_LINKS];
        let mut axes = [Motion::zeros(); MAX_LINKS];
        let (mut v, mut a) = (Motion::zeros(), Motion::new(0.0, 0.0, g));
        for i in 0..self.n {
            let s = joint_axis(&pose.points[i]);
            v += s * qd[i];
            a += s * qdd[i] + cross_motion(&v, &s) * qd[i];
            let inertia = self.link_inertia(&pose, i);
            forces[i] = inertia * a + cross_force(&v, &(inertia * v));
            axes[i] = s;
        }
        let mut tau = JointVector::zeros();
        let mut transmitted = Force::zeros();
        for i in (0..self.n).rev() {
            transmitted += forces[i];
            tau[i] = axes[i].dot(&transmitted);
        }
        tau
    }

    /// Coriolis and centrifugal torques `b(q, q̇)` (eq. 1), in N·m: Newton–Euler with
    /// `q̈ = 0` and no gravity.
    pub fn bias(&self, q: &JointVector, qd: &JointVector) -> JointVector {
        self.inverse_dynamics(q, qd, &JointVector::zeros(), 0.0)
    }

    /// Gravity torques `g(q)` (eq. 1) for gravity `g` (m/s², along −y), in N·m:
    /// Newton–Euler at rest.
    pub fn gravity(&self, q: &JointVector, g: f64) -> JointVector {
        let zero = JointVector::zeros();
        self.inverse_dynamics(q, &zero, &zero, g)
    }

    /// The Cholesky factor of `M(q)` with its inactive block padded by the identity (so
    /// the static 6×6 factorization applies to any `n`), `None` if `M` is not positive
    /// definite (non-physical links).
    pub fn mass_cholesky(&self, q: &JointVector) -> Option<Cholesky<f64, nalgebra::Const<6>>> {
        let mut m = self.mass_matrix(q);
        for k in self.n..MAX_LINKS {
            m[(k, k)] = 1.0;
        }
        Cholesky::new(m)
    }

    /// Forward dynamics: `q̈ = M⁻¹ (Γ − b − g)` (eq. 1) by Cholesky, in rad/s²; zeros if
    /// `M` is not positive definite.
    pub fn forward_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
        g: f64,
    ) -> JointVector {
        let rhs = tau - self.inverse_dynamics(q, qd, &JointVector::zeros(), g);
        self.mass_cholesky(q)
            .map_or_else(JointVector::zeros, |c| c.solve(&rhs))
    }

    /// Kinetic plus potential energy `½ q̇ᵀ M q̇ + Σ m_i g y_ci` at `(q, q̇)` under
    /// gravity `g` (m/s²), in J.
    pub fn energy(&self, q: &JointVector, qd: &JointVector, g: f64) -> f64 {
        let pose = self.pose(q);
        let potential: f64 = (0..self.n)
            .map(|i| self.links[i].mass * g * self.center_of_mass(&pose, i).y)
            .sum();
        0.5 * qd.dot(&(self.mass_matrix(q) * qd)) + potential
    }
}
