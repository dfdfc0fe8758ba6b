//! Obstacles and the exact whole-arm clearance to them (parry queries), for the
//! two-link arm and for an n-link chain.

pub mod chain;
pub mod clearance;
pub mod motion;
pub mod obstacle;
