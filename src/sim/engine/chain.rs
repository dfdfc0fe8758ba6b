//! The n-link chain in Rapier: a fixed root and `n` revolute multibody joints, built
//! and driven exactly as the two-link [`Engine`](super::Engine) is (see the module
//! documentation of [`super`]): link `i`'s body frame at its joint, +x along the link,
//! mass properties set explicitly, capsule colliders of density 0, joint damping
//! zeroed, self-contacts off; joint torque `τ_j` acts as `+τ_j` on link `j` and `−τ_j`
//! on link `j − 1`, so link `i`'s body gets `τ_i − τ_{i+1}`. Static obstacles
//! ([`ChainEngine::with_obstacles`]) are fixed colliders whose contacts with the links
//! are detected, never resolved, as the two-link engine's are.

mod moving;
pub use moving::ObstaclePoses;

use nalgebra::Point2;
use rapier2d::prelude::*;

use super::physics::{self, Physics};
use super::{check_link, to_vec, EngineError, ARM_SOLVER, MAX_SUBSTEPS, OBSTACLE_SOLVER};
use crate::geometry::obstacle::Obstacle;
use crate::model::chain::{Chain, JointMatrix, JointVector, MAX_LINKS};

/// An n-link chain simulated by Rapier (f64, reduced coordinates).
pub struct ChainEngine {
    gravity: Vector,
    params: IntegrationParameters,
    physics: Physics,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    multibody_joints: MultibodyJointSet,
    /// The link bodies, from the base outwards.
    links: Vec<RigidBodyHandle>,
    /// The multibody joints, root → link 1 first.
    joints: Vec<MultibodyJointHandle>,
    /// The links' capsule colliders, from the base outwards.
    link_colliders: Vec<ColliderHandle>,
    /// The obstacles' fixed colliders, in the order given.
    obstacle_colliders: Vec<ColliderHandle>,
    /// Per joint, its child link's internal id and generalized-coordinate index.
    layout: Vec<(usize, usize)>,
    /// Joint accelerations of the last step, rad/s².
    last_acceleration: JointVector,
    /// Per joint, the motor's torque limit, in N·m (`None`: none).
    torque_limits: [Option<f64>; MAX_LINKS],
    /// The torque applied over the last step (after saturation), in N·m.
    last_applied: JointVector,
}

/// Checks the inputs of [`ChainEngine::new`].
fn check_inputs(chain: &Chain, q0: &JointVector, dt: f64, gravity: f64) -> Result<(), EngineError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(EngineError::InvalidTimeStep(dt));
    }
    if !gravity.is_finite() {
        return Err(EngineError::NonFinite("gravity"));
    }
    if !q0.iter().all(|q| q.is_finite()) {
        return Err(EngineError::NonFinite("initial joint angles"));
    }
    if !(chain.base.x.is_finite() && chain.base.y.is_finite()) {
        return Err(EngineError::NonFinite("base position"));
    }
    for (i, link) in chain.links().iter().enumerate() {
        check_link(link, i)?;
    }
    Ok(())
}

