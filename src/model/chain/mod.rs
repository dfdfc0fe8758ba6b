//! A planar chain of `n` revolute links (`2 ≤ n ≤ 6`): forward kinematics, Jacobians,
//! joint-space dynamics (eq. 1) by recursive algorithms, and the operational space with
//! both redundancies' decomposition (eqs. 2–4 and 7).
//!
//! Conventions, as for the two-link [`Robot`]: the base joint sits at
//! [`Chain::base`]; `q1` is measured from the +x axis and every `q_i` relative to the
//! previous link, counter-clockwise positive, so link `i`'s absolute angle is
//! `θ_i = q_1 + … + q_i`. Gravity, when on, acts along −y with magnitude `g` (m/s²).
//! Each link's centre of mass lies on its axis at [`Link::com`] from its joint, and its
//! inertia is about that centre of mass. A chain built [from a two-link
//! `Robot`](Chain::from_robot) gives that arm's closed forms to round-off.
//!
//! # Sizes: a fixed maximum, no allocation
//!
//! Every joint-space quantity has the fixed maximum size [`MAX_LINKS`] = 6:
//! [`JointVector`] (`SVector<f64, 6>`), [`JointMatrix`] (6×6) and [`TaskJacobian`]
//! (2×6), with the chain's `n` active entries first and the rest zero (a matrix's
//! inactive rows and columns are zero, and so is a vector's tail; inputs must keep
//! their tails zero too, [`Chain::joint_vector`] builds such a vector from a slice).
//! Every method works on the stack: nalgebra's static matrices, its Cholesky of a
//! 6×6 with the inactive block padded by the identity, and nothing else, so a control
//! step on a [`Chain`] allocates nothing (measured in `tests/no_alloc.rs`). The price is
//! arithmetic on up to 36 zeros of a 6×6 for a 3-link arm, which costs less than the
//! indexing a dynamic size would need at these sizes.
//!
//! # Algorithms (the planar case of Featherstone's spatial algebra)
//!
//! Motion vectors are `(ω, v_O)` (rad/s, and the velocity of the body point at the world
//! origin, m/s), force vectors `(n_O, f)` (moment about the origin, N·m, and force, N),
//! all in the world frame. Joint `i` at world position `p_i` has the motion subspace
//! `S_i = (1, p_i.y, −p_i.x)`, and a link of mass `m`, centre of mass `c` and inertia
//! `I_c` has the spatial inertia about the origin
//!
//! ```text
//! I_O = [[I_c + m|c|², −m c_y, m c_x], [−m c_y, m, 0], [m c_x, 0, m]]
//! ```
//!
//! * `M(q)` by the composite-rigid-body algorithm: `I^C_i = Σ_{k ≥ i} I_k` (a plain sum
//!   in the world frame) and `M_ij = S_iᵀ I^C_j S_j` for `i ≤ j`, O(n²)
//!   ([`Chain::mass_matrix`]).
//! * `b(q, q̇)` and `g(q)` by recursive Newton–Euler, O(n): `V_i = V_{i−1} + S_i q̇_i`,
//!   `A_i = A_{i−1} + S_i q̈_i + (V_i ×) S_i q̇_i` with `A_0 = (0, 0, g)` (gravity as
//!   an upward acceleration of the base), `F_i = I_i A_i + (V_i ×*) I_i V_i`, then
//!   `τ_i = S_iᵀ Σ_{k ≥ i} F_k` ([`Chain::inverse_dynamics`]); `b` is it with
//!   `q̈ = 0, g = 0`, `g(q)` with `q̇ = q̈ = 0`.
//! * `q̈ = M⁻¹(Γ − b − g)` by Cholesky (eq. 1, [`Chain::forward_dynamics`]).
//!
//! The operational space (eqs. 2–4, 7) is in [`OperationalSpace`].

mod dynamics;
mod operational;

pub use operational::OperationalSpace;

use crate::model::arm::{Link, Robot};
use nalgebra::{Point2, SMatrix, SVector, Vector2};

/// The largest number of links a [`Chain`] has (the fixed size of its vectors).
pub const MAX_LINKS: usize = 6;

/// The smallest number of links a [`Chain`] has.
pub const MIN_LINKS: usize = 2;

