//! What the learner trains on, and the trait its data sources implement.
//!
//! A [`RolloutSource`] hands out batches of [`Fragment`]s: consecutive steps of
//! one environment, each step with the raw observation, the sampled action
//! and its behaviour log-probability, the raw reward, whether the step
//! *terminated* the episode (the future is worth 0) or *truncated* it (time
//! limit: the future is unknown and bootstrapped), and the policy version that
//! acted. Where the learner must bootstrap ([`needs_bootstrap`]: a
//! truncation, or the fragment's last step when it did not terminate) the
//! fragment carries the observation the step led to. The in-process
//! [`crate::toy`] source implements it for tests; the actors' IPC source
//! ([`crate::ipc`]) too.

use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals, StoppingRule};
use grasp_protocol::policy::PolicySnapshot;
use grasp_protocol::transport::EpisodeStats;

/// Whether a step needs V(s′) from a bootstrap observation: it was cut off
/// by the time limit, or it is its fragment's last step and did not
/// terminate (the episode goes on in the next fragment). A terminal step's
/// future is worth 0; any other step's successor is the next step. The one
/// statement of this rule: the sources that build fragments and the checks
/// that read them use it.
pub fn needs_bootstrap(terminated: bool, truncated: bool, last_in_fragment: bool) -> bool {
    truncated || (last_in_fragment && !terminated)
}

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
    /// The actor that collected it (an actor runs one environment; the
    /// in-process demo source numbers its environments as actors). Rewards
    /// are scaled per actor stream.
    pub actor_id: u32,
    /// True when this fragment carries on the previous fragment the learner
    /// took from the same actor *process* (the next batch of the same actor
    /// port, nothing dropped or lost in between), so that running per-stream
    /// statistics (the reward scaler's discounted return) carry over; false
    /// for an actor's first fragment, after a restart, a gap, or a batch
    /// dropped as stale.
    pub continues_previous: bool,
    /// Raw observations `[T, observation_dim]`, row-major.
    pub observations: Vec<f32>,
    /// The value network's privileged entries of each step's state
    /// `[T, PRIVILEGED_DIM]` ([`grasp_protocol::config::PRIVILEGED_FIELDS`]),
    /// or empty when the source has none (the in-process demo); needed only
    /// with `ppo.value_network.privileged_inputs`. A bootstrap state takes
    /// its step's entries (see [`grasp_protocol::transport::Transition`]).
    pub privileged: Vec<f32>,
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

/// A batch of samples for one iteration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RolloutBatch {
    /// The fragments, at least the requested number of steps in total.
    pub fragments: Vec<Fragment>,
    /// The episodes that finished in these fragments, as sums (raw reward units).
    pub episodes: EpisodeStats,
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
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BatchId {
    /// The actor's id in the run.
    pub actor_id: u32,
    /// The sending port's id (`BatchHeader::port_id`, hex): one per actor
    /// process (a restarted actor has a new one and starts its sequence over).
    pub port: String,
    /// The host the actor ran on (empty in records written before hosts
    /// were recorded).
    #[serde(default)]
    pub host: String,
    /// From the actor's send to the learner's receive (ms), on the two
    /// machines' wall clocks (`BatchHeader::send_time_ns`): exact on one
    /// machine (as in `deploy/two_hosts.sh`); across machines it also holds
    /// their clocks' offset. 0 in records written before it was recorded.
    #[serde(default)]
    pub latency_ms: f64,
    /// The batch's sequence number from that port.
    pub sequence: u64,
    /// The weights version that produced it.
    pub policy_version: u64,
    /// Transitions in it (a whole fragment: `transport.transitions_per_batch`).
    pub transitions: u64,
    /// True if an `actor replay` sent it (`BatchHeader::replayed`: taken
    /// from a recording, no physics). Absent (false) in records written
    /// before replays existed; left out of the line when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub replayed: bool,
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

/// When an evaluation may end before all its episodes ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EvaluationStop {
    /// Every episode runs (the final evaluation).
    Never,
    /// The evaluation ends once its results so far cannot meet the run's
    /// stopping rule even if every remaining episode succeeds
    /// ([`EvaluationTotals::can_still_clear`]): "target reached or not" comes
    /// out as it would with every episode run.
    OnceUnreachable {
        /// `training.target_success_rate` and `training.target_confidence_z`
        /// (the stop's check of the report's scene: its bar, on the point estimate).
        rule: StoppingRule,
    },
}

impl EvaluationStop {
    /// Whether `so_far`, the first episodes of an evaluation of `episodes`, decide it.
    pub fn decided(&self, so_far: &EvaluationTotals, episodes: u64) -> bool {
        match *self {
            Self::Never => false,
            Self::OnceUnreachable { rule } => !so_far.can_still_clear(&rule, episodes),
        }
    }
}

