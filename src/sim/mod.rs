//! Simulation: the Rapier engine adapter (the only module that imports Rapier) and the
//! stress on a run (the closed-loop episode that drives them is the `run` layer above).

pub mod engine;
pub mod stress;
