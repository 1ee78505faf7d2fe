//! What chooses the actions: `zero`, `random`, `scripted`, or a learned
//! policy read from a weights file.

mod learned;
mod random;
mod scripted;
mod zero;

pub use learned::LearnedPolicy;
pub use random::RandomPolicy;
pub use scripted::ScriptedPolicy;
pub use zero::ZeroPolicy;

/// Something that maps observations to raw actions (v_y m/s, ω rad/s),
/// before the environment clips them.
pub trait Policy {
    /// Called at the start of every episode with that episode's seed.
    fn reset(&mut self, episode_seed: u64);
    /// The action for `observation`.
    fn act(&mut self, observation: &[f32]) -> [f64; 2];
}
