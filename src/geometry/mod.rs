//! Obstacles and the exact whole-arm clearance to them (parry queries).

pub mod clearance;
pub mod motion;
pub mod obstacle;
