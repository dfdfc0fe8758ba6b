//! The parts of a Rapier world that only the pipeline step touches, shared by the
//! two-link [`Engine`](super::Engine) and the n-link [`ChainEngine`](super::ChainEngine).

use rapier2d::prelude::*;

/// Rapier's pipeline and the sets a step needs besides the bodies, colliders and
/// multibody joints (no impulse joints, soft bodies or CCD are used).
pub(super) struct Physics {
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    /// The contacts of the last step (read by the contact queries).
    pub(super) narrow_phase: NarrowPhase,
    impulse_joints: ImpulseJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
}

impl Physics {
    /// An empty world.
    pub(super) fn new() -> Self {
        Physics {
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            impulse_joints: ImpulseJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd_solver: CCDSolver::new(),
        }
    }

    /// One `PhysicsPipeline::step` of `params` under `gravity`.
    pub(super) fn step(
        &mut self,
        gravity: Vector,
        params: &IntegrationParameters,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
    ) {
        self.pipeline.step(
            gravity,
            params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            bodies,
            colliders,
            &mut self.impulse_joints,
            multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd_solver,
            &(),
            &(),
        );
    }
}

/// Rapier's own joint-space mass matrix of `mb` (kg·m², in assembly order) at its
/// current state: `dof_inverse_inertia` re-runs the forward kinematics and assembles
/// the mass matrix with `dt = 0` (no damping term; the armature is zero), after which
/// `inv_augmented_mass()` is the LU factorization `P·M = L·U`, and `M` is rebuilt from
/// the factors. The next step reassembles its own matrices, so this does not perturb
/// the simulation.
pub(super) fn assembled_mass_matrix(
    mb: &mut Multibody,
    bodies: &RigidBodySet,
) -> nalgebra::DMatrix<f64> {
    let _ = mb.dof_inverse_inertia(bodies);
    let lu = mb.inv_augmented_mass();
    let mut m = lu.l() * lu.u();
    lu.p().inv_permute_rows(&mut m);
    m
}

/// The integration parameters of one control sample of `dt` (s): [`DEFAULT_SUBSTEPS`]
/// solver substeps (`num_solver_iterations` in 0.36), no CCD (`max_ccd_substeps = 0`
/// disables the automatic CCD of fast bodies too), and no contact recycling (the
/// contact queries read fresh `dist`s).
///
/// [`DEFAULT_SUBSTEPS`]: super::DEFAULT_SUBSTEPS
pub(super) fn integration_parameters(dt: f64) -> IntegrationParameters {
    IntegrationParameters {
        dt,
        num_solver_iterations: super::DEFAULT_SUBSTEPS,
        max_ccd_substeps: 0,
        contact_recycling: false,
        ..IntegrationParameters::default()
    }
}
