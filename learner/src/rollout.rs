//! What the learner trains on, and the trait its data sources implement.
//!
//! A [`RolloutSource`] hands out batches of [`Fragment`]s: consecutive steps of
//! one environment, each step with the raw observation, the sampled action
//! and its behaviour log-probability, the raw reward, whether the step
//! *terminated* the episode (the future is worth 0) or *truncated* it (time
//! limit: the future is unknown and bootstrapped), and the policy version that
//! acted. Where the learner must bootstrap (a truncation, or the fragment's
//! last step when it did not terminate) the fragment carries the observation
//! the step led to. The in-process [`crate::toy`] source implements it for
//! tests; the actors' IPC source ([`crate::ipc`]) too.

use grasp_protocol::policy::PolicySnapshot;

/// The observation a step led to, for bootstrapping V at a truncation or at the
/// fragment's end.
#[derive(Debug, Clone, PartialEq)]
pub struct Bootstrap {
    /// The step (index in the fragment) whose successor this is.
    pub step: usize,
    /// The raw observation after that step (before any reset).
    pub observation: Vec<f32>,
}

/// Consecutive steps of one environment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Fragment {
    /// Which environment (rewards are scaled per environment stream).
    pub env_id: u64,
    /// Raw observations `[T, observation_dim]`, row-major.
    pub observations: Vec<f32>,
    /// Sampled, unclipped actions `[T, action_dim]`.
    pub actions: Vec<f32>,
    /// Behaviour log-probabilities of `actions` `[T]`.
    pub log_probs: Vec<f32>,
    /// Raw rewards `[T]`.
    pub rewards: Vec<f32>,
    /// The step ended the episode for real `[T]`.
    pub terminated: Vec<bool>,
    /// The step hit the time limit `[T]` (never together with `terminated`).
    pub truncated: Vec<bool>,
    /// Version of the policy that chose each action `[T]`.
    pub policy_versions: Vec<u64>,
    /// One entry per step that needs a bootstrap (truncated, or last and not
    /// terminated), in step order.
    pub bootstraps: Vec<Bootstrap>,
}

/// One finished episode, as the source saw it (raw reward units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Sum of raw rewards.
    pub raw_return: f64,
    /// Steps.
    pub length: u64,
    /// Whether the task was achieved (for the grasp: cuboid horizontal and stable).
    pub success: bool,
}

/// A batch of samples for one iteration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RolloutBatch {
    /// The fragments, at least the requested number of steps in total.
    pub fragments: Vec<Fragment>,
    /// Episodes that finished while this batch was collected.
    pub episodes: Vec<EpisodeSummary>,
}

impl RolloutBatch {
    /// Total steps.
    pub fn len(&self) -> usize {
        self.fragments.iter().map(|f| f.log_probs.len()).sum()
    }

    /// True when the batch holds no step.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Which received batch a fragment came from, as `DIR/batches.jsonl`
/// records it: a batch is named by its sender's port and sequence number.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BatchId {
    /// The actor's id in the run.
    pub actor_id: u32,
    /// The sending port's iceoryx2 id: one per actor process (a restarted
    /// actor has a new one and starts its sequence over).
    pub port: String,
    /// The batch's sequence number from that port.
    pub sequence: u64,
    /// The weights version that produced it.
    pub policy_version: u64,
    /// Transitions in it (a whole fragment: `transport.transitions_per_batch`).
    pub transitions: u64,
}

/// A source failed to deliver.
#[derive(Debug, thiserror::Error)]
#[error("rollout source {source_name}: {message}")]
pub struct SourceError {
    /// The source's name.
    pub source_name: String,
    /// What went wrong, and the fix if known.
    pub message: String,
}

/// The result of evaluating a policy's deterministic action (the mean).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Evaluation {
    /// The weights version evaluated.
    pub policy_version: u64,
    /// Episodes run.
    pub episodes: u64,
    /// Of those, successes.
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// Mean undiscounted return per episode (raw reward units).
    pub mean_return: f64,
    /// Mean episode length (steps).
    pub mean_length: f64,
}

/// Where the learner's samples come from.
pub trait RolloutSource {
    /// A short name for logs and errors.
    fn name(&self) -> &str;
    /// Makes `policy` (weights, normaliser and version) the one that acts from now on.
    fn publish_policy(&mut self, policy: &PolicySnapshot) -> Result<(), SourceError>;
    /// Collects at least `min_steps` steps.
    fn collect(&mut self, min_steps: usize) -> Result<RolloutBatch, SourceError>;
    /// Runs `episodes` evaluation episodes (indices `0..episodes`, fixed
    /// seeds) of the published policy's mean action; `None` if this source
    /// cannot evaluate.
    fn evaluate(&mut self, episodes: u64) -> Result<Option<Evaluation>, SourceError> {
        let _ = episodes;
        Ok(None)
    }
    /// Called at least every epoch of a PPO update: a source that talks to
    /// other processes serves them here (late joiners, clean-up).
    fn keep_alive(&mut self) {}
    /// The batches the last [`collect`](Self::collect) returned, for
    /// `DIR/batches.jsonl`; empty for a source whose data are not batches
    /// received from other processes.
    fn collected_batches(&self) -> &[BatchId] {
        &[]
    }
}

