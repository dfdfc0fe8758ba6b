//! What the commands measure and write: benchmarks, the dynamics report, sweeps and
//! the output writers.

pub mod bench;
pub mod dynamics;
pub mod output;
pub mod sweep;
