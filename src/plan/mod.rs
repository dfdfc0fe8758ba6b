//! Planning in the null space: the secondary cost, the learning planner (eqs. 24–27)
//! and the global route that seeds it when the learning alone stays stuck; the same
//! iteration in dense matrices ([`DensePlanner`]) as the benchmark's baseline.

pub mod active_set;
pub mod chain;
pub mod cost;
mod dense;
mod lbfgs;
pub mod planner;
pub mod regime;
pub mod route;

pub use dense::DensePlanner;
pub use route::{NoRoute, Route, RouteGrid, RouteSettings, Waypoint};
