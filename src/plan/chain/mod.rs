//! Planning for arms of n links (3 to 6): the secondary joint task the null space
//! carries ([`JointTaskSettings`]), the end-effector plan ([`ChainPlan`]), the
//! predicted internal motion along it ([`InternalMotion`]) and the planner that takes
//! the whole arm, on that prediction, around static obstacles ([`ChainPlanner`]).

mod joint_task;
mod plan;
mod planner;
mod prediction;
mod stops;

pub use joint_task::{
    JointTask, JointTaskSettings, DEFAULT_CLEARANCE_ACTIVATION, DEFAULT_NULL_DAMPING,
    DEFAULT_POSTURE_GAIN,
};
pub use plan::ChainPlan;
pub use planner::{ChainPlanSettings, ChainPlanner, PlanSearch};
pub use prediction::{InternalMotion, TaskInverse};
pub use stops::{stop_penalty, stop_pull, Stops, STOP_AIM_RAD};