/// Where the learner's samples come from.
pub trait RolloutSource {
    /// A short name for logs and errors.
    fn name(&self) -> &str;
    /// Makes `policy` (weights, normaliser and version) the one that acts from now on.
    fn publish_policy(&mut self, policy: &PolicySnapshot) -> Result<(), SourceError>;
    /// Collects at least `min_steps` steps.
    fn collect(&mut self, min_steps: usize) -> Result<RolloutBatch, SourceError>;
    /// Runs `request`'s episodes (a range of a seed set) with the published
    /// policy's mean action and returns their totals; `None` if this source
    /// cannot evaluate. With [`EvaluationStop::OnceUnreachable`] it may
    /// return fewer episodes than asked for, never a set that could still
    /// have reached the target.
    fn evaluate(
        &mut self,
        request: &EvaluationRequest,
        stop: EvaluationStop,
    ) -> Result<Option<EvaluationTotals>, SourceError> {
        let _ = (request, stop);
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
    #[error("fragment of actor {actor_id}: {what} has {found} entries, expected {expected}")]
    Length {
        /// The actor.
        actor_id: u32,
        /// Which array.
        what: &'static str,
        /// Expected entries.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// A step is both terminated and truncated.
    #[error("fragment of actor {actor_id}: step {step} is both terminated and truncated")]
    TerminatedAndTruncated {
        /// The actor.
        actor_id: u32,
        /// The step.
        step: usize,
    },
    /// The bootstrap observations are not exactly the steps that need one.
    #[error("fragment of actor {actor_id}: bootstrap observations are given for steps {found:?} but steps {expected:?} need one")]
    Bootstraps {
        /// The actor.
        actor_id: u32,
        /// Steps that need one.
        expected: Vec<usize>,
        /// Steps given.
        found: Vec<usize>,
    },
    /// A value is NaN or infinite.
    #[error("fragment of actor {actor_id}: {what} holds a non-finite value")]
    NonFinite {
        /// The actor.
        actor_id: u32,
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

    /// The steps that need a bootstrap value ([`needs_bootstrap`]).
    pub fn steps_needing_bootstrap(&self) -> Vec<usize> {
        let n = self.len();
        (0..n).filter(|&t| needs_bootstrap(self.terminated[t], self.truncated[t], t + 1 == n)).collect()
    }

    /// Whether step `t + 1` is the next step of step `t`'s episode (not the
    /// start of another, nor beyond the fragment): where GAE's recursion
    /// carries on.
    pub fn continues_after(&self, t: usize) -> bool {
        !(self.terminated[t] || self.truncated[t] || t + 1 == self.len())
    }

    /// Checks lengths, flags, bootstraps and finiteness; `privileged_dim`
    /// is the entries per step the value network needs beyond the
    /// observation (0 without privileged inputs: any or none are accepted).
    pub fn check(&self, observation_dim: usize, action_dim: usize, privileged_dim: usize) -> Result<(), FragmentError> {
        let n = self.len();
        let actor_id = self.actor_id;
        if privileged_dim > 0 && self.privileged.len() != n * privileged_dim {
            let (expected, found) = (n * privileged_dim, self.privileged.len());
            return Err(FragmentError::Length { actor_id, what: "privileged", expected, found });
        }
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
                return Err(FragmentError::Length { actor_id, what, expected, found });
            }
        }
        if let Some(step) = (0..n).find(|&t| self.terminated[t] && self.truncated[t]) {
            return Err(FragmentError::TerminatedAndTruncated { actor_id, step });
        }
        let expected = self.steps_needing_bootstrap();
        let found: Vec<usize> = self.bootstraps.iter().map(|b| b.step).collect();
        if expected != found {
            return Err(FragmentError::Bootstraps { actor_id, expected, found });
        }
        for b in &self.bootstraps {
            if b.observation.len() != observation_dim {
                return Err(FragmentError::Length {
                    actor_id,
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
                Err(FragmentError::NonFinite { actor_id, what })
            }
        };
        finite("observations", &self.observations)?;
        finite("privileged", &self.privileged)?;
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
            actor_id: 1,
            continues_previous: true,
            observations: vec![0.1, 0.2, 0.3],
            privileged: Vec::new(),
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
        assert_eq!(f.check(1, 2, 0), Ok(()));
        let mut missing = f.clone();
        missing.bootstraps.pop();
        assert!(matches!(missing.check(1, 2, 0), Err(FragmentError::Bootstraps { .. })));
        let mut terminal_end = f.clone();
        terminal_end.terminated[2] = true;
        assert_eq!(terminal_end.steps_needing_bootstrap(), vec![1]);
        assert!(matches!(terminal_end.check(1, 2, 0), Err(FragmentError::Bootstraps { .. })));
        let mut both = f.clone();
        both.terminated[1] = true;
        assert_eq!(both.check(1, 2, 0), Err(FragmentError::TerminatedAndTruncated { actor_id: 1, step: 1 }));
        let mut short = f.clone();
        short.actions.pop();
        assert!(matches!(short.check(1, 2, 0), Err(FragmentError::Length { what: "actions", .. })));
        let mut nan = f;
        nan.rewards[0] = f32::NAN;
        assert!(matches!(nan.check(1, 2, 0), Err(FragmentError::NonFinite { what: "rewards", .. })));
        // A privileged critic needs every step's privileged entries.
        let none = fragment();
        assert_eq!(
            none.check(1, 2, 4),
            Err(FragmentError::Length { actor_id: none.actor_id, what: "privileged", expected: 12, found: 0 })
        );
        let given = Fragment { privileged: vec![0.5; 12], ..fragment() };
        assert_eq!(given.check(1, 2, 4), Ok(()));
    }
}
