//! The rapier world: desk, cuboid, and the UR-10 as a motor-driven multibody
//! loaded from the robot description.

mod build;
mod contacts;
mod state;

pub use build::{SceneError, SceneTemplate};
pub use contacts::ContactFlags;
pub use state::{BodyState, Scene, ServoGains};
