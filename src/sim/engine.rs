//! The physics engine adapter: the single door to Rapier.
//!
//! No other module of the crate imports `rapier2d`. Everything here takes and returns
//! nalgebra types; Rapier's own math types (glam `DVec2`, `Pose`) are converted at this
//! boundary and never leak out.
//!
//! [`Engine`] is the two-link arm every run uses; [`ChainEngine`] is the same
//! construction for a chain of `n` links (`model::chain`, `trajred dynamics` and the
//! n-link runs), with static obstacles only. The pipeline parts both step, and the
//! contact queries both ask, live in the private `physics` module.
//!
//! # How the arm is built
//!
//! * A fixed root body sits at [`Robot::base`](crate::model::arm::Robot::base). Each link is a
//!   dynamic body whose frame has its origin at the link's joint and its +x axis along
//!   the link. Two revolute **multibody** (reduced-coordinate) joints connect
//!   root → link 1 (anchor at the root's origin) and link 1 → link 2 (anchor at
//!   `(l1, 0)` in link 1's frame, at the link-2 frame's origin).
//! * Each link carries a capsule collider of the link's radius from its joint to the
//!   next joint (or tip), along local +x. Colliders have density 0; the link's mass,
//!   centre of mass `(com, 0)` and inertia about the centre of mass are set explicitly
//!   with `MassProperties::new` through `additional_mass_properties`.
//! * Rapier's default multibody joint damping (0.1 per revolute DoF) is zeroed, so the
//!   engine integrates the undamped model of [`crate::model::arm`].
//! * Contacts between the arm's own links are off (per joint and for the multibody);
//!   adjacent capsules overlap at the elbow.
//! * Obstacles are fixed colliders with no parent body, with the world pose and shape
//!   of [`Obstacle::parry_shape`](crate::geometry::obstacle::Obstacle::parry_shape).
//!   A moving obstacle ([`Engine::with_moving_obstacles`]) is the same collider on a
//!   kinematic position-based body whose translation is the obstacle's offset from
//!   that pose (translation only: the shape keeps its angle).
//! * The link bodies can never sleep and CCD is off (globally, `max_ccd_substeps = 0`).
//!
//! # How torques enter
//!
//! Rapier has no generalized-force input for multibodies: a torque on a link body
//! enters the joint space as `Jᵢᵀ·[force; torque]`. A joint torque `τ_j` acts as `+τ_j`
//! on the child link and `−τ_j` on the parent, so link 1's body gets `τ1 − τ2` and link
//! 2's body gets `τ2` (the root is fixed, so the reaction of `τ1` is lost into it).
//! User torques persist in Rapier between steps, so they are reset and re-applied at
//! every [`Engine::step`].
//!
//! # Integration
//!
//! One call to [`Engine::step`] is one control sample `dt` and runs exactly one
//! `PhysicsPipeline::step` with `k` solver substeps (`num_solver_iterations = k`,
//! [`Engine::substeps`], [`DEFAULT_SUBSTEPS`] unless [`Engine::with_substeps`] says
//! otherwise). The joint torques are held over the whole sample. Each substep of
//! `δ = dt/k` is symplectic (semi-implicit) Euler in joint space: `q̇⁺ = q̇ + δ·q̈`, then
//! `q⁺ = q + δ·q̇⁺`, with Rapier's linearly implicit Coriolis term (and its energy
//! guard); Rapier re-runs the multibody's forward kinematics and re-assembles its mass
//! matrix and accelerations between substeps. With one substep and `q̇ = 0` the step's
//! `q̈` is exactly `M⁻¹(Γ − g)`; trajectories converge to the exact solution at first
//! order in `δ`.
//!
//! Why substeps inside one pipeline step rather than `k` pipeline steps of `dt/k`: both
//! integrate the same sequence of substeps (measured: bit-identical joint angles after
//! 1 s of a smooth torque profile without contacts, k = 1…32), but the narrow phase then runs once per control sample, so
//! [`Engine::in_contact`] keeps its meaning (the contacts of the pose the sample starts
//! from), and the step is cheaper (broad and narrow phase once, not `k` times).
//!
//! Measured (tests/engine_dynamics.rs), unlike what the shared Rapier notes say: in free
//! motion the energy is *not* monotone. With one substep it oscillates by O(`dt`) (up
//! to 1.2e-3 relative above its start value at `dt` = 1 ms, half that at 0.5 ms) before
//! the implicit Coriolis term's dissipation takes over (−2.3 % after 10 s at 1 ms);
//! there is no net gain. `k` substeps divide both by `k` (7.4e-5 and −0.14 % with 16).
//!
//! # Contact detection
//!
//! Rapier's narrow phase runs at the start of each pipeline step, on the poses the arm
//! has *before* that step's integration, and keeps contact manifolds for every
//! arm-collider/obstacle-collider pair whose bounding boxes (inflated by the prediction
//! distance) overlap. Manifold points can be predictive (`dist > 0`, not yet touching);
//! [`Engine::in_contact`] only counts points with `dist <= 0`, i.e. touching or
//! penetrating. Contact recycling is turned off so that `dist` is always freshly
//! computed rather than reused from an earlier step. Contacts with obstacles are detected
//! but never resolved: the arm's colliders and the obstacles' are in solver groups that
//! match nothing of the other side ([`InteractionGroups`]), so the solver cannot push the
//! arm out silently; a run counts the contacts and records the deepest penetration
//! ([`Engine::deepest_penetration`]). (The built-in scenarios have no contact, so their
//! outputs are byte-identical with and without the groups.)
//!
//! # Moving obstacles
//!
//! A moving obstacle is driven once per control sample: [`Engine::drive_obstacle`] sets
//! the next kinematic translation to its centre at the *end* of the coming step, and
//! Rapier moves the body at the constant velocity that reaches it over the step's
//! substeps. Once per sample rather than per substep because the narrow phase runs
//! once per pipeline step (at the poses the step starts from, see *Contact detection*):
//! intermediate poses would never be tested for contact, and the solver does not
//! resolve arm–obstacle contacts, so the obstacle's path inside a step changes nothing
//! the run reports. An obstacle that does not exist at the step's start has its
//! collider disabled (no contacts).

