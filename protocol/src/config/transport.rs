//! `[transport]`: the messages between actors and learner, and the iceoryx2
//! services that carry them (see [`crate::transport`]).

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{in_range, int_in_range, join, positive, Validate};

/// The longest `iceoryx2_prefix` (bytes); with the run id it names files in
/// `/dev/shm` and `/tmp/iceoryx2`.
pub const MAX_PREFIX_LEN: usize = 32;

/// Transport settings. Every process of a run must read the same values: the
/// first process to open a service fixes its sizes, and the others are
/// refused if theirs differ in what the services record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportConfig {
    /// Prefix of every iceoryx2 file of a run; the run id follows it
    /// (`grasp_` + `run42` gives `/dev/shm/grasp_run42_*`). Letters, digits,
    /// `_` and `-` only.
    pub iceoryx2_prefix: String,
    /// The most actor processes one learner serves at once (publishers of
    /// batches, subscribers of weights and control).
    pub max_actors: u64,
    /// Processes other than the actors that may open the services at once
    /// (the learner, a launcher, monitors, an evaluator).
    pub max_other_nodes: u64,
    /// Transitions in one trajectory batch (the rollout fragment length).
    pub transitions_per_batch: u64,
    /// Batches each actor may have queued at the learner; when its queue is
    /// full the actor's publish waits (see `batch_send_timeout_ms`).
    pub batch_queue_per_actor: u64,
    /// Batches the learner may hold (borrowed, zero-copy) at once.
    pub learner_max_held_batches: u64,
    /// How long an actor's publish waits for room in a full learner queue
    /// before it gives up and reports the learner as not receiving (ms).
    pub batch_send_timeout_ms: u64,
    /// Batches made by weights more than this many versions older than the
    /// newest the learner published are rejected on arrival
    /// ([`RejectKind::StalePolicy`](crate::transport::validate::RejectKind)).
    /// Not the lag policy (`training.max_policy_lag`, which batches an
    /// iteration uses), which must stay within it.
    pub reject_older_than_versions: u64,
    /// The most f32 weights one weights message can carry (the flat policy
    /// and value parameters); fixes the shared-memory size of every weights
    /// sample (4 bytes each).
    pub max_weights: u64,
    /// The largest |action| entry the learner accepts in a batch, in policy
    /// units: the stored action is the policy's unclipped Gaussian sample,
    /// so this only catches broken actors.
    pub max_abs_action: f64,
    /// Control messages (stop, evaluation requests) each actor may have
    /// queued beyond one burst addressed to every actor (which each queue
    /// holds too: `max_actors` more); when full, the oldest is dropped.
    pub control_queue: u64,
    /// How often a waiting port removes the resources of crashed processes
    /// (ms): the learner every interval; each of N actors every N intervals
    /// (together about once per interval, see `transport::cleanup`).
    pub cleanup_interval_ms: u64,
    /// The largest rendered animation (a GIF, bytes) one `renders` message
    /// can carry, actor → learner; fixes the shared-memory size of every
    /// render sample of each actor's publisher.
    pub max_render_bytes: u64,
}

impl Validate for TransportConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        let prefix_ok = !self.iceoryx2_prefix.is_empty()
            && self.iceoryx2_prefix.len() <= MAX_PREFIX_LEN
            && self.iceoryx2_prefix.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if !prefix_ok {
            return Err(InvalidValue::new(
                join(p, "iceoryx2_prefix"),
                &self.iceoryx2_prefix,
                format!("must be 1 to {MAX_PREFIX_LEN} letters, digits, '_' or '-'"),
            ));
        }
        int_in_range(p, "max_actors", self.max_actors, 1, 256)?;
        int_in_range(p, "max_other_nodes", self.max_other_nodes, 1, 64)?;
        int_in_range(p, "transitions_per_batch", self.transitions_per_batch, 1, 65_536)?;
        int_in_range(p, "batch_queue_per_actor", self.batch_queue_per_actor, 1, 1024)?;
        int_in_range(p, "learner_max_held_batches", self.learner_max_held_batches, 1, 4096)?;
        int_in_range(p, "batch_send_timeout_ms", self.batch_send_timeout_ms, 1, 3_600_000)?;
        int_in_range(p, "reject_older_than_versions", self.reject_older_than_versions, 0, 1_000_000)?;
        // 64 Mi weights = 256 MiB per sample: far more than any policy here.
        int_in_range(p, "max_weights", self.max_weights, 1, 64 * 1024 * 1024)?;
        positive(p, "max_abs_action", self.max_abs_action)?;
        in_range(p, "max_abs_action", self.max_abs_action, 0.0, 1e9)?;
        int_in_range(p, "control_queue", self.control_queue, 1, 1024)?;
        int_in_range(p, "cleanup_interval_ms", self.cleanup_interval_ms, 1, 600_000)?;
        // 1 KiB holds no useful animation; 256 MiB per sample is far beyond one.
        int_in_range(p, "max_render_bytes", self.max_render_bytes, 1024, 256 * 1024 * 1024)?;
        Ok(())
    }
}
