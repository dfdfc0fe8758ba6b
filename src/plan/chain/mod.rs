//! Planning for arms of n links (3 to 6): the secondary joint task the null space
//! carries ([`JointTaskSettings`]), the end-effector plan ([`ChainPlan`]), the
//! predicted internal motion along it ([`InternalMotion`]) and the planner that takes
//! the whole arm, on that prediction, around static obstacles ([`ChainPlanner`]),
//! seeded, where its descent alone stays stuck, by a sampling route in joint space
//! ([`ChainRouteSearch`]).

mod joint_task;
mod plan;
mod planner;
mod prediction;
mod route;
mod stops;

pub use joint_task::{
    JointTask, JointTaskSettings, DEFAULT_CLEARANCE_ACTIVATION, DEFAULT_NULL_DAMPING,
    DEFAULT_POSTURE_GAIN,
};
pub use plan::ChainPlan;
pub use planner::SINGULAR_FLOOR_M;
pub use planner::{ChainPlanSettings, ChainPlanner, PlanSearch};
pub use prediction::{InternalMotion, TaskInverse};
pub use route::{
    ChainRoute, ChainRouteFailure, ChainRouteSearch, ChainRouteSettings, RouteSpace, IK_DAMPING_M,
    IK_ITERATIONS, IK_TOLERANCE_M, ROUTE_ROOM_M,
};
pub use stops::{stop_penalty, stop_pull, Stops, STOP_AIM_RAD};
