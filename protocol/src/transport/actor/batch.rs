//! Batches, written in place: a loan of shared memory for
//! `transport.transitions_per_batch` transitions, each step written field
//! by field into it ([`BatchWriter::push`]), then sent with its header
//! ([`BatchWriter::publish`]).

use core::mem::MaybeUninit;

use iceoryx2::prelude::*;
use iceoryx2::sample_mut_uninit::SampleMutUninit;

use super::ActorPort;
use crate::config::{ACTION_DIM, MAX_OBSERVATION_DIM, PRIVILEGED_DIM};
use crate::transport::clock::{monotonic_ns, realtime_ns};
use crate::transport::error::{LoanBatchError, PublishBatchError, WriteBatchError};
use crate::transport::messages::{BatchHeader, EpisodeStats, Transition, MAX_TRUNCATIONS_PER_BATCH};

/// How an episode that ended at a step went (for the batch's statistics).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Undiscounted return of the whole episode.
    pub episode_return: f64,
    /// Its length in control steps.
    pub length_steps: u64,
    /// Whether it ended in success.
    pub success: bool,
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepEnd<'a> {
    /// The episode goes on.
    Continues,
    /// The episode ended in a terminal state (bootstrap from 0).
    Terminal(EpisodeSummary),
    /// The time limit cut the episode off; `next_observation` is the
    /// observation the step led to (bootstrap from its value).
    Truncated {
        /// The observation after the step (the preset's dimension).
        next_observation: &'a [f32],
        /// The episode.
        episode: EpisodeSummary,
    },
}

impl ActorPort {
    /// Starts a batch made by weights `policy_version`: loans shared memory
    /// for `transport.transitions_per_batch` transitions, which
    /// [`BatchWriter::push`] writes in place.
    pub fn begin_batch(&mut self, policy_version: u64) -> Result<BatchWriter<'_>, LoanBatchError> {
        let loan_time_ns = monotonic_ns();
        let n = self.contract.transport.transitions_per_batch as usize;
        let sample = self.publisher.loan_slice_uninit(n).map_err(|cause| LoanBatchError::Loan {
            actor_id: self.actor_id,
            transitions: n as u64,
            cause,
        })?;
        let mut sample = sample;
        let slots = sample.payload_mut().as_mut_ptr();
        Ok(BatchWriter {
            port: self,
            sample,
            slots,
            capacity: n,
            len: 0,
            truncations: 0,
            episodes: EpisodeStats::default(),
            policy_version,
            loan_time_ns,
        })
    }
}

/// A batch being written in place into shared memory. Push exactly the
/// fragment's steps, then [`publish`](Self::publish). Dropping it unsent
/// returns the memory.
pub struct BatchWriter<'a> {
    port: &'a mut ActorPort,
    sample: SampleMutUninit<ipc::Service, [MaybeUninit<Transition>], BatchHeader>,
    /// The loaned slice's start: shared memory stays put while loaned.
    slots: *mut MaybeUninit<Transition>,
    capacity: usize,
    len: usize,
    /// Truncated transitions so far: entries of the header's table in use.
    truncations: usize,
    episodes: EpisodeStats,
    policy_version: u64,
    loan_time_ns: u64,
}

