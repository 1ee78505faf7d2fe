//! PPO itself: advantage estimation, the losses, the optimiser and the update.

pub mod adam;
pub mod gae;
pub mod loss;
pub mod update;