/// A joint-space vector (angles in rad, rates in rad/s, torques in N·m, …): the
/// chain's `n` entries first, zeros after.
pub type JointVector = SVector<f64, MAX_LINKS>;

/// A joint-space matrix (`M` in kg·m², projectors dimensionless, …): the active
/// `n × n` block top left, zeros elsewhere.
pub type JointMatrix = SMatrix<f64, MAX_LINKS, MAX_LINKS>;

/// A 2 × [`MAX_LINKS`] Jacobian of a point (m/rad): the chain's `n` columns first,
/// zeros after.
pub type TaskJacobian = SMatrix<f64, 2, MAX_LINKS>;

/// Why a [`Chain`] could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// The number of links is outside `MIN_LINKS..=MAX_LINKS`.
    #[error("a chain has {MIN_LINKS} to {MAX_LINKS} links, got {0}")]
    LinkCount(usize),
}

/// A planar chain of `n` revolute links with a fixed base. Two chains are equal when
/// their bases and their `n` links are.
#[derive(Clone, Copy, Debug)]
pub struct Chain {
    /// Position of the base joint in the world, in m.
    pub base: Point2<f64>,
    /// The links, from the base outwards; entries from `n` on are unused.
    links: [Link; MAX_LINKS],
    /// Number of links.
    n: usize,
}

impl PartialEq for Chain {
    fn eq(&self, other: &Self) -> bool {
        self.base == other.base && self.links() == other.links()
    }
}

/// The chain's pose: joint positions (m) and absolute link angles (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// `p_0 = base, p_1, …, p_{n−1}` the joints and `p_n` the tip, in m (entries past
    /// `n` repeat the tip).
    pub points: [Point2<f64>; MAX_LINKS + 1],
    /// Absolute angle `θ_i = q_1 + … + q_i` of each link from +x, in rad.
    pub angles: [f64; MAX_LINKS],
}

/// The unit vector at angle `a` (rad).
fn unit(a: f64) -> Vector2<f64> {
    Vector2::new(a.cos(), a.sin())
}

/// `ẑ × v`: the velocity of a point at offset `v` (m) on a body turning at 1 rad/s.
fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

impl Chain {
    /// A chain of `links` (from the base outwards) with its base joint at `base` (m).
    ///
    /// Errors: fewer than [`MIN_LINKS`] or more than [`MAX_LINKS`] links.
    ///
    /// ```
    /// use trajred::model::arm::Robot;
    /// use trajred::model::chain::Chain;
    /// let robot = Robot::default();
    /// let three = [robot.links[0], robot.links[1], robot.links[1]];
    /// let chain = Chain::new(robot.base, &three).unwrap();
    /// assert_eq!(chain.n(), 3);
    /// assert!((chain.reach() - (1.93 + 2.0 * 1.52)).abs() < 1e-12);
    /// assert!(Chain::new(robot.base, &three[..1]).is_err());
    /// ```
    pub fn new(base: Point2<f64>, links: &[Link]) -> Result<Chain, ChainError> {
        let n = links.len();
        if !(MIN_LINKS..=MAX_LINKS).contains(&n) {
            return Err(ChainError::LinkCount(n));
        }
        let mut all = [links[0]; MAX_LINKS];
        all[..n].copy_from_slice(links);
        Ok(Chain {
            base,
            links: all,
            n,
        })
    }

    /// The two-link arm `robot` as a chain (`n = 2`).
    pub fn from_robot(robot: &Robot) -> Chain {
        let mut links = [robot.links[1]; MAX_LINKS];
        links[0] = robot.links[0];
        Chain {
            base: robot.base,
            links,
            n: 2,
        }
    }

    /// Number of links (and joints).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The links, from the base outwards.
    pub fn links(&self) -> &[Link] {
        &self.links[..self.n]
    }

    /// The same chain with its masses scaled by `mass_scale` and its inertias by
    /// `inertia_scale` (an estimated model under a model error).
    pub fn scaled(&self, mass_scale: f64, inertia_scale: f64) -> Self {
        let mut out = *self;
        for link in &mut out.links {
            *link = link.scaled(mass_scale, inertia_scale);
        }
        out
    }

