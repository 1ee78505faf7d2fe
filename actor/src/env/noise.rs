//! Observation noise (`observation.noise_std`): Gaussian noise on every
//! measured entry, from a stream of the episode's own seed, so an episode
//! stays a function of its seed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use grasp_protocol::config::{ObservationConfig, MAX_OBSERVATION_DIM};

/// The noise of one episode.
#[derive(Debug, Clone)]
pub struct ObservationNoise {
    std: f64,
    rng: ChaCha8Rng,
}

impl ObservationNoise {
    /// The stream of the draw's seed that noise comes from (the draw uses stream 0).
    const STREAM: u64 = 1;

    /// Noise of `std` (the observation's units) for the episode of `seed`.
    pub fn new(std: f64, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(Self::STREAM);
        Self { std, rng }
    }

    /// Adds noise to the measured entries of `out` (the preset's fields in
    /// order); nothing, and no draw, when the std is 0.
    pub fn apply(&mut self, config: &ObservationConfig, out: &mut [f32; MAX_OBSERVATION_DIM]) {
        if self.std == 0.0 {
            return;
        }
        let normal = Normal::new(0.0, self.std).expect("a validated std is finite and non-negative");
        for (o, field) in out.iter_mut().zip(config.preset.fields()) {
            if field.is_measured() {
                *o = (f64::from(*o) + normal.sample(&mut self.rng)) as f32;
            }
        }
    }
}
