//! grasp's actor: rapier3d episodes of a UR-10 picking up a cuboid with a
//! passive collar end effector.
//!
//! - [`robot`]: the robot description, forward kinematics, Jacobian, inverse kinematics;
//! - [`scene`]: the rapier world (desk, cuboid, motor-driven multibody arm);
//! - [`control`]: the path and the resolved-rate controller;
//! - [`env`]: reset, step, observation, the reward (the report's Table 1);
//! - [`policy`]: zero, random, scripted and learned policies;
//! - [`eval`] and [`trace`]: evaluation runs and per-step traces;
//! - [`sweep`]: success and the way of picking against friction (`actor sweep`);
//! - [`render`]: episodes as an animated GIF of the side view;
//! - [`run`](mod@run): `actor run`, an actor of a distributed training run;
//! - [`recording`] and [`replay`](mod@replay): `actor run --record` and
//!   `actor replay`, the same protocol with recorded transitions (load tests).
#![warn(missing_docs)]

pub mod bench;
pub mod ceiling;
pub mod control;
pub mod env;
pub mod eval;
pub mod policy;
pub mod process_log;
pub mod recording;
pub mod render;
pub mod replay;
pub mod robot;
pub mod run;
pub mod scene;
pub mod sweep;
pub mod trace;
