//! Obstacles of an n-link engine that move, appear and vanish: each is the fixed
//! collider [`ChainEngine::with_obstacles`] built, moved by translation (the shape
//! keeps its angle) from its reference pose once per control sample, before the step.
//! The narrow phase runs at the start of the step, on the poses the step starts from
//! (the arm's and the obstacles'), so a row's contact is judged at the row's time, as
//! the two-link engine's is (its kinematic body reaches the same pose at the same
//! step's start). An obstacle that does not exist has its collider disabled.

use super::ChainEngine;
use nalgebra::Vector2;
use rapier2d::prelude::*;

/// The obstacles' reference poses, to move them from ([`ChainEngine::obstacle_poses`]).
#[derive(Clone, Debug)]
pub struct ObstaclePoses(Vec<Pose>);

impl ChainEngine {
    /// The obstacles' poses now: call right after [`ChainEngine::with_obstacles`], so
    /// that they are the reference poses.
    pub fn obstacle_poses(&self) -> ObstaclePoses {
        ObstaclePoses(
            self.obstacle_colliders
                .iter()
                .map(|h| {
                    self.colliders
                        .get(*h)
                        .map_or(Pose::IDENTITY, |c| *c.position())
                })
                .collect(),
        )
    }

    /// Puts obstacle `k` at its reference pose in `poses` moved by `offset` (m), its
    /// collider enabled; disabled when `offset` is `None` (it does not exist). Seen by
    /// the next step's narrow phase. Allocates nothing.
    pub fn place_obstacle(
        &mut self,
        poses: &ObstaclePoses,
        k: usize,
        offset: Option<Vector2<f64>>,
    ) {
        let (Some(&h), Some(reference)) = (self.obstacle_colliders.get(k), poses.0.get(k)) else {
            return;
        };
        let Some(c) = self.colliders.get_mut(h) else {
            return;
        };
        if let Some(o) = offset {
            let mut pose = *reference;
            pose.translation += Vector::new(o.x, o.y);
            c.set_position(pose);
        }
        if c.is_enabled() != offset.is_some() {
            c.set_enabled(offset.is_some());
        }
    }
}
