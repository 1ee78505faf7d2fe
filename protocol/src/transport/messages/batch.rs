//! The trajectory batch, actor → learner: a [`BatchHeader`] (the sample's
//! user header) and a slice of [`Transition`]s.
//!
//! # Bootstrapping
//! A batch is one rollout fragment of one actor: consecutive control steps,
//! possibly spanning several episodes. GAE needs V(s) after the last step
//! of every piece of an episode that did not end in a terminal state:
//! - a step cut off by the time limit (`truncated = 1`) has the observation
//!   it led to in the header, [`BatchHeader::truncated_next_observations`]:
//!   entry k for the batch's k-th truncated step (the next transition
//!   already starts the new episode). Cut-offs are rare (one per episode at
//!   most), so the header holds them instead of every transition carrying
//!   a mostly empty observation: a transition is 132 bytes, not 228;
//! - the fragment's last step, if neither terminal nor truncated, continues
//!   in the actor's next batch: the observation it led to is
//!   [`BatchHeader::final_observation`];
//! - a terminal step (`terminal = 1`) bootstraps from 0.
//!
//! A bootstrap state's [`Transition::privileged`] entries are its step's:
//! the episode's friction and mass do not change within it, and the hold
//! timer is at most one control period behind.
//!
//! Unused entries of `truncated_next_observations` are zero. Observations are the
//! environment's scaled observation (`[observation]` scales), before the
//! learner's running normaliser; entries at and above
//! [`BatchHeader::observation_dim`] are zero.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::config::{ACTION_DIM, MAX_OBSERVATION_DIM, PRIVILEGED_DIM};

use super::host::HostName;

/// One control step as the actor saw it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::Transition")]
#[repr(C)]
pub struct Transition {
    /// The observation the action was chosen from; entries from the preset's
    /// dimension on are zero.
    pub observation: [f32; MAX_OBSERVATION_DIM],
    /// The policy's unclipped Gaussian sample (v_y, ω) in policy units; the
    /// environment clipped it before use.
    pub action: [f32; ACTION_DIM],
    /// log π_behaviour(action | observation) under the weights of
    /// [`BatchHeader::policy_version`].
    pub log_prob: f32,
    /// The step's reward.
    pub reward: f32,
    /// 1 if the episode ended in a terminal state here (success, fall), else 0.
    pub terminal: u8,
    /// 1 if the time limit cut the episode off here, else 0; never both.
    /// The observation the step led to is in the header (see the module docs).
    pub truncated: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 2],
    /// What only the learner's value network may see, at the state the
    /// action was chosen in ([`crate::config::PRIVILEGED_FIELDS`]); never
    /// part of the observation.
    pub privileged: [f32; PRIVILEGED_DIM],
}

impl Transition {
    /// All zeros.
    pub const ZERO: Self = Self {
        observation: [0.0; MAX_OBSERVATION_DIM],
        action: [0.0; ACTION_DIM],
        log_prob: 0.0,
        reward: 0.0,
        terminal: 0,
        truncated: 0,
        reserved: [0; 2],
        privileged: [0.0; PRIVILEGED_DIM],
    };

    /// True if an episode ended at this step (terminal or truncated).
    pub fn ends_episode(&self) -> bool {
        self.terminal != 0 || self.truncated != 0
    }
}

/// Statistics of the episodes that ended inside one batch, so the learner
/// can log returns without replaying episodes that span batches.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::EpisodeStats")]
#[repr(C)]
pub struct EpisodeStats {
    /// Episodes that ended in the batch: the number of transitions with
    /// `terminal` or `truncated` set.
    pub episodes: u32,
    /// Of those, the ones that ended in success.
    pub successes: u32,
    /// Sum of their (undiscounted) returns.
    pub return_sum: f64,
    /// Sum of their lengths (control steps, counted from each episode's
    /// start, also in earlier batches).
    pub length_sum_steps: u64,
}

impl EpisodeStats {
    /// Adds one ended episode.
    pub fn record(&mut self, episode_return: f64, length_steps: u64, success: bool) {
        self.episodes += 1;
        self.successes += u32::from(success);
        self.return_sum += episode_return;
        self.length_sum_steps += length_steps;
    }

    /// Adds the episodes of `other` (another batch's).
    pub fn add(&mut self, other: &Self) {
        self.episodes += other.episodes;
        self.successes += other.successes;
        self.return_sum += other.return_sum;
        self.length_sum_steps += other.length_sum_steps;
    }
}

/// The batch's header (the iceoryx2 user header).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::BatchHeader")]
#[repr(C)]
pub struct BatchHeader {
    /// [`crate::transport::protocol_fingerprint`] of the writer: message
    /// layouts, dimensions and observation preset.
    pub fingerprint: u64,
    /// The writing actor (`0..transport.max_actors`).
    pub actor_id: u32,
    /// Observation entries in use (the preset's dimension).
    pub observation_dim: u32,
    /// Counts this actor port's batches from 0, with no gaps.
    pub sequence: u64,
    /// Version of the weights that chose every action in the batch.
    pub policy_version: u64,
    /// Transitions in use at the start of the slice.
    pub transitions: u32,
    /// Transitions with `truncated = 1`: the entries of
    /// [`truncated_next_observations`](Self::truncated_next_observations) in use.
    pub truncations: u32,
    /// The episodes that ended in the batch.
    pub episodes: EpisodeStats,
    /// The observation after the fragment's last step (see the module docs).
    pub final_observation: [f32; MAX_OBSERVATION_DIM],
    /// Writer's monotonic clock (`CLOCK_MONOTONIC`, ns) at loan time; only
    /// for latency measurements, 0 when unused.
    pub loan_time_ns: u64,
    /// Entry k: the observation the batch's k-th truncated transition led
    /// to (see the module docs); entries from `truncations` on are zero.
    pub truncated_next_observations: [[f32; MAX_OBSERVATION_DIM]; MAX_TRUNCATIONS_PER_BATCH],
    /// Writer's wall clock (`CLOCK_REALTIME`, ns since the Unix epoch) just
    /// before the send; the learner's wall clock at receipt minus this is
    /// the batch's transport latency, exact on one machine and, across
    /// machines, off by their clocks' offset (NTP: about a millisecond; a
    /// monotonic clock would be off by the difference of their boot times).
    /// Only for measurements.
    pub send_time_ns: u64,
    /// The writing actor port, as a non-zero 64-bit hash of its iceoryx2
    /// publisher id: unique per actor process, and the same on every host
    /// (a tunnel republishes every remote actor's batches under its own
    /// publisher), so (port id, `sequence`) names a batch across restarts.
    pub port_id: u64,
    /// The host the actor runs on (checked on arrival).
    pub host: HostName,
    /// 1 if the transitions were replayed from a recording (`actor replay`:
    /// a load test of the learner, no physics), 0 if an environment made
    /// them; nothing else differs, and the learner counts replayed batches
    /// apart. Any other value is refused on arrival.
    pub replayed: u32,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: u32,
}

/// Time-limit cut-offs one batch can carry. The config is refused if a
/// batch of `transport.transitions_per_batch` steps could hold more
/// (episodes shorter than about `transitions_per_batch / 16` steps).
pub const MAX_TRUNCATIONS_PER_BATCH: usize = 16;