use nalgebra::{Matrix2, Point2, Vector2};
use rapier2d::prelude::*;

use crate::geometry::obstacle::Obstacle;
use crate::model::arm::{Link, Robot};

mod chain;
mod physics;

pub use chain::{ChainEngine, ObstaclePoses};
use physics::Physics;

/// Engine substeps per control sample unless [`Engine::with_substeps`] sets another
/// count. Chosen by measurement (README, "Dynamics"): with a perfect model, 16 substeps
/// of 1/16 ms keep every built-in scenario within 0.02 mm of its plan.
pub const DEFAULT_SUBSTEPS: usize = 16;

/// The largest substep count [`Engine::with_substeps`] accepts.
pub const MAX_SUBSTEPS: usize = 1000;

/// Why an [`Engine`] could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The control sample `dt` is not a finite positive number (s).
    #[error("time step must be finite and positive, got {0} s")]
    InvalidTimeStep(f64),
    /// A scalar input (the named one) is not finite.
    #[error("{0} must be finite")]
    NonFinite(&'static str),
    /// Link `index` has a non-finite or non-physical parameter (the named one): length,
    /// mass and inertia must be positive, the radius non-negative.
    #[error("link {index} has an invalid {parameter}")]
    InvalidLink {
        /// Index of the link, from 0 at the base.
        index: usize,
        /// Name of the offending parameter.
        parameter: &'static str,
    },
    /// Obstacle `index` has no parry shape (e.g. a polygon that is not strictly convex
    /// and counter-clockwise, which parry cannot build).
    #[error("obstacle {index} cannot be turned into a parry shape")]
    InvalidObstacle {
        /// Index of the obstacle in the slice given to [`Engine::new`].
        index: usize,
    },
    /// Rapier refused to build the arm (the named step failed).
    #[error("Rapier could not build the arm: {0}")]
    Build(&'static str),
    /// The substep count is not in `1..=MAX_SUBSTEPS`.
    #[error("substeps per control sample must be from 1 to {MAX_SUBSTEPS}, got {0}")]
    InvalidSubsteps(usize),
}

/// The two-link arm and its obstacles, simulated by Rapier (f64, reduced coordinates).
///
/// See the [module documentation](self) for how the arm is built, how torques enter,
/// how it is integrated and how contact is detected.
pub struct Engine {
    gravity: Vector,
    params: IntegrationParameters,
    physics: Physics,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    multibody_joints: MultibodyJointSet,
    /// The link bodies, from the base outwards.
    links: [RigidBodyHandle; 2],
    /// The multibody joints: root → link 1, link 1 → link 2.
    joints: [MultibodyJointHandle; 2],
    /// The link capsules, from the base outwards.
    link_colliders: [ColliderHandle; 2],
    /// The obstacles' colliders, in the order given to [`Engine::new`].
    obstacle_colliders: Vec<ColliderHandle>,
    /// Per obstacle, its kinematic body when it moves.
    obstacle_bodies: Vec<Option<RigidBodyHandle>>,
    /// Per obstacle, its centre as given (a moving body's translation is the offset
    /// from it), in m.
    obstacle_centers: Vec<Point2<f64>>,
    /// Joint accelerations of the last step, rad/s².
    last_acceleration: Vector2<f64>,
    /// Per joint, the motor's torque limit, in N·m (`None`: none).
    torque_limits: [Option<f64>; 2],
    /// The torque applied over the last step (after saturation), in N·m.
    last_applied: Vector2<f64>,
}

/// nalgebra point → Rapier vector.
fn to_vec(p: &Point2<f64>) -> Vector {
    Vector::new(p.x, p.y)
}

/// Checks that `link` (number `index` from the base) is physical.
fn check_link(link: &Link, index: usize) -> Result<(), EngineError> {
    let bad = |parameter| Err(EngineError::InvalidLink { index, parameter });
    if !(link.length.is_finite() && link.length > 0.0) {
        return bad("length");
    }
    if !link.com.is_finite() {
        return bad("centre of mass");
    }
    if !(link.mass.is_finite() && link.mass > 0.0) {
        return bad("mass");
    }
    if !(link.inertia.is_finite() && link.inertia > 0.0) {
        return bad("inertia");
    }
    if !(link.radius.is_finite() && link.radius >= 0.0) {
        return bad("radius");
    }
    Ok(())
}

/// What [`build_arm`] makes: the body and collider sets with the arm in them.
struct Arm {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    multibody_joints: MultibodyJointSet,
    links: [RigidBodyHandle; 2],
    joints: [MultibodyJointHandle; 2],
    link_colliders: [ColliderHandle; 2],
}

/// Solver groups of the arm's colliders and the obstacles': they match nothing of the
/// other side, so arm–obstacle contacts are detected by the narrow phase but never
/// resolved (the solver does not push the arm out; see the module doc).
const ARM_SOLVER: InteractionGroups =
    InteractionGroups::new(Group::GROUP_1, Group::GROUP_1, InteractionTestMode::And);
/// See [`ARM_SOLVER`].
const OBSTACLE_SOLVER: InteractionGroups =
    InteractionGroups::new(Group::GROUP_2, Group::GROUP_2, InteractionTestMode::And);

/// Checks the scalar inputs of [`Engine::new`].
fn check_inputs(
    robot: &Robot,
    q0: &Vector2<f64>,
    dt: f64,
    gravity: f64,
) -> Result<(), EngineError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(EngineError::InvalidTimeStep(dt));
    }
    if !gravity.is_finite() {
        return Err(EngineError::NonFinite("gravity"));
    }
    if !(q0[0].is_finite() && q0[1].is_finite()) {
        return Err(EngineError::NonFinite("initial joint angles"));
    }
    if !(robot.base.x.is_finite() && robot.base.y.is_finite()) {
        return Err(EngineError::NonFinite("base position"));
    }
    check_link(&robot.links[0], 0)?;
    check_link(&robot.links[1], 1)
}

