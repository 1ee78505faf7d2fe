//! The rapier world: desk, cuboid, and the UR-10 loaded from the robot
//! description, as a motor-driven multibody or as kinematic links that
//! follow the commanded joint speeds (`physics.arm`).

mod build;
mod contacts;
mod kinematic_arm;
mod state;

pub use build::{ArmDrive, SceneError, SceneTemplate};
pub use contacts::ContactFlags;
pub use kinematic_arm::KinematicArm;
pub use state::{BodyState, Scene, ServoGains};