/// A fragment that does not hold together.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FragmentError {
    /// The arrays have inconsistent lengths.
    #[error("fragment of env {env_id}: {what} has {found} entries, expected {expected}")]
    Length {
        /// The environment.
        env_id: u64,
        /// Which array.
        what: &'static str,
        /// Expected entries.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// A step is both terminated and truncated.
    #[error("fragment of env {env_id}: step {step} is both terminated and truncated")]
    TerminatedAndTruncated {
        /// The environment.
        env_id: u64,
        /// The step.
        step: usize,
    },
    /// The bootstrap observations are not exactly the steps that need one.
    #[error("fragment of env {env_id}: bootstrap observations are given for steps {found:?} but steps {expected:?} need one")]
    Bootstraps {
        /// The environment.
        env_id: u64,
        /// Steps that need one.
        expected: Vec<usize>,
        /// Steps given.
        found: Vec<usize>,
    },
    /// A value is NaN or infinite.
    #[error("fragment of env {env_id}: {what} holds a non-finite value")]
    NonFinite {
        /// The environment.
        env_id: u64,
        /// Which array.
        what: &'static str,
    },
}

impl Fragment {
    /// Steps in the fragment.
    pub fn len(&self) -> usize {
        self.log_probs.len()
    }

    /// True when the fragment has no step.
    pub fn is_empty(&self) -> bool {
        self.log_probs.is_empty()
    }

    /// The steps that need a bootstrap value: truncated ones, and the last
    /// one unless it terminated.
    pub fn steps_needing_bootstrap(&self) -> Vec<usize> {
        let n = self.len();
        (0..n).filter(|&t| self.truncated[t] || (t + 1 == n && !self.terminated[t])).collect()
    }

    /// Checks lengths, flags, bootstraps and finiteness.
    pub fn check(&self, observation_dim: usize, action_dim: usize) -> Result<(), FragmentError> {
        let n = self.len();
        let env_id = self.env_id;
        let lengths: [(&'static str, usize, usize); 6] = [
            ("observations", self.observations.len(), n * observation_dim),
            ("actions", self.actions.len(), n * action_dim),
            ("rewards", self.rewards.len(), n),
            ("terminated", self.terminated.len(), n),
            ("truncated", self.truncated.len(), n),
            ("policy_versions", self.policy_versions.len(), n),
        ];
        for (what, found, expected) in lengths {
            if found != expected {
                return Err(FragmentError::Length { env_id, what, expected, found });
            }
        }
        if let Some(step) = (0..n).find(|&t| self.terminated[t] && self.truncated[t]) {
            return Err(FragmentError::TerminatedAndTruncated { env_id, step });
        }
        let expected = self.steps_needing_bootstrap();
        let found: Vec<usize> = self.bootstraps.iter().map(|b| b.step).collect();
        if expected != found {
            return Err(FragmentError::Bootstraps { env_id, expected, found });
        }
        for b in &self.bootstraps {
            if b.observation.len() != observation_dim {
                return Err(FragmentError::Length {
                    env_id,
                    what: "bootstrap observation",
                    expected: observation_dim,
                    found: b.observation.len(),
                });
            }
        }
        let finite = |what: &'static str, v: &[f32]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(FragmentError::NonFinite { env_id, what })
            }
        };
        finite("observations", &self.observations)?;
        finite("actions", &self.actions)?;
        finite("log_probs", &self.log_probs)?;
        finite("rewards", &self.rewards)?;
        for b in &self.bootstraps {
            finite("bootstrap observation", &b.observation)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fragment() -> Fragment {
        Fragment {
            env_id: 1,
            observations: vec![0.1, 0.2, 0.3],
            actions: vec![0.0; 6],
            log_probs: vec![-1.0; 3],
            rewards: vec![1.0; 3],
            terminated: vec![false, false, false],
            truncated: vec![false, true, false],
            policy_versions: vec![4; 3],
            bootstraps: vec![
                Bootstrap { step: 1, observation: vec![0.25] },
                Bootstrap { step: 2, observation: vec![0.35] },
            ],
        }
    }

    #[test]
    fn fragments_need_a_bootstrap_exactly_at_truncations_and_an_open_end() {
        let f = fragment();
        assert_eq!(f.steps_needing_bootstrap(), vec![1, 2]);
        assert_eq!(f.check(1, 2), Ok(()));
        let mut missing = f.clone();
        missing.bootstraps.pop();
        assert!(matches!(missing.check(1, 2), Err(FragmentError::Bootstraps { .. })));
        let mut terminal_end = f.clone();
        terminal_end.terminated[2] = true;
        assert_eq!(terminal_end.steps_needing_bootstrap(), vec![1]);
        assert!(matches!(terminal_end.check(1, 2), Err(FragmentError::Bootstraps { .. })));
        let mut both = f.clone();
        both.terminated[1] = true;
        assert_eq!(both.check(1, 2), Err(FragmentError::TerminatedAndTruncated { env_id: 1, step: 1 }));
        let mut short = f.clone();
        short.actions.pop();
        assert!(matches!(short.check(1, 2), Err(FragmentError::Length { what: "actions", .. })));
        let mut nan = f;
        nan.rewards[0] = f32::NAN;
        assert!(matches!(nan.check(1, 2), Err(FragmentError::NonFinite { what: "rewards", .. })));
    }
}
