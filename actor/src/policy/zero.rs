//! The policy that does nothing.

use super::Policy;

/// Always (0, 0): the arm holds still.
#[derive(Debug, Default, Clone)]
pub struct ZeroPolicy;

impl Policy for ZeroPolicy {
    fn reset(&mut self, _episode_seed: u64) {}
    fn act(&mut self, _observation: &[f32]) -> [f64; 2] {
        [0.0, 0.0]
    }
}
