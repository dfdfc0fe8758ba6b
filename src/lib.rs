//! # trajred
//!
//! Trajectory redundancy for point-to-point robot motion, after "Trajectory Redundancy
//! in Point-to-Point Tracking and Applications to Obstacle Avoidance".
//!
//! The folders follow the layers of the design, each importing only those above it
//! (`model < geometry < plan < control < sim < scenario < run < report < cli`):
//!
//! - [`model`]: the arm, the lifted model, the task and its redundancy (eqs. 1–23);
//! - [`geometry`]: obstacles and exact clearance;
//! - [`plan`]: the cost and the null-space learning planner (eqs. 24–27);
//! - [`control`]: the online controller (eqs. 27–31) and the safety filter;
//! - [`sim`]: the Rapier engine and the stress on a run;
//! - [`scenario`]: the TOML scenario files;
//! - [`run`]: one closed-loop episode of a scenario, and its outcome;
//! - [`report`]: benchmarks, the dynamics report, sweeps and output writers;
//! - `cli` (in the binary, `src/cli/`): the commands of `trajred`.
//!
//! Below them all, [`rng`] holds the crate's seeded random numbers (SplitMix64), used
//! by every layer.
//!
//! [`prelude`] re-exports the types most programs need.
#![warn(missing_docs)]

pub mod control;
pub mod geometry;
pub mod model;
pub mod plan;
pub mod report;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod sim;

/// The types most programs need, in one `use trajred::prelude::*;`.
pub mod prelude {
    pub use crate::control::controller::{Controller, ControllerSettings};
    pub use crate::geometry::obstacle::Obstacle;
    pub use crate::model::arm::Robot;
    pub use crate::model::task::Task;
    pub use crate::plan::planner::Planner;
    pub use crate::run::{Episode, Outcome};
    pub use crate::scenario::Scenario;
    pub use crate::sim::engine::Engine;
}