/// The fixed root, the two link bodies with their capsules and the two revolute
/// multibody joints (see [`Engine::new`]).
fn build_arm(robot: &Robot, q0: &Vector2<f64>) -> Result<Arm, EngineError> {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut multibody_joints = MultibodyJointSet::new();

    let base = bodies.insert(RigidBodyBuilder::fixed().translation(to_vec(&robot.base)));

    // Initial body poses consistent with q0 (the multibody overrides them anyway).
    let elbow = robot.elbow(q0);
    let initial_poses = [
        Pose::new(to_vec(&robot.base), robot.link_angle(0, q0)),
        Pose::new(to_vec(&elbow), robot.link_angle(1, q0)),
    ];
    let mut links = [RigidBodyHandle::invalid(); 2];
    let mut link_colliders = [ColliderHandle::invalid(); 2];
    for (i, link) in robot.links.iter().enumerate() {
        let mprops = MassProperties::new(Vector::new(link.com, 0.0), link.mass, link.inertia);
        let body = RigidBodyBuilder::dynamic()
            .pose(initial_poses[i])
            .additional_mass_properties(mprops)
            .can_sleep(false)
            .ccd_enabled(false)
            .build();
        links[i] = bodies.insert(body);
        let capsule = ColliderBuilder::capsule_from_endpoints(
            Vector::ZERO,
            Vector::new(link.length, 0.0),
            link.radius,
        )
        .density(0.0)
        .solver_groups(ARM_SOLVER)
        .build();
        link_colliders[i] = colliders.insert_with_parent(capsule, links[i], &mut bodies);
    }

    let joint1 = RevoluteJointBuilder::new()
        .local_anchor1(Vector::ZERO)
        .local_anchor2(Vector::ZERO)
        .contacts_enabled(false);
    let joint2 = RevoluteJointBuilder::new()
        .local_anchor1(Vector::new(robot.links[0].length, 0.0))
        .local_anchor2(Vector::ZERO)
        .contacts_enabled(false);
    let j1 = multibody_joints
        .insert(base, links[0], joint1, true)
        .ok_or(EngineError::Build("inserting the shoulder joint"))?;
    let j2 = multibody_joints
        .insert(links[0], links[1], joint2, true)
        .ok_or(EngineError::Build("inserting the elbow joint"))?;
    Ok(Arm {
        bodies,
        colliders,
        multibody_joints,
        links,
        joints: [j1, j2],
        link_colliders,
    })
}

