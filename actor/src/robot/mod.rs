//! The robot: its description (read from the URDF in `assets/`), forward
//! kinematics, the Jacobian, inverse kinematics and inverse dynamics, all
//! in nalgebra f64.

mod description;
mod inverse_dynamics;
mod inverse_kinematics;
mod kinematics;
mod merge;

pub use description::{
    Collar, DescriptionError, JointSpec, RobotDescription, BASE_LINK, END_EFFECTOR_LINK, FLANGE_LINK, NUM_JOINTS,
    TOOL_POINT_LINK,
};
pub use inverse_dynamics::{InverseDynamics, LinkInertia, PointForce};
pub use inverse_kinematics::{solve_ik, IkError, IkSettings};
pub use kinematics::{ArmPose, Kinematics};
pub use merge::merge_fixed_link;
