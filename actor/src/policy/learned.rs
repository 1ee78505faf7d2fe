//! A policy learned by the learner, read from its weights file and run
//! with the pure-Rust forward pass in `protocol` (no libtorch here).

use std::path::Path;

use grasp_protocol::config::{Config, ACTION_DIM};
use grasp_protocol::policy::{PolicyLoadError, PolicyScratch, PolicySnapshot};

use super::Policy;

/// The deterministic policy: the Gaussian's mean action.
pub struct LearnedPolicy {
    snapshot: PolicySnapshot,
    scratch: PolicyScratch,
    mean: [f32; ACTION_DIM],
    std: [f32; ACTION_DIM],
}

impl LearnedPolicy {
    /// Reads a policy file or learner checkpoint at `path`, refusing one whose
    /// layout is not the one `config` describes.
    pub fn load(path: &Path, config: &Config) -> Result<Self, PolicyLoadError> {
        let expected = config.ppo.policy_layout(config.observation.preset.dim());
        let snapshot = PolicySnapshot::load_expecting(path, &expected)?;
        Ok(Self { snapshot, scratch: PolicyScratch::default(), mean: [0.0; ACTION_DIM], std: [0.0; ACTION_DIM] })
    }

    /// The deterministic policy of `snapshot` (weights received over IPC).
    pub fn from_snapshot(snapshot: PolicySnapshot) -> Self {
        Self { snapshot, scratch: PolicyScratch::default(), mean: [0.0; ACTION_DIM], std: [0.0; ACTION_DIM] }
    }

    /// The policy version the weights came from.
    pub fn policy_version(&self) -> u64 {
        self.snapshot.policy_version()
    }
}

impl Policy for LearnedPolicy {
    fn reset(&mut self, _episode_seed: u64) {}
    fn act(&mut self, observation: &[f32]) -> [f64; 2] {
        match self.snapshot.action_mean_std_into(observation, &mut self.scratch, &mut self.mean, &mut self.std) {
            Ok(()) => [f64::from(self.mean[0]), f64::from(self.mean[1])],
            // The environment aborts an episode on a non-finite action and reports it.
            Err(error) => {
                tracing::error!(%error, "the learned policy cannot act on this observation");
                [f64::NAN, f64::NAN]
            }
        }
    }
}
