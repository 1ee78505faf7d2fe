//! The picking task as an environment: reset, step, observation, reward.

mod environment;
mod observation;
mod reward;
mod task;

pub use environment::{EnvError, Environment, EpisodeEnd, StepInfo, StepOutcome};
pub use observation::observe;
pub use reward::{horizontal_potential, table1_reward, Verdict};
pub use task::{assess, CuboidStatus};
