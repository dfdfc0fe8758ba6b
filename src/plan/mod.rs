//! Planning in the null space: the secondary cost and the learning planner
//! (eqs. 24–27).

pub mod cost;
pub mod planner;
