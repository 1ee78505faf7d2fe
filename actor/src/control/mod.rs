//! Turning an action (v_y, ω) into joint speed commands: the path, the
//! reference the action moves along it, resolved-rate control, and the
//! robot's control loop around it (the action's delay, the joint speeds'
//! acceleration bound).

mod delay;
mod path;
mod ramp;
mod resolved_rate;

pub use delay::ActionDelay;
pub use path::{PathSummary, PlannedPath};
pub use ramp::JointSpeedRamp;
pub use resolved_rate::{Action, ResolvedRateController};
