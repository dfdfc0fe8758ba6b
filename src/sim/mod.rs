//! Simulation: the Rapier engine adapter (the only module that imports Rapier), the
//! stress on a run, and one closed-loop episode.

pub mod engine;
pub mod episode;
pub mod stress;