impl BatchWriter<'_> {
    /// Transitions written so far.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if none was written.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `transport.transitions_per_batch`.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// True when no more fit.
    pub fn is_full(&self) -> bool {
        self.len == self.capacity()
    }

    /// Writes one step in place: the observation it was chosen from (the
    /// preset's dimension), the privileged entries of that state (for the
    /// learner's value network only, [`crate::config::PRIVILEGED_FIELDS`]),
    /// the unclipped action sample, its log-probability under the batch's
    /// policy, the reward, and how the step ended.
    pub fn push(
        &mut self,
        observation: &[f32],
        privileged: [f32; PRIVILEGED_DIM],
        action: [f32; ACTION_DIM],
        log_prob: f32,
        reward: f32,
        end: StepEnd<'_>,
    ) -> Result<(), WriteBatchError> {
        if self.is_full() {
            return Err(WriteBatchError::Full { capacity: self.capacity() });
        }
        let dim = self.port.contract.observation_dim;
        check_dim(observation, dim)?;
        let (mut terminal, mut truncated) = (0, 0);
        match end {
            StepEnd::Continues => {}
            StepEnd::Terminal(e) => {
                terminal = 1;
                self.episodes.record(e.episode_return, e.length_steps, e.success);
            }
            StepEnd::Truncated { next_observation, episode: e } => {
                if self.truncations == MAX_TRUNCATIONS_PER_BATCH {
                    return Err(WriteBatchError::TooManyTruncations { max: MAX_TRUNCATIONS_PER_BATCH });
                }
                let slot = pad(next_observation, dim)?;
                self.sample.user_header_mut().truncated_next_observations[self.truncations] = slot;
                self.truncations += 1;
                truncated = 1;
                self.episodes.record(e.episode_return, e.length_steps, e.success);
            }
        }
        // Written field by field straight into shared memory: no
        // intermediate copy of the transition.
        // SAFETY: `len < capacity` (checked above) and `slots` points at the
        // loaned slice of `capacity` elements, which this writer owns; every
        // field (and so every byte: the layout has no padding) is written
        // before `publish` assumes the slot initialised.
        unsafe {
            let t = (*self.slots.add(self.len)).as_mut_ptr();
            let obs = &mut (*t).observation;
            obs[..dim].copy_from_slice(observation);
            obs[dim..].fill(0.0);
            (*t).action = action;
            (*t).log_prob = log_prob;
            (*t).reward = reward;
            (*t).terminal = terminal;
            (*t).truncated = truncated;
            (*t).reserved = [0; 2];
            (*t).privileged = privileged;
        }
        self.len += 1;
        Ok(())
    }

    /// Sends the batch to the learner and wakes it; `final_observation` is
    /// the observation after the last pushed step. Returns the batch's
    /// sequence number. Waits while the learner's queue for this actor is
    /// full, at most `transport.batch_send_timeout_ms`.
    pub fn publish(self, final_observation: &[f32]) -> Result<u64, PublishBatchError> {
        let Self { port, mut sample, len, truncations, episodes, policy_version, loan_time_ns, .. } = self;
        let actor_id = port.actor_id;
        if len == 0 {
            return Err(PublishBatchError::Empty { actor_id });
        }
        let dim = port.contract.observation_dim;
        let final_observation =
            pad(final_observation, dim).map_err(|source| PublishBatchError::FinalObservation { actor_id, source })?;
        for slot in &mut sample.payload_mut()[len..] {
            slot.write(Transition::ZERO);
        }
        let sequence = port.next_sequence;
        port.next_sequence += 1;
        let header = sample.user_header_mut();
        // `push` wrote the first `truncations` entries in place.
        header.truncated_next_observations[truncations..].fill([0.0; MAX_OBSERVATION_DIM]);
        header.fingerprint = port.contract.fingerprint;
        header.actor_id = actor_id;
        header.observation_dim = dim as u32;
        header.sequence = sequence;
        header.policy_version = policy_version;
        header.transitions = len as u32;
        header.truncations = truncations as u32;
        header.episodes = episodes;
        header.final_observation = final_observation;
        header.loan_time_ns = loan_time_ns;
        header.port_id = port.port_id;
        header.host = port.host;
        header.replayed = u32::from(port.replayed);
        header.reserved = 0;
        header.send_time_ns = realtime_ns();
        // SAFETY: slots 0..len were written by `push`, the rest just above.
        let sample = unsafe { sample.assume_init() };
        let delivered = sample.send().map_err(|cause| PublishBatchError::Send { actor_id, sequence, cause })?;
        if delivered == 0 {
            return Err(PublishBatchError::NoLearner { actor_id, sequence });
        }
        port.stats.batches_published += 1;
        if let Err(e) = port.learner_notifier.notify() {
            tracing::warn!(actor_id, error = ?e, "batch sent but the learner's wake-up failed");
        }
        // Wake-ups for weights and control are consumed by `wait`; an actor
        // that never waits must not let them pile up.
        if let Err(e) = port.drain_wakeups() {
            tracing::debug!(actor_id, error = %e, "draining wake-ups failed");
        }
        Ok(sequence)
    }
}

/// `values` (the preset's dimension) padded with zeros.
fn pad(values: &[f32], dim: usize) -> Result<[f32; MAX_OBSERVATION_DIM], WriteBatchError> {
    check_dim(values, dim)?;
    let mut out = [0.0; MAX_OBSERVATION_DIM];
    out[..dim].copy_from_slice(values);
    Ok(out)
}

/// An observation must have the preset's dimension.
fn check_dim(values: &[f32], dim: usize) -> Result<(), WriteBatchError> {
    if values.len() != dim {
        return Err(WriteBatchError::ObservationDim { got: values.len(), dim });
    }
    Ok(())
}
