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

impl NormaliserStats {
    /// The wire form of `statistics` (f32, padded: mean 0 and variance 1
    /// beyond its dimension). Statistics wider than
    /// [`MAX_OBSERVATION_DIM`] are cut to it.
    pub fn from_statistics(statistics: &crate::policy::RunningStatistics) -> Self {
        let mut out =
            Self { count: statistics.count, mean: [0.0; MAX_OBSERVATION_DIM], var: [1.0; MAX_OBSERVATION_DIM] };
        for (i, (m, v)) in statistics.mean.iter().zip(&statistics.var).take(MAX_OBSERVATION_DIM).enumerate() {
            out.mean[i] = *m as f32;
            out.var[i] = *v as f32;
        }
        out
    }

    /// The first `dim` entries as running statistics (f64), for the actor's
    /// policy snapshot.
    pub fn to_statistics(&self, dim: usize) -> crate::policy::RunningStatistics {
        let dim = dim.min(MAX_OBSERVATION_DIM);
        crate::policy::RunningStatistics {
            count: self.count,
            mean: self.mean[..dim].iter().map(|&m| f64::from(m)).collect(),
            var: self.var[..dim].iter().map(|&v| f64::from(v)).collect(),
        }
    }
}
