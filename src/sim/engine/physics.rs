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

/// `true` if `narrow_phase` holds, for some pair of a collider of `links` and one of
/// `obstacles`, a contact point with `dist <= 0` (touching or penetrating), not merely a
/// predicted point with `dist > 0`.
pub(super) fn in_contact(
    narrow_phase: &NarrowPhase,
    links: &[ColliderHandle],
    obstacles: &[ColliderHandle],
) -> bool {
    links.iter().any(|&a| {
        obstacles.iter().any(|&b| {
            narrow_phase.contact_pair(a, b).is_some_and(|pair| {
                pair.manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|p| p.dist <= 0.0))
            })
        })
    })
}

/// The deepest penetration, in m (≥ 0; 0 without contact), of any contact point
/// `narrow_phase` holds between a collider of `links` and one of `obstacles`:
/// `max(0, −dist)` over the points.
pub(super) fn deepest_penetration(
    narrow_phase: &NarrowPhase,
    links: &[ColliderHandle],
    obstacles: &[ColliderHandle],
) -> f64 {
    let mut deepest: f64 = 0.0;
    for &a in links {
        for &b in obstacles {
            if let Some(pair) = narrow_phase.contact_pair(a, b) {
                for m in pair.manifolds() {
                    for p in &m.points {
                        deepest = deepest.max(-p.dist);
                    }
                }
            }
        }
    }
    deepest
}
