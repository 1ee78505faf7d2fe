//! PPO itself: advantage estimation (GAE, or V-trace for lagged samples), the
//! losses, the optimiser and the update.

pub mod adam;
pub mod gae;
pub mod loss;
pub mod update;
pub mod vtrace;