    /// Reach: the largest distance from the base to the tip, in m.
    pub fn reach(&self) -> f64 {
        self.links().iter().map(|l| l.length).sum()
    }

    /// A [`JointVector`] with `values` first and zeros after (at most [`MAX_LINKS`]
    /// values are read).
    pub fn joint_vector(values: &[f64]) -> JointVector {
        let mut v = JointVector::zeros();
        for (o, x) in v.iter_mut().zip(values) {
            *o = *x;
        }
        v
    }

    /// Forward kinematics: the joint and tip positions and the link angles at `q`.
    pub fn pose(&self, q: &JointVector) -> Pose {
        let mut points = [self.base; MAX_LINKS + 1];
        let mut angles = [0.0; MAX_LINKS];
        let mut theta = 0.0;
        for i in 0..self.n {
            theta += q[i];
            angles[i] = theta;
            points[i + 1] = points[i] + self.links[i].length * unit(theta);
        }
        for i in self.n + 1..=MAX_LINKS {
            points[i] = points[self.n];
        }
        Pose { points, angles }
    }

    /// Position of the end effector (the tip of the last link), in m.
    pub fn tip(&self, q: &JointVector) -> Point2<f64> {
        self.pose(q).points[self.n]
    }

    /// End points of link `i`'s axis (its joint, then the next joint or the tip), in m.
    pub fn link_segment(&self, i: usize, q: &JointVector) -> (Point2<f64>, Point2<f64>) {
        let pose = self.pose(q);
        (pose.points[i], pose.points[i + 1])
    }

    /// Absolute angle of link `i` from the +x axis, `q_1 + … + q_{i+1}`, in rad.
    pub fn link_angle(&self, i: usize, q: &JointVector) -> f64 {
        q.iter().take(i + 1).sum()
    }

    /// World position of link `i`'s centre of mass, in m.
    pub fn center_of_mass(&self, pose: &Pose, i: usize) -> Point2<f64> {
        pose.points[i] + self.links[i].com * unit(pose.angles[i])
    }

    /// Jacobian `∂p/∂q` of a world point `p` rigidly attached to link `i`, in m/rad:
    /// column `k ≤ i` is `ẑ × (p − p_k)`, the others zero.
    pub fn point_jacobian(&self, i: usize, p: &Point2<f64>, q: &JointVector) -> TaskJacobian {
        self.point_jacobian_at(&self.pose(q), i, p)
    }

    /// [`Chain::point_jacobian`] at a pose already computed.
    pub fn point_jacobian_at(&self, pose: &Pose, i: usize, p: &Point2<f64>) -> TaskJacobian {
        let mut j = TaskJacobian::zeros();
        for k in 0..=i.min(self.n - 1) {
            j.set_column(k, &perp(p - pose.points[k]));
        }
        j
    }

    /// End-effector Jacobian `J(q) = ∂tip/∂q` (eq. 3), in m/rad.
    pub fn jacobian(&self, q: &JointVector) -> TaskJacobian {
        let pose = self.pose(q);
        self.point_jacobian_at(&pose, self.n - 1, &pose.points[self.n])
    }

    /// `J̇(q, q̇) q̇`, the velocity-product part of the tip acceleration, in m/s²:
    /// `−Σ_i l_i θ̇_i² (cos θ_i, sin θ_i)` with `θ̇_i = q̇_1 + … + q̇_i`.
    pub fn jacobian_dot_qdot(&self, q: &JointVector, qd: &JointVector) -> Vector2<f64> {
        let (mut theta, mut rate) = (0.0, 0.0);
        let mut acc = Vector2::zeros();
        for i in 0..self.n {
            theta += q[i];
            rate += qd[i];
            acc -= self.links[i].length * rate * rate * unit(theta);
        }
        acc
    }

    /// The smallest singular value of `J(q)`, in m: how far the pose is from a
    /// kinematic singularity (the n-link measure; `l1 l2 |sin q2| / σ_max` for two
    /// links). From the 2×2 `JJᵀ` in closed form.
    pub fn smallest_singular_value(&self, q: &JointVector) -> f64 {
        let j = self.jacobian(q);
        let a = j * j.transpose();
        let (tr, det) = (a.trace(), a.determinant());
        let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
        (0.5 * tr - disc).max(0.0).sqrt()
    }
}
