//! Uniformly random actions over the action limits.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Policy;

/// Draws each action uniformly in [−max, max] per component, from a
/// generator seeded by the episode (so episodes repeat exactly).
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    max: [f64; 2],
    rng: ChaCha8Rng,
}

impl RandomPolicy {
    /// Uniform over ±`max_tool_speed_y_m_s` and ±`max_angular_speed_rad_s`.
    pub fn new(max_tool_speed_y_m_s: f64, max_angular_speed_rad_s: f64) -> Self {
        Self { max: [max_tool_speed_y_m_s, max_angular_speed_rad_s], rng: ChaCha8Rng::seed_from_u64(0) }
    }
}

impl Policy for RandomPolicy {
    fn reset(&mut self, episode_seed: u64) {
        // A stream of its own, apart from the environment's draws.
        self.rng = ChaCha8Rng::seed_from_u64(episode_seed ^ 0x5eed_0fac_7105);
    }
    fn act(&mut self, _observation: &[f32]) -> [f64; 2] {
        [self.rng.random_range(-self.max[0]..=self.max[0]), self.rng.random_range(-self.max[1]..=self.max[1])]
    }
}