/// Adds the obstacles to `arm`'s sets: fixed colliders, or for `moving[k]` a collider
/// on a kinematic position-based body at the origin (its translation is the obstacle's
/// offset from the pose given). Returns the colliders and the moving bodies.
#[allow(clippy::type_complexity)]
fn add_obstacles(
    arm: &mut Arm,
    obstacles: &[Obstacle],
    moving: &[bool],
) -> Result<(Vec<ColliderHandle>, Vec<Option<RigidBodyHandle>>), EngineError> {
    // Build every obstacle shape first so a bad one fails before any Rapier work.
    let shapes = obstacles
        .iter()
        .enumerate()
        .map(|(index, o)| {
            o.parry_shape()
                .ok_or(EngineError::InvalidObstacle { index })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut handles = Vec::with_capacity(shapes.len());
    let mut bodies = Vec::with_capacity(shapes.len());
    for (k, (pose, shape)) in shapes.into_iter().enumerate() {
        let collider = ColliderBuilder::new(shape)
            .position(pose)
            .solver_groups(OBSTACLE_SOLVER)
            .build();
        if moving.get(k).copied().unwrap_or(false) {
            let body = arm
                .bodies
                .insert(RigidBodyBuilder::kinematic_position_based().can_sleep(false));
            handles.push(
                arm.colliders
                    .insert_with_parent(collider, body, &mut arm.bodies),
            );
            bodies.push(Some(body));
        } else {
            handles.push(arm.colliders.insert(collider));
            bodies.push(None);
        }
    }
    Ok((handles, bodies))
}

impl Engine {
    /// Build the arm (fixed base at `robot.base`, two revolute multibody joints, link
    /// capsules of `robot.links[i].radius` from joint to next joint along the link's
    /// local +x, colliders with density 0 and mass properties set explicitly with
    /// `MassProperties::new(local_com = (com, 0), mass, inertia about com)` via
    /// `additional_mass_properties`), default joint damping zeroed, contacts between
    /// the arm's own links off, obstacles as fixed colliders (no parent body) with the
    /// pose/shape from [`Obstacle::parry_shape`]. Gravity `gravity` (m/s², along −y).
    /// `dt` (s) is one control sample, integrated with [`DEFAULT_SUBSTEPS`] substeps
    /// per step (see [`Engine::with_substeps`]). The arm
    /// starts at joint angles `q0` (rad) with zero velocity.
    ///
    /// Errors: a non-positive or non-finite `dt`, non-finite `q0`/`gravity`/base, a
    /// link with a non-physical parameter, or an obstacle parry cannot build.
    pub fn new(
        robot: &Robot,
        obstacles: &[Obstacle],
        q0: Vector2<f64>,
        dt: f64,
        gravity: f64,
    ) -> Result<Engine, EngineError> {
        Self::with_moving_obstacles(robot, obstacles, &[], q0, dt, gravity)
    }

    /// [`Engine::new`] with obstacle `k` on a kinematic position-based body where
    /// `moving[k]` (missing entries: fixed), to be moved by [`Engine::set_obstacle`]
    /// and [`Engine::drive_obstacle`].
    pub fn with_moving_obstacles(
        robot: &Robot,
        obstacles: &[Obstacle],
        moving: &[bool],
        q0: Vector2<f64>,
        dt: f64,
        gravity: f64,
    ) -> Result<Engine, EngineError> {
        check_inputs(robot, &q0, dt, gravity)?;
        let mut arm = build_arm(robot, &q0)?;
        let (obstacle_colliders, obstacle_bodies) = add_obstacles(&mut arm, obstacles, moving)?;
        let Arm {
            mut bodies,
            colliders,
            multibody_joints,
            links,
            joints,
            link_colliders,
        } = arm;

        // Mass properties are otherwise only computed inside the first step; the
        // multibody's forward kinematics below needs each link's local centre of mass.
        for &h in &links {
            if let Some(rb) = bodies.get_mut(h) {
                rb.recompute_mass_properties_from_colliders(&colliders);
            }
        }

        let params = physics::integration_parameters(dt);

        let mut engine = Engine {
            gravity: Vector::new(0.0, -gravity),
            params,
            physics: Physics::new(),
            bodies,
            colliders,
            multibody_joints,
            links,
            joints,
            link_colliders,
            obstacle_colliders,
            obstacle_bodies,
            obstacle_centers: obstacles.iter().map(Obstacle::center).collect(),
            last_acceleration: Vector2::zeros(),
            torque_limits: [None; 2],
            last_applied: Vector2::zeros(),
        };
        engine.collapse_root()?;
        engine.set_state(&q0, &Vector2::zeros());
        Ok(engine)
    }

    /// Collapses the multibody's root (it starts as a free joint) so the DoFs are the
    /// two revolute angles only, drops the default joint damping, and checks the layout.
    fn collapse_root(&mut self) -> Result<(), EngineError> {
        let (mb, _) = self
            .multibody_joints
            .get_mut(self.joints[0])
            .ok_or(EngineError::Build("finding the arm's multibody"))?;
        mb.forward_kinematics(&self.bodies, true);
        mb.set_self_contacts_enabled(false);
        mb.damping_mut().fill(0.0);
        if self.dof_layout().is_none() {
            return Err(EngineError::Build("the arm is not a two-DoF chain"));
        }
        Ok(())
    }

    /// Puts moving obstacle `k` with its centre at `center` (m) at once (no motion over
    /// a step), and enables its collider when `present`. Does nothing for a fixed
    /// obstacle or an index out of range. The narrow phase sees it from the next step.
    pub fn set_obstacle(&mut self, k: usize, center: &Point2<f64>, present: bool) {
        let Some(offset) = self.obstacle_offset(k, center) else {
            return;
        };
        if let Some(Some(h)) = self.obstacle_bodies.get(k) {
            if let Some(rb) = self.bodies.get_mut(*h) {
                rb.set_translation(offset, false);
                rb.set_next_kinematic_translation(offset);
            }
        }
        self.enable_obstacle(k, present);
    }

    /// Moving obstacle `k` goes to centre `center` (m) over the next step (Rapier's
    /// kinematic position-based motion: the body takes the velocity that reaches it at
    /// the step's end); its collider is enabled for that step's narrow phase when
    /// `present`. Call once per control sample, before [`Engine::step`] (module doc).
    pub fn drive_obstacle(&mut self, k: usize, center: &Point2<f64>, present: bool) {
        let Some(offset) = self.obstacle_offset(k, center) else {
            return;
        };
        if let Some(Some(h)) = self.obstacle_bodies.get(k) {
            if let Some(rb) = self.bodies.get_mut(*h) {
                rb.set_next_kinematic_translation(offset);
            }
        }
        self.enable_obstacle(k, present);
    }

    /// The body translation that puts moving obstacle `k`'s centre at `center`.
    fn obstacle_offset(&self, k: usize, center: &Point2<f64>) -> Option<Vector> {
        let c0 = self.obstacle_centers.get(k)?;
        Some(Vector::new(center.x - c0.x, center.y - c0.y))
    }

    /// Enables or disables obstacle `k`'s collider (a disabled one has no contacts).
    fn enable_obstacle(&mut self, k: usize, present: bool) {
        if let Some(&h) = self.obstacle_colliders.get(k) {
            if let Some(c) = self.colliders.get_mut(h) {
                if c.is_enabled() != present {
                    c.set_enabled(present);
                }
            }
        }
    }

    /// The same engine with `substeps` solver substeps per control sample (each of
    /// `dt / substeps`), from the next [`Engine::step`] on. `1` is Rapier's plain scheme
    /// at `dt`.
    ///
    /// Errors: a count outside `1..=MAX_SUBSTEPS`.
    pub fn with_substeps(mut self, substeps: usize) -> Result<Engine, EngineError> {
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            return Err(EngineError::InvalidSubsteps(substeps));
        }
        self.params.num_solver_iterations = substeps;
        Ok(self)
    }

    /// The same engine with motors that saturate at `torque` (N·m per joint, `None`:
    /// no limit) and end stops at `joints` (`[lo, hi]` in rad per joint, its own angle,
    /// `None`: none). The stops are Rapier's multibody joint limits (`set_limits` on the
    /// revolute axis): a one-sided velocity constraint that becomes active once a joint
    /// is past a stop and pulls it back (Rapier's joint softness), so a joint driven
    /// into its stop overshoots a little before it rests there.
    ///
    /// Errors: a limit that is not finite, a torque limit ≤ 0 or stops with `lo ≥ hi`.
    pub fn with_limits(
        mut self,
        torque: [Option<f64>; 2],
        joints: [Option<[f64; 2]>; 2],
    ) -> Result<Engine, EngineError> {
        if torque
            .iter()
            .flatten()
            .any(|l| !(l.is_finite() && *l > 0.0))
        {
            return Err(EngineError::NonFinite("torque limit (> 0)"));
        }
        let bad = |[lo, hi]: &[f64; 2]| !(lo.is_finite() && hi.is_finite() && lo < hi);
        if joints.iter().flatten().any(bad) {
            return Err(EngineError::NonFinite("joint limits (lo < hi)"));
        }
        self.torque_limits = torque;
        let (ids, _) = self
            .dof_layout()
            .ok_or(EngineError::Build("finding the arm's joints"))?;
        for (j, stops) in joints.iter().enumerate() {
            let Some(stops) = stops else { continue };
            let link = self
                .multibody_joints
                .get_mut(self.joints[j])
                .and_then(|(mb, _)| mb.link_mut(ids[j]))
                .ok_or(EngineError::Build("finding a joint to limit"))?;
            link.joint.data.set_limits(JointAxis::AngX, *stops);
        }
        Ok(self)
    }

    /// The torque the motors applied over the last [`Engine::step`] (the command
    /// saturated at the limits), in N·m; zero before the first step.
    pub fn last_applied_torque(&self) -> Vector2<f64> {
        self.last_applied
    }

    /// Solver substeps per control sample (count).
    pub fn substeps(&self) -> usize {
        self.params.num_solver_iterations
    }

    /// Apply joint torques `tau` (N·m) over one control sample of `dt` and advance.
    ///
    /// The torques are held constant over the sample (link 1's body gets `τ1 − τ2`,
    /// link 2's body `τ2`); one `PhysicsPipeline::step` with [`Engine::substeps`]
    /// substeps is run.
    /// Each joint's torque is first saturated at its motor's limit
    /// ([`Engine::with_limits`], [`crate::sim::limits::saturate`]); what was applied is
    /// [`Engine::last_applied_torque`].
    pub fn step(&mut self, tau: &Vector2<f64>) {
        let qd_before = self.qd();
        let (tau, _) = crate::sim::limits::saturate(tau, &self.torque_limits);
        self.last_applied = tau;
        let body_torques = [tau[0] - tau[1], tau[1]];
        for (h, t) in self.links.iter().zip(body_torques) {
            if let Some(rb) = self.bodies.get_mut(*h) {
                rb.reset_torques(false);
                rb.add_torque(t, false);
            }
        }
        self.pipeline_step();
        self.last_acceleration = (self.qd() - qd_before) / self.params.dt;
    }

    /// One `PhysicsPipeline::step` with the current parameters.
    fn pipeline_step(&mut self) {
        self.physics.step(
            self.gravity,
            &self.params,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.multibody_joints,
        );
    }

    /// Internal link ids and generalized-coordinate (assembly) indices of the two
    /// joints' child links, `None` unless the multibody is the expected two-DoF chain.
    fn dof_layout(&self) -> Option<([usize; 2], [usize; 2])> {
        let mut ids = [0; 2];
        let mut aids = [0; 2];
        for j in 0..2 {
            let (mb, id) = self.multibody_joints.get(self.joints[j])?;
            let aid = mb.link(id)?.assembly_id();
            if mb.ndofs() != 2 || aid >= 2 {
                return None;
            }
            ids[j] = id;
            aids[j] = aid;
        }
        (aids[0] != aids[1]).then_some((ids, aids))
    }

    /// Joint angle and velocity of joint `j`, read from the multibody: the angular
    /// entry of `link.joint().coords()` (relative, not wrapped) and the link's entry of
    /// the generalized velocity. NaN if the link cannot be found.
    fn joint_state(&self, j: usize) -> (f64, f64) {
        self.multibody_joints
            .get(self.joints[j])
            .and_then(|(mb, id)| {
                let link = mb.link(id)?;
                let qd = mb.generalized_velocity().get(link.assembly_id()).copied()?;
                Some((link.joint().coords().z, qd))
            })
            .unwrap_or((f64::NAN, f64::NAN))
    }

    /// Joint angles (rad): the angular entry of `link.joint().coords()`, relative to the
    /// parent link, not wrapped.
    pub fn q(&self) -> Vector2<f64> {
        Vector2::new(self.joint_state(0).0, self.joint_state(1).0)
    }

    /// Joint velocities (rad/s).
    pub fn qd(&self) -> Vector2<f64> {
        Vector2::new(self.joint_state(0).1, self.joint_state(1).1)
    }

    /// Set the joint state (angles `q` in rad, velocities `qd` in rad/s) and update the
    /// link poses, body velocities and collider poses (the latter through a zero-length
    /// pipeline step, which also refreshes the narrow phase, so [`Engine::in_contact`]
    /// describes the new state). E.g. for tests.
    pub fn set_state(&mut self, q: &Vector2<f64>, qd: &Vector2<f64>) {
        let q_now = self.q();
        let Some((ids, aids)) = self.dof_layout() else {
            return;
        };
        let Some((mb, _)) = self.multibody_joints.get_mut(self.joints[0]) else {
            return;
        };
        let mut disp = [0.0; 2];
        for j in 0..2 {
            disp[aids[j]] = q[j] - q_now[j];
        }
        mb.apply_displacements(&disp);
        {
            let mut v = mb.generalized_velocity_mut();
            for j in 0..2 {
                v[aids[j]] = qd[j];
            }
        }
        mb.forward_kinematics(&self.bodies, false);
        mb.update_rigid_bodies(&mut self.bodies, true);
        // Body velocities from the centre-of-mass Jacobians (Rapier would otherwise only
        // refresh them at the start of the next solve).
        let mb = &*mb;
        for (j, h) in self.links.iter().enumerate() {
            let jac = mb.body_jacobian(ids[j]);
            let mut vel = [0.0; 3];
            for (row, out) in vel.iter_mut().enumerate() {
                *out = jac[(row, aids[0])] * qd[0] + jac[(row, aids[1])] * qd[1];
            }
            if let Some(rb) = self.bodies.get_mut(*h) {
                rb.set_linvel(Vector::new(vel[0], vel[1]), false);
                rb.set_angvel(vel[2], false);
            }
        }
        // A zero-length step applies the user changes (collider poses) and updates
        // collision detection without advancing time.
        let dt = self.params.dt;
        self.params.dt = 0.0;
        self.pipeline_step();
        self.params.dt = dt;
        self.last_acceleration = Vector2::zeros();
    }

    /// `true` if Rapier's narrow phase holds, for some arm-collider/obstacle-collider
    /// pair, a contact point with `dist <= 0` (touching or penetrating), not merely a
    /// predicted point with `dist > 0`.
    ///
    /// The narrow phase is updated at the start of each pipeline step, so after
    /// [`Engine::step`] this describes the poses the arm had *before* that step's
    /// integration (one step of lag); after [`Engine::set_state`] it describes the new
    /// state.
    pub fn in_contact(&self) -> bool {
        physics::in_contact(
            &self.physics.narrow_phase,
            &self.link_colliders,
            &self.obstacle_colliders,
        )
    }

    /// The deepest penetration, in m (≥ 0; 0 without contact), of any contact point
    /// Rapier's narrow phase holds between an arm collider and an enabled obstacle
    /// collider: `max(0, −dist)` over the points. Same timing as [`Engine::in_contact`].
    pub fn deepest_penetration(&self) -> f64 {
        physics::deepest_penetration(
            &self.physics.narrow_phase,
            &self.link_colliders,
            &self.obstacle_colliders,
        )
    }

    /// Rapier's own joint-space mass matrix `M(q)` (kg·m²) at the current state.
    ///
    /// Read from the multibody: `dof_inverse_inertia` re-runs its forward kinematics and
    /// assembles its mass matrix with `dt = 0` (no damping term; the armature is zero),
    /// after which `inv_augmented_mass()` is the LU factorization `P·M = L·U`, and `M`
    /// is rebuilt from the factors. The next step reassembles its own matrices, so this
    /// does not perturb the simulation. NaN if the multibody cannot be found.
    pub fn mass_matrix(&mut self) -> Matrix2<f64> {
        let nan = Matrix2::from_element(f64::NAN);
        let Some((_, aids)) = self.dof_layout() else {
            return nan;
        };
        let Some((mb, _)) = self.multibody_joints.get_mut(self.joints[0]) else {
            return nan;
        };
        let m = physics::assembled_mass_matrix(mb, &self.bodies);
        if m.nrows() != 2 || m.ncols() != 2 {
            return nan;
        }
        // The factorized matrix is in assembly order; map it to joint order.
        Matrix2::from_fn(|r, c| m[(aids[r], aids[c])])
    }

    /// Joint accelerations of the last step, `(q̇_after − q̇_before)/dt` (the mean over
    /// its substeps), in rad/s².
    /// Zero before the first step and after [`Engine::set_state`].
    pub fn last_acceleration(&self) -> Vector2<f64> {
        self.last_acceleration
    }

    /// World poses of the two link frames as `(origin, angle)`, read from the link
    /// bodies: origin at the link's joint (m), angle of the link axis from +x (rad, in
    /// `(−π, π]`, i.e. wrapped). For comparing with the analytic forward kinematics.
    pub fn link_frames(&self) -> [(Point2<f64>, f64); 2] {
        self.links.map(|h| match self.bodies.get(h) {
            Some(rb) => {
                let pose = rb.position();
                (
                    Point2::new(pose.translation.x, pose.translation.y),
                    pose.rotation.angle(),
                )
            }
            None => (Point2::new(f64::NAN, f64::NAN), f64::NAN),
        })
    }

    /// Control sample `dt`, in s.
    pub fn dt(&self) -> f64 {
        self.params.dt
    }
}
