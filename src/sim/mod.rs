//! Simulation: the Rapier engine adapter (the only module that imports Rapier) and the
//! stress on a run, and the motors' torque limits (the closed-loop episode that drives them is the `run` layer above).

pub mod engine;
pub mod limits;
pub mod stress;
