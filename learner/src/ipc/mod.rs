//! The actors' rollout source: batches over iceoryx2 shared memory
//! (`grasp_protocol::transport`), from `actor run` processes.
//!
//! One concern a file: [`collect`](RolloutSource::collect) in `collect.rs`
//! (with the reward scaler's stream continuity in `streams.rs` and each
//! batch turned into a fragment in `convert.rs`), who owes which batches in
//! `shares.rs`, evaluations split into parts with their retries in
//! `evaluate.rs`, the final animation in `render.rs`; this file holds the
//! source's state and its waiting.
//!
//! - [`publish_policy`](RolloutSource::publish_policy) publishes the weights,
//!   their layout fingerprint and the observation statistics to every actor
//!   (a late joiner gets the newest at once).
//! - [`collect`](RolloutSource::collect) asks the actors for batches of the
//!   current version (`Collect`): with the synchronous lag policy
//!   (`training.max_policy_lag = 0`) the ⌈min_steps / transitions_per_batch⌉
//!   batches are spread over the actors alive now (iceoryx2's node list;
//!   round robin), which then wait for the next weights; with a lag > 0 the
//!   actors collect without end and batches up to `max_policy_lag` versions
//!   old are used. Older batches are dropped and counted. An actor that dies
//!   owing batches is seen within `transport.cleanup_interval_ms`, and its
//!   share goes to the live actors at once. If nothing usable arrives for
//!   `training.collect_retry_s` anyway, the request is sent again to every
//!   actor.
//! - [`evaluate`](RolloutSource::evaluate) splits the episodes over the
//!   actors alive now (contiguous index ranges, so the seeds do not depend
//!   on the number of actors), and gathers their results; the part of an
//!   actor that dies goes to a live one at once, and a request not answered
//!   within `training.collect_retry_s` is sent to every actor (the first
//!   answer counts).
//! - [`keep_alive`](RolloutSource::keep_alive) serves late joiners during an update.
//! - [`render`](IpcSource::render) asks one live actor for an animation of
//!   episodes of the deterministic policy (`plots/final.gif`), and every
//!   actor if that one dies, or stays silent for `training.collect_retry_s`
//!   while others live; `None` if none came within the timeout.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals};
use grasp_protocol::policy::PolicySnapshot;
use grasp_protocol::transport::{ConnectError, EpisodeStats, LearnerPort, NormaliserStats, RunId, Wake};

use crate::records::IpcStats;
use crate::rollout::{BatchId, EvaluationStop, Fragment, RolloutBatch, RolloutSource, SourceError};

mod collect;
mod convert;
mod evaluate;
mod render;
mod shares;
mod streams;

pub use render::RenderedAnimation;
use streams::Streams;

/// How long one wait for batches lasts at most; the learner serves its
/// transport (late joiners, clean-up) at least this often.
const WAIT_SLICE: Duration = Duration::from_millis(200);

/// The IPC source.
pub struct IpcSource {
    port: LearnerPort,
    config: Config,
    version: Option<u64>,
    collect_requested: Option<u64>,
    /// Batches of the current synchronous request each actor still owes.
    owed: BTreeMap<u32, u64>,
    /// The actors alive at the last look, and when that was.
    live: BTreeSet<u32>,
    live_checked: Option<Instant>,
    /// Actors ever in this host's iceoryx2 node list (local actors).
    local_ever: BTreeSet<u32>,
    /// Per actor: when its last batch came, and from which host.
    heard: BTreeMap<u32, (Instant, String)>,
    /// [`LearnerPort::joins`] at the last collect request.
    joins_seen: u64,
    next_request_id: u64,
    actors_seen: BTreeSet<u32>,
    last_batch_actors: BTreeSet<u32>,
    pending: Vec<(BatchId, Fragment, EpisodeStats)>,
    /// Per actor: the port and sequence number of the batch that would carry
    /// on the last one used (see [`Fragment::continues_previous`]).
    streams: Streams,
    collected: Vec<BatchId>,
    interrupted: bool,
    stats: IpcStats,
}

impl std::fmt::Debug for IpcSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IpcSource").field("run", self.port.run()).field("version", &self.version).finish()
    }
}

impl IpcSource {
    /// Opens the learner's side of run `run`.
    pub fn connect(config: &Config, run: &RunId) -> Result<Self, ConnectError> {
        Ok(Self {
            port: LearnerPort::connect(config, run)?,
            config: config.clone(),
            version: None,
            collect_requested: None,
            owed: BTreeMap::new(),
            live: BTreeSet::new(),
            live_checked: None,
            local_ever: BTreeSet::new(),
            heard: BTreeMap::new(),
            joins_seen: 0,
            next_request_id: 1,
            actors_seen: BTreeSet::new(),
            last_batch_actors: BTreeSet::new(),
            pending: Vec::new(),
            streams: Streams::default(),
            collected: Vec::new(),
            interrupted: false,
            stats: IpcStats::default(),
        })
    }

