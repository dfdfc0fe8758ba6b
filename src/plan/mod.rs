//! Planning in the null space: the secondary cost, the learning planner (eqs. 24–27)
//! and the global route that seeds it when the learning alone stays stuck.

pub mod active_set;
pub mod cost;
mod lbfgs;
pub mod planner;
pub mod route;

pub use route::{NoRoute, Route, RouteGrid, RouteSettings, Waypoint};
