//! Weights, learner → every actor: a [`WeightsHeader`] (the sample's user
//! header) and the flat f32 weights as the slice.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::config::MAX_OBSERVATION_DIM;

/// The running observation normaliser's statistics: the actor normalises
/// observation `o` as `(o − mean) / sqrt(var + ε)` before the policy sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::NormaliserStats")]
#[repr(C)]
pub struct NormaliserStats {
    /// Observations the statistics were computed from (f64: a running count).
    pub count: f64,
    /// Mean per entry; entries from the preset's dimension on are 0.
    pub mean: [f32; MAX_OBSERVATION_DIM],
    /// Variance per entry; entries from the preset's dimension on are 1.
    pub var: [f32; MAX_OBSERVATION_DIM],
}

/// The weights message's header (the iceoryx2 user header).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::WeightsHeader")]
#[repr(C)]
pub struct WeightsHeader {
    /// [`crate::transport::protocol_fingerprint`] of the writer.
    pub fingerprint: u64,
    /// Counts the learner's updates; batches carry the version they used.
    pub policy_version: u64,
    /// The policy's weight-layout fingerprint (from `protocol::policy`):
    /// which tensors, in which order and shape, the flat slice holds.
    pub weight_layout: u64,
    /// f32 entries in the slice.
    pub weight_count: u64,
    /// The observation normaliser that goes with these weights.
    pub normaliser: NormaliserStats,
    /// Writer's monotonic clock (`CLOCK_MONOTONIC`, ns) at loan time; only
    /// for latency measurements, 0 when unused.
    pub loan_time_ns: u64,
}