impl ChainEngine {
    /// Builds the chain at joint angles `q0` (rad), at rest, under gravity `gravity`
    /// (m/s², along −y), one control sample `dt` (s) per [`ChainEngine::step`] with
    /// the default substeps.
    ///
    /// Errors: a non-positive or non-finite `dt`, non-finite `q0`/`gravity`/base, a link
    /// with a non-physical parameter, or Rapier refusing a joint.
    pub fn new(
        chain: &Chain,
        q0: &JointVector,
        dt: f64,
        gravity: f64,
    ) -> Result<Self, EngineError> {
        check_inputs(chain, q0, dt, gravity)?;
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let mut parent = bodies.insert(RigidBodyBuilder::fixed().translation(to_vec(&chain.base)));
        let pose = chain.pose(q0);
        let (mut links, mut joints, mut link_colliders) = (Vec::new(), Vec::new(), Vec::new());
        for (i, link) in chain.links().iter().enumerate() {
            let mprops = MassProperties::new(Vector::new(link.com, 0.0), link.mass, link.inertia);
            let body = RigidBodyBuilder::dynamic()
                .pose(Pose::new(to_vec(&pose.points[i]), pose.angles[i]))
                .additional_mass_properties(mprops)
                .can_sleep(false)
                .ccd_enabled(false)
                .build();
            let handle = bodies.insert(body);
            let capsule = ColliderBuilder::capsule_from_endpoints(
                Vector::ZERO,
                Vector::new(link.length, 0.0),
                link.radius,
            )
            .density(0.0)
            .solver_groups(ARM_SOLVER)
            .build();
            link_colliders.push(colliders.insert_with_parent(capsule, handle, &mut bodies));
            let anchor = if i == 0 {
                0.0
            } else {
                chain.links()[i - 1].length
            };
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(anchor, 0.0))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false);
            joints.push(
                multibody_joints
                    .insert(parent, handle, joint, true)
                    .ok_or(EngineError::Build("inserting a joint of the chain"))?,
            );
            links.push(handle);
            parent = handle;
        }
        for &h in &links {
            if let Some(rb) = bodies.get_mut(h) {
                rb.recompute_mass_properties_from_colliders(&colliders);
            }
        }
        let mut engine = ChainEngine {
            gravity: Vector::new(0.0, -gravity),
            params: physics::integration_parameters(dt),
            physics: Physics::new(),
            bodies,
            colliders,
            multibody_joints,
            links,
            joints,
            link_colliders,
            obstacle_colliders: Vec::new(),
            layout: Vec::new(),
            last_acceleration: JointVector::zeros(),
            torque_limits: [None; MAX_LINKS],
            last_applied: JointVector::zeros(),
        };
        engine.collapse_root(chain.n())?;
        engine.set_state(q0, &JointVector::zeros());
        Ok(engine)
    }

    /// Collapses the multibody's root (it starts as a free joint), drops the default
    /// joint damping, turns self-contacts off and reads the layout of the `n` DoFs.
    fn collapse_root(&mut self, n: usize) -> Result<(), EngineError> {
        let (mb, _) = self
            .multibody_joints
            .get_mut(self.joints[0])
            .ok_or(EngineError::Build("finding the chain's multibody"))?;
        mb.forward_kinematics(&self.bodies, true);
        mb.set_self_contacts_enabled(false);
        mb.damping_mut().fill(0.0);
        let mut layout = Vec::with_capacity(n);
        for &j in &self.joints {
            let (mb, id) = self
                .multibody_joints
                .get(j)
                .ok_or(EngineError::Build("finding a joint of the chain"))?;
            let aid = mb.link(id).map(|l| l.assembly_id());
            match aid {
                Some(aid) if mb.ndofs() == n && aid < n => layout.push((id, aid)),
                _ => return Err(EngineError::Build("the chain is not an n-DoF chain")),
            }
        }
        self.layout = layout;
        Ok(())
    }

    /// The same engine with the static `obstacles` as fixed colliders (contacts with
    /// the links detected, never resolved); the narrow phase sees them from the next
    /// step. Errors: an obstacle parry cannot build.
    pub fn with_obstacles(mut self, obstacles: &[Obstacle]) -> Result<Self, EngineError> {
        let shapes = obstacles
            .iter()
            .enumerate()
            .map(|(index, o)| {
                o.parry_shape()
                    .ok_or(EngineError::InvalidObstacle { index })
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (pose, shape) in shapes {
            let collider = ColliderBuilder::new(shape)
                .position(pose)
                .solver_groups(OBSTACLE_SOLVER)
                .build();
            self.obstacle_colliders
                .push(self.colliders.insert(collider));
        }
        let (q, qd) = self.state();
        self.set_state(&q, &qd);
        Ok(self)
    }

    /// `true` if Rapier's narrow phase holds a link–obstacle contact point with
    /// `dist <= 0`; after [`ChainEngine::step`] it describes the poses before that
    /// step's integration, as [`Engine::in_contact`](super::Engine::in_contact) does.
    pub fn in_contact(&self) -> bool {
        physics::in_contact(
            &self.physics.narrow_phase,
            &self.link_colliders,
            &self.obstacle_colliders,
        )
    }

    /// The deepest link–obstacle penetration, in m (≥ 0), with the timing of
    /// [`ChainEngine::in_contact`].
    pub fn deepest_penetration(&self) -> f64 {
        physics::deepest_penetration(
            &self.physics.narrow_phase,
            &self.link_colliders,
            &self.obstacle_colliders,
        )
    }

    /// The same engine with `substeps` solver substeps per control sample (each of
    /// `dt / substeps`). Errors: a count outside `1..=MAX_SUBSTEPS`.
    pub fn with_substeps(mut self, substeps: usize) -> Result<Self, EngineError> {
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            return Err(EngineError::InvalidSubsteps(substeps));
        }
        self.params.num_solver_iterations = substeps;
        Ok(self)
    }

    /// The same engine with motors that saturate at `torque` (N·m per joint, `None`: no
    /// limit) and end stops at `joints` (`[lo, hi]` in rad per joint, its own angle,
    /// `None`: none), as [`Engine::with_limits`](super::Engine::with_limits) sets them:
    /// Rapier's multibody joint limits on each revolute axis (a joint driven into its
    /// stop overshoots a little before it rests there). Entries past `n` are ignored.
    ///
    /// Errors: a limit that is not finite, a torque limit ≤ 0 or stops with `lo ≥ hi`.
    pub fn with_limits(
        mut self,
        torque: &[Option<f64>],
        joints: &[Option<[f64; 2]>],
    ) -> Result<Self, EngineError> {
        let n = self.n();
        if torque
            .iter()
            .take(n)
            .flatten()
            .any(|l| !(l.is_finite() && *l > 0.0))
        {
            return Err(EngineError::NonFinite("torque limit (> 0)"));
        }
        let bad = |[lo, hi]: &[f64; 2]| !(lo.is_finite() && hi.is_finite() && lo < hi);
        if joints.iter().take(n).flatten().any(bad) {
            return Err(EngineError::NonFinite("joint limits (lo < hi)"));
        }
        for (slot, l) in self.torque_limits.iter_mut().zip(torque.iter().take(n)) {
            *slot = *l;
        }
        for (j, stops) in joints.iter().enumerate().take(n) {
            let Some(stops) = stops else { continue };
            let id = self.layout[j].0;
            let link = self
                .multibody_joints
                .get_mut(self.joints[j])
                .and_then(|(mb, _)| mb.link_mut(id))
                .ok_or(EngineError::Build("finding a joint to limit"))?;
            link.joint.data.set_limits(JointAxis::AngX, *stops);
        }
        Ok(self)
    }

    /// The torque the motors applied over the last [`ChainEngine::step`] (the command
    /// saturated at the limits), in N·m; zero before the first step.
    pub fn last_applied_torque(&self) -> JointVector {
        self.last_applied
    }

    /// Number of links (and joints).
    pub fn n(&self) -> usize {
        self.links.len()
    }

    /// Applies joint torques `tau` (N·m, entries past `n` ignored) held over one control
    /// sample and advances (one pipeline step; link `i`'s body gets `τ_i − τ_{i+1}`).
    /// Each joint's torque is first saturated at its motor's limit
    /// ([`ChainEngine::with_limits`], [`crate::sim::limits::saturate_chain`]); what was
    /// applied is [`ChainEngine::last_applied_torque`].
    pub fn step(&mut self, tau: &JointVector) {
        let qd_before = self.qd();
        let n = self.n();
        let (tau, _) = crate::sim::limits::saturate_chain(tau, &self.torque_limits[..n]);
        self.last_applied = tau;
        for (i, h) in self.links.iter().enumerate() {
            let next = if i + 1 < n { tau[i + 1] } else { 0.0 };
            if let Some(rb) = self.bodies.get_mut(*h) {
                rb.reset_torques(false);
                rb.add_torque(tau[i] - next, false);
            }
        }
        self.pipeline_step();
        self.last_acceleration = (self.qd() - qd_before) / self.params.dt;
    }

    fn pipeline_step(&mut self) {
        self.physics.step(
            self.gravity,
            &self.params,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.multibody_joints,
        );
    }

    /// Joint angles (rad, each relative to the previous link, not wrapped) and
    /// velocities (rad/s), read from the multibody; NaN if it cannot be found.
    pub fn state(&self) -> (JointVector, JointVector) {
        let (mut q, mut qd) = (JointVector::zeros(), JointVector::zeros());
        let Some((mb, _)) = self.multibody_joints.get(self.joints[0]) else {
            return (q.add_scalar(f64::NAN), qd.add_scalar(f64::NAN));
        };
        for (j, &(id, aid)) in self.layout.iter().enumerate() {
            q[j] = mb.link(id).map_or(f64::NAN, |l| l.joint().coords().z);
            qd[j] = mb
                .generalized_velocity()
                .get(aid)
                .copied()
                .unwrap_or(f64::NAN);
        }
        (q, qd)
    }

    /// Joint velocities (rad/s).
    pub fn qd(&self) -> JointVector {
        self.state().1
    }

    /// Sets the joint state (angles `q` in rad, velocities `qd` in rad/s) and updates
    /// the link poses and body velocities (then a zero-length pipeline step refreshes
    /// the colliders), as [`Engine::set_state`](super::Engine::set_state) does.
    pub fn set_state(&mut self, q: &JointVector, qd: &JointVector) {
        let (q_now, _) = self.state();
        let Some((mb, _)) = self.multibody_joints.get_mut(self.joints[0]) else {
            return;
        };
        let n = self.layout.len();
        let mut disp = [0.0; crate::model::chain::MAX_LINKS];
        for (j, &(_, aid)) in self.layout.iter().enumerate() {
            disp[aid] = q[j] - q_now[j];
        }
        mb.apply_displacements(&disp[..n]);
        {
            let mut v = mb.generalized_velocity_mut();
            for (j, &(_, aid)) in self.layout.iter().enumerate() {
                v[aid] = qd[j];
            }
        }
        mb.forward_kinematics(&self.bodies, false);
        mb.update_rigid_bodies(&mut self.bodies, true);
        let mb = &*mb;
        for (h, &(id, _)) in self.links.iter().zip(&self.layout) {
            let jac = mb.body_jacobian(id);
            let mut vel = [0.0; 3];
            for (row, out) in vel.iter_mut().enumerate() {
                *out = self
                    .layout
                    .iter()
                    .enumerate()
                    .map(|(j, &(_, aid))| jac[(row, aid)] * qd[j])
                    .sum();
            }
            if let Some(rb) = self.bodies.get_mut(*h) {
                rb.set_linvel(Vector::new(vel[0], vel[1]), false);
                rb.set_angvel(vel[2], false);
            }
        }
        let dt = self.params.dt;
        self.params.dt = 0.0;
        self.pipeline_step();
        self.params.dt = dt;
        self.last_acceleration = JointVector::zeros();
    }

    /// Rapier's own joint-space mass matrix `M(q)` (kg·m², joint order, the active
    /// block of a [`JointMatrix`]) at the current state, read as
    /// [`Engine::mass_matrix`](super::Engine::mass_matrix) reads it. NaN if the
    /// multibody cannot be found.
    pub fn mass_matrix(&mut self) -> JointMatrix {
        let n = self.layout.len();
        let Some((mb, _)) = self.multibody_joints.get_mut(self.joints[0]) else {
            return JointMatrix::from_element(f64::NAN);
        };
        let m = physics::assembled_mass_matrix(mb, &self.bodies);
        if m.nrows() != n || m.ncols() != n {
            return JointMatrix::from_element(f64::NAN);
        }
        let mut out = JointMatrix::zeros();
        for (r, &(_, ar)) in self.layout.iter().enumerate() {
            for (c, &(_, ac)) in self.layout.iter().enumerate() {
                out[(r, c)] = m[(ar, ac)];
            }
        }
        out
    }

    /// Joint accelerations of the last step, `(q̇_after − q̇_before)/dt`, in rad/s²;
    /// zero before the first step and after [`ChainEngine::set_state`].
    pub fn last_acceleration(&self) -> JointVector {
        self.last_acceleration
    }

    /// World poses of the link frames as `(origin, angle)`: origin at the link's joint
    /// (m), angle of the link axis from +x (rad, wrapped to `(−π, π]`).
    pub fn link_frames(&self) -> Vec<(Point2<f64>, f64)> {
        self.links
            .iter()
            .map(|h| match self.bodies.get(*h) {
                Some(rb) => {
                    let pose = rb.position();
                    (
                        Point2::new(pose.translation.x, pose.translation.y),
                        pose.rotation.angle(),
                    )
                }
                None => (Point2::new(f64::NAN, f64::NAN), f64::NAN),
            })
            .collect()
    }
}
