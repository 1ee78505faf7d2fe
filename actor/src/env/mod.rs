//! The picking task as an environment: reset, step, observation, reward.

mod draw;
mod environment;
mod history;
mod noise;
mod observation;
mod peaks;
mod reward;
mod task;

pub use draw::{jam_angle_rad, nominal_vertex, EpisodeDraw, RangeError};
pub use environment::{EnvError, Environment, EpisodeEnd, StepInfo, StepOutcome, UnservableDraws};
pub use observation::observe;
pub use peaks::JointPeaks;
pub use reward::{action_change_penalty, horizontal_potential, table1_reward, Verdict};
pub use task::{assess, CuboidStatus};