    /// True once SIGINT/SIGTERM ended a wait (the source then returns errors).
    pub fn interrupted(&self) -> bool {
        self.interrupted
    }

    /// Every actor id that delivered a batch so far.
    pub fn actors_seen(&self) -> &BTreeSet<u32> {
        &self.actors_seen
    }

    /// The actor ids whose batches the last [`collect`](RolloutSource::collect) returned.
    pub fn last_batch_actors(&self) -> &BTreeSet<u32> {
        &self.last_batch_actors
    }

    /// The counters, with the port's refused and lost batches.
    pub fn stats(&self) -> IpcStats {
        let port = self.port.stats();
        IpcStats { batches_rejected: port.rejected.total(), batches_lost: port.lost, ..self.stats.clone() }
    }

    /// Tells every actor (also later ones) to stop.
    pub fn stop(&mut self) -> Result<(), SourceError> {
        self.port.send_stop().map_err(|e| self.error(format!("cannot send stop: {e}")))
    }

    fn error(&self, message: String) -> SourceError {
        SourceError { source_name: "ipc".into(), message }
    }

    fn current(&self) -> Result<u64, SourceError> {
        self.version.ok_or_else(|| self.error("no policy published yet; call publish_policy first".into()))
    }

    /// Reads and drops the evaluation results that came while no evaluation
    /// was waiting (parts of one that ended early): the port's wait wakes
    /// while any message is unread, so one left in the queue would turn
    /// every wait into a spin that takes a core from the actors.
    fn drop_late_eval_results(&mut self) -> Result<(), SourceError> {
        while let Some(r) = self
            .port
            .receive_eval_result()
            .map_err(|e| self.error(format!("receiving an evaluation result failed: {e}")))?
        {
            tracing::debug!(actor_id = r.actor_id, request_id = r.request_id, "a late evaluation result, dropped");
            self.stats.eval_results_dropped += 1;
        }
        Ok(())
    }

    /// Sleeps until something arrives (at most `WAIT_SLICE`); an error on SIGINT/SIGTERM.
    fn wait(&mut self) -> Result<(), SourceError> {
        self.wait_at_most(WAIT_SLICE)
    }

    /// Sleeps until something arrives (at most `WAIT_SLICE` and `limit`); an error on SIGINT/SIGTERM.
    fn wait_at_most(&mut self, limit: Duration) -> Result<(), SourceError> {
        match self.port.wait(WAIT_SLICE.min(limit)) {
            Ok(Wake::TerminationRequest) => {
                self.interrupted = true;
                Err(self.error("interrupted by SIGINT/SIGTERM".into()))
            }
            Ok(_) => Ok(()),
            Err(e) => Err(self.error(format!("waiting for the actors failed: {e}"))),
        }
    }

    /// Takes every batch that arrived into `pending`, converted.
    fn drain_batches(&mut self) -> Result<(), SourceError> {
        let dim = self.config.observation.preset.dim();
        loop {
            let received = self.port.receive().map_err(|e| self.error(format!("receiving a batch failed: {e}")))?;
            let Some(batch) = received else { return Ok(()) };
            let h = batch.header();
            let host = batch.host().to_owned();
            let known = self.heard.insert(h.actor_id, (Instant::now(), host.clone()));
            if known.is_none_or(|(_, was)| was != host) {
                tracing::info!(actor_id = h.actor_id, host = %host, "batches from this actor's host");
            }
            let id = BatchId {
                actor_id: h.actor_id,
                host,
                latency_ms: batch.latency_ms(),
                port: batch.port_id(),
                sequence: h.sequence,
                policy_version: h.policy_version,
                transitions: u64::from(h.transitions),
                replayed: h.replayed != 0,
            };
            let (fragment, episodes) = convert::fragment_of(h, batch.transitions(), dim);
            drop(batch);
            self.pending.push((id, fragment, episodes));
        }
    }
}

impl RolloutSource for IpcSource {
    fn name(&self) -> &str {
        "ipc"
    }

    fn publish_policy(&mut self, policy: &PolicySnapshot) -> Result<(), SourceError> {
        let version = policy.policy_version();
        self.port
            .publish_weights(
                version,
                policy.layout().fingerprint(),
                &NormaliserStats::from_normaliser(policy.normaliser()),
                policy.weights(),
            )
            .map_err(|e| self.error(format!("cannot publish weights version {version}: {e}")))?;
        self.version = Some(version);
        Ok(())
    }

    fn collect(&mut self, min_steps: usize) -> Result<RolloutBatch, SourceError> {
        self.collect_batches(min_steps)
    }

    fn evaluate(
        &mut self,
        request: &EvaluationRequest,
        stop: EvaluationStop,
    ) -> Result<Option<EvaluationTotals>, SourceError> {
        self.evaluate_in_parts(request, stop)
    }

    fn keep_alive(&mut self) {
        self.port.poll();
    }

    fn collected_batches(&self) -> &[BatchId] {
        &self.collected
    }
}
