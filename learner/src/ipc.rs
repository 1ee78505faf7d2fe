//! The actors' rollout source: batches over iceoryx2 shared memory
//! (`grasp_protocol::transport`), from `actor run` processes.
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

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals};
use grasp_protocol::policy::PolicySnapshot;
use grasp_protocol::transport::{
    ConnectError, ControlMessage, EpisodeStats, LearnerPort, NormaliserStats, RunId, Wake,
};

use crate::rollout::{
    needs_bootstrap, BatchId, Bootstrap, EvaluationStop, Fragment, RolloutBatch, RolloutSource, SourceError,
};

/// How long one wait for batches lasts at most; the learner serves its
/// transport (late joiners, clean-up) at least this often.
const WAIT_SLICE: Duration = Duration::from_millis(200);

/// Counters of the IPC source (in `summary.json` as `transport`).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct IpcStats {
    /// Batches used for training.
    pub batches_used: u64,
    /// Batches dropped for being older than `training.max_policy_lag` versions.
    pub batches_stale: u64,
    /// Collect requests sent again after `training.collect_retry_s` without a batch.
    pub collect_retries: u64,
    /// Evaluation requests sent again to every actor.
    pub eval_retries: u64,
    /// Times the share of an actor that died owing batches or an evaluation
    /// went to the live actors at once.
    pub shares_reassigned: u64,
    /// Evaluation parts still running when their evaluation ended early
    /// (`training.eval_stop_once_target_unreachable`).
    #[serde(default)]
    pub eval_parts_abandoned: u64,
    /// Evaluation results that came when no evaluation waited for them (the
    /// abandoned parts, and answers to requests sent twice): read and dropped.
    #[serde(default)]
    pub eval_results_dropped: u64,
}

/// An animation an actor drew and sent ([`IpcSource::render`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenderedAnimation {
    /// The GIF file's bytes.
    pub gif: Vec<u8>,
    /// Frames in it.
    pub frames: u32,
    /// The actor that drew it.
    pub actor_id: u32,
    /// The weights version it drew.
    pub policy_version: u64,
}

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
    streams: HashMap<u32, (String, u64)>,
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
            streams: HashMap::new(),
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

    /// The counters.
    pub fn stats(&self) -> &IpcStats {
        &self.stats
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

    /// Asks for `request`'s episodes drawn as one animation with the
    /// current weights' deterministic policy: from one live actor, then from
    /// every actor once that one is gone, or silent for
    /// `training.collect_retry_s` while other actors live. Returns the first animation that answers
    /// the request, or `None` if none arrived within `timeout`; an error on
    /// SIGINT/SIGTERM or a transport failure.
    pub fn render(
        &mut self,
        request: &EvaluationRequest,
        timeout: Duration,
    ) -> Result<Option<RenderedAnimation>, SourceError> {
        let version = self.current()?;
        let every = ControlMessage::EVERY_ACTOR;
        let id = self.next_request_id;
        self.next_request_id += 1;
        let deadline = Instant::now() + timeout;
        let retry_after = Duration::from_secs_f64(self.config.training.collect_retry_s);
        let mut asked = self.live_actors(true).first().copied().unwrap_or(every);
        let send_error = |s: &Self, e| s.error(format!("cannot send the render request: {e}"));
        self.port.send_render(asked, id, version, request).map_err(|e| send_error(self, e))?;
        let mut sent = Instant::now();
        loop {
            while let Some(r) =
                self.port.receive_render().map_err(|e| self.error(format!("receiving an animation failed: {e}")))?
            {
                let h = *r.header();
                if h.request_id != id {
                    tracing::debug!(
                        request_id = h.request_id,
                        actor_id = h.actor_id,
                        "an animation for an older request"
                    );
                    continue;
                }
                return Ok(Some(RenderedAnimation {
                    gif: r.gif().to_vec(),
                    frames: h.frames,
                    actor_id: h.actor_id,
                    policy_version: h.policy_version,
                }));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            // A busy actor is silent too: others are asked after the retry
            // time only if there are others; a dead one's request goes at once.
            let live = self.live_actors(false);
            let gone = !live.contains(&asked);
            let others = live.iter().any(|a| *a != asked);
            if asked != every && (gone || (others && sent.elapsed() > retry_after)) {
                tracing::warn!(actor_id = asked, gone, "no animation from the actor asked; asking every actor");
                asked = every;
                self.port.send_render(asked, id, version, request).map_err(|e| send_error(self, e))?;
                sent = Instant::now();
            }
            // Batches that arrive meanwhile (lag > 0) wait in `pending`.
            self.drain_batches()?;
            self.drop_late_eval_results()?;
            self.wait_at_most(deadline - now)?;
        }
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
            };
            let (fragment, episodes) = convert(h, batch.transitions(), dim);
            drop(batch);
            self.pending.push((id, fragment, episodes));
        }
    }

    /// Asks `actor` for the evaluation `part` with weights `version` under a
    /// new request id, and returns the id.
    fn send_new_evaluation_part(
        &mut self,
        actor: u32,
        version: u64,
        part: &EvaluationRequest,
    ) -> Result<u64, SourceError> {
        let id = self.next_request_id;
        self.next_request_id += 1;
        self.send_evaluation_part(actor, id, version, part)?;
        Ok(id)
    }

    /// Asks `actor` (or every actor) for the evaluation `part`, request `id`.
    fn send_evaluation_part(
        &mut self,
        actor: u32,
        id: u64,
        version: u64,
        part: &EvaluationRequest,
    ) -> Result<(), SourceError> {
        self.port
            .send_evaluate(actor, id, version, part)
            .map_err(|e| self.error(format!("cannot send an evaluation request: {e}")))
    }

    /// The actors alive now, looked at most every
    /// `transport.cleanup_interval_ms`, or now when `force`d: this host's
    /// (iceoryx2's node list) and the remote ones, which that list cannot
    /// show (they reach this host through a tunnel): an actor never listed
    /// here whose last batch came within `tunnel.remote_actor_timeout_s`.
    fn live_actors(&mut self, force: bool) -> &BTreeSet<u32> {
        let interval = Duration::from_millis(self.config.transport.cleanup_interval_ms);
        if force || self.live_checked.is_none_or(|t| t.elapsed() >= interval) {
            let local = self.port.live_actor_ids();
            self.local_ever.extend(local.iter().copied());
            let remote = self.remote_actors(true);
            self.live = local.into_iter().chain(remote).collect();
            self.live_checked = Some(Instant::now());
        }
        &self.live
    }

    /// Actors never in this host's node list that sent batches: those heard
    /// within `tunnel.remote_actor_timeout_s` if `recent`, else those not.
    fn remote_actors(&self, recent: bool) -> Vec<u32> {
        let timeout = Duration::from_secs_f64(self.config.tunnel.remote_actor_timeout_s);
        self.heard
            .iter()
            .filter(|(a, (at, _))| !self.local_ever.contains(a) && (at.elapsed() < timeout) == recent)
            .map(|(a, _)| *a)
            .collect()
    }

    /// Asks for the batches still missing for `version`. Synchronous: the
    /// `missing_steps` in batches, spread over the actors alive now (round
    /// robin from `version`, so one actor is not always first), or the same
    /// share to every actor when some live actor has not delivered yet (it
    /// may not see a message addressed to another) or `broadcast` is set;
    /// with a lag > 0: every actor, without end.
    fn request_collect(&mut self, version: u64, missing_steps: usize, broadcast: bool) -> Result<(), SourceError> {
        let every = ControlMessage::EVERY_ACTOR;
        let send_error = |s: &Self, e| s.error(format!("cannot send the collect request: {e}"));
        self.owed.clear();
        if self.config.training.max_policy_lag > 0 {
            self.port.send_collect(every, version, u64::MAX).map_err(|e| send_error(self, e))?;
        } else {
            let per_batch = self.config.transport.transitions_per_batch as usize;
            let batches = missing_steps.div_ceil(per_batch).max(1) as u64;
            let live: Vec<u32> = self.live_actors(true).iter().copied().collect();
            let newcomer = live.iter().any(|a| !self.actors_seen.contains(a));
            // A remote actor that went silent (a tunnel or link down) is
            // not alive any more; only a request to every actor reaches it
            // when it is back.
            let lapsed = self.remote_actors(false);
            if !lapsed.is_empty() {
                tracing::debug!(?lapsed, "remote actors silent for tunnel.remote_actor_timeout_s; asking every actor");
            }
            // Someone joined since the last request: maybe a remote actor,
            // which no node list shows before its first batch.
            let joined = self.port.joins() != self.joins_seen && self.port.tunnel_present();
            self.joins_seen = self.port.joins();
            if broadcast || live.is_empty() || newcomer || joined || !lapsed.is_empty() {
                let each = batches.div_ceil(live.len().max(1) as u64);
                self.port.send_collect(every, version, each).map_err(|e| send_error(self, e))?;
                self.owed = live.iter().map(|&a| (a, each)).collect();
            } else {
                for (actor, share) in round_robin(&live, version, batches) {
                    self.port.send_collect(actor, version, share).map_err(|e| send_error(self, e))?;
                    self.owed.insert(actor, share);
                }
            }
        }
        self.collect_requested = Some(version);
        Ok(())
    }

    /// Gives the batches owed by actors that are no longer alive to the live
    /// ones at once, so a crashed actor costs its share of throughput, not
    /// a `training.collect_retry_s` wait per iteration.
    fn reassign_dead_shares(&mut self, version: u64) -> Result<(), SourceError> {
        if self.owed.is_empty() {
            return Ok(());
        }
        let live = self.live_actors(false).clone();
        let dead: Vec<(u32, u64)> =
            self.owed.iter().filter(|(a, n)| **n > 0 && !live.contains(a)).map(|(a, n)| (*a, *n)).collect();
        if dead.is_empty() || live.is_empty() {
            return Ok(());
        }
        let lost: u64 = dead.iter().map(|(_, n)| n).sum();
        for (a, _) in &dead {
            self.owed.remove(a);
        }
        let alive: Vec<u32> = live.into_iter().collect();
        for (actor, extra) in round_robin(&alive, version, lost) {
            let quota = self.owed.get(&actor).copied().unwrap_or(0) + extra;
            self.port
                .send_collect(actor, version, quota)
                .map_err(|e| self.error(format!("cannot send the collect request: {e}")))?;
            self.owed.insert(actor, quota);
        }
        self.stats.shares_reassigned += 1;
        tracing::info!(
            dead = ?dead.iter().map(|(a, _)| a).collect::<Vec<_>>(),
            batches = lost,
            to = ?alive,
            "an actor died owing batches; its share goes to the live actors"
        );
        Ok(())
    }
}

/// `batches` spread over `actors` from position `version % n` on: actor i
/// of the rotation gets ⌈(batches − i) / n⌉ (only non-zero shares).
fn round_robin(actors: &[u32], version: u64, batches: u64) -> Vec<(u32, u64)> {
    let n = actors.len() as u64;
    if n == 0 {
        return Vec::new();
    }
    let offset = version % n;
    (0..n)
        .map(|i| (actors[((offset + i) % n) as usize], (batches + n - 1 - i) / n))
        .filter(|(_, share)| *share > 0)
        .collect()
}

/// One received batch as a fragment (its `continues_previous` is decided by
/// the caller), with the sums of the episodes that ended in it.
fn convert(
    header: &grasp_protocol::transport::BatchHeader,
    transitions: &[grasp_protocol::transport::Transition],
    dim: usize,
) -> (Fragment, EpisodeStats) {
    let n = header.transitions as usize;
    let used = &transitions[..n];
    let mut f = Fragment {
        actor_id: header.actor_id,
        continues_previous: false,
        observations: Vec::with_capacity(n * dim),
        actions: Vec::with_capacity(n * 2),
        log_probs: Vec::with_capacity(n),
        rewards: Vec::with_capacity(n),
        terminated: Vec::with_capacity(n),
        truncated: Vec::with_capacity(n),
        policy_versions: vec![header.policy_version; n],
        bootstraps: Vec::new(),
    };
    // The k-th truncated transition's next observation is the header's entry k.
    let mut truncated_next = header.truncated_next_observations[..header.truncations as usize].iter();
    for (t, tr) in used.iter().enumerate() {
        let (terminated, truncated) = (tr.terminal == 1, tr.truncated == 1);
        f.observations.extend_from_slice(&tr.observation[..dim]);
        f.actions.extend_from_slice(&tr.action);
        f.log_probs.push(tr.log_prob);
        f.rewards.push(tr.reward);
        f.terminated.push(terminated);
        f.truncated.push(truncated);
        if needs_bootstrap(terminated, truncated, t + 1 == n) {
            let next = if truncated {
                truncated_next.next().expect("the batch check matched truncations to the header's table")
            } else {
                &header.final_observation
            };
            f.bootstraps.push(Bootstrap { step: t, observation: next[..dim].to_vec() });
        }
    }
    (f, header.episodes)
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
        let version = self.current()?;
        let max_lag = self.config.training.max_policy_lag;
        let retry_after = Duration::from_secs_f64(self.config.training.collect_retry_s);
        let mut out = RolloutBatch::default();
        let mut steps = 0usize;
        let mut last_progress = Instant::now();
        let mut lags = Vec::new();
        self.last_batch_actors.clear();
        self.collected.clear();
        loop {
            self.drain_batches()?;
            for (id, mut fragment, episodes) in std::mem::take(&mut self.pending) {
                let lag = version.saturating_sub(fragment.policy_versions[0]);
                if lag > max_lag {
                    self.stats.batches_stale += 1;
                    // The actor's next batch does not carry on the last one used.
                    self.streams.remove(&id.actor_id);
                    continue;
                }
                let carries_on = (id.port.clone(), id.sequence);
                fragment.continues_previous = self.streams.get(&id.actor_id) == Some(&carries_on);
                self.streams.insert(id.actor_id, (id.port.clone(), id.sequence + 1));
                if fragment.policy_versions[0] == version {
                    if let Some(n) = self.owed.get_mut(&id.actor_id) {
                        *n = n.saturating_sub(1);
                    }
                }
                lags.push(lag);
                steps += fragment.len();
                self.stats.batches_used += 1;
                self.actors_seen.insert(id.actor_id);
                self.last_batch_actors.insert(id.actor_id);
                out.fragments.push(fragment);
                out.episodes.add(&episodes);
                self.collected.push(id);
                last_progress = Instant::now();
            }
            if steps >= min_steps {
                break;
            }
            if self.collect_requested != Some(version) {
                self.request_collect(version, min_steps - steps, false)?;
            } else if last_progress.elapsed() > retry_after {
                tracing::warn!(
                    policy_version = version,
                    have_steps = steps,
                    need_steps = min_steps,
                    actors = self.port.connected_actors(),
                    "no batch for training.collect_retry_s; asking the connected actors again"
                );
                self.stats.collect_retries += 1;
                self.request_collect(version, min_steps - steps, true)?;
                last_progress = Instant::now();
            } else {
                self.reassign_dead_shares(version)?;
            }
            // A late evaluation result left unread would end every wait at once.
            self.drop_late_eval_results()?;
            self.wait()?;
        }
        // Fragments in arrival order differ between runs with several actors;
        // sorted by actor (stable), one actor's order is kept.
        out.fragments.sort_by_key(|f| f.actor_id);
        let lag_max = lags.iter().copied().max().unwrap_or(0);
        let lag_mean = lags.iter().sum::<u64>() as f64 / lags.len().max(1) as f64;
        tracing::debug!(policy_version = version, steps, lag_mean, lag_max, "collected");
        Ok(out)
    }

    fn evaluate(
        &mut self,
        request: &EvaluationRequest,
        stop: EvaluationStop,
    ) -> Result<Option<EvaluationTotals>, SourceError> {
        let version = self.current()?;
        let live: Vec<u32> = self.live_actors(true).iter().copied().collect();
        let actors: Vec<u32> = if live.is_empty() { vec![ControlMessage::EVERY_ACTOR] } else { live };
        // Contiguous parts of the request, handed out in order, one part per
        // actor at a time and the next to whichever actor answers: the seeds
        // do not depend on how many actors share the work or who ran what.
        let part_episodes = self.config.training.eval_part_episodes.max(1);
        let mut handed_out = 0u64;
        let mut next_part = || {
            let count = part_episodes.min(request.episodes - handed_out);
            let part = (count > 0).then(|| EvaluationRequest {
                first_episode: request.first_episode + handed_out,
                episodes: count,
                ..*request
            });
            handed_out += count;
            part
        };
        // request id → (the actor asked, its part)
        let mut open: BTreeMap<u64, (u32, EvaluationRequest)> = BTreeMap::new();
        for &actor in &actors {
            let Some(part) = next_part() else { break };
            let id = self.send_new_evaluation_part(actor, version, &part)?;
            open.insert(id, (actor, part));
        }
        let retry_after = Duration::from_secs_f64(self.config.training.collect_retry_s);
        let mut last_progress = Instant::now();
        let mut totals = EvaluationTotals::default();
        while !open.is_empty() {
            while let Some(r) = self
                .port
                .receive_eval_result()
                .map_err(|e| self.error(format!("receiving an evaluation result failed: {e}")))?
            {
                // Parts of an evaluation that ended early arrive late: not asked for now.
                let Some((_, part)) = open.remove(&r.request_id) else {
                    self.stats.eval_results_dropped += 1;
                    continue;
                };
                if r.policy_version != version {
                    tracing::warn!(
                        actor_id = r.actor_id,
                        got = r.policy_version,
                        version,
                        "evaluation of another version"
                    );
                }
                if r.totals.episodes != part.episodes {
                    return Err(self.error(format!(
                        "actor {} answered evaluation request {} with {} episodes, not the {} asked for",
                        r.actor_id, r.request_id, r.totals.episodes, part.episodes
                    )));
                }
                totals.add(&r.totals);
                last_progress = Instant::now();
                if stop.decided(&totals, request.episodes) {
                    tracing::debug!(
                        episodes = totals.episodes,
                        of = request.episodes,
                        successes = totals.successes(),
                        "evaluation decided: the target is out of reach"
                    );
                    // Their answers come later and are dropped then.
                    self.stats.eval_parts_abandoned += open.len() as u64;
                    return Ok(Some(totals));
                }
                if let Some(more) = next_part() {
                    let id = self.send_new_evaluation_part(r.actor_id, version, &more)?;
                    open.insert(id, (r.actor_id, more));
                }
            }
            if open.is_empty() {
                break;
            }
            // Batches that arrive meanwhile (lag > 0) wait in `pending`.
            self.drain_batches()?;
            // A part held by an actor that died goes to a live one at once.
            let live: Vec<u32> = self.live_actors(false).iter().copied().collect();
            let orphans: Vec<u64> = open
                .iter()
                .filter(|(_, (a, _))| *a != ControlMessage::EVERY_ACTOR && !live.contains(a))
                .map(|(id, _)| *id)
                .collect();
            for (k, id) in orphans.into_iter().enumerate() {
                let Some(&to) = live.get(k % live.len().max(1)) else { break };
                let part = open[&id].1;
                self.send_evaluation_part(to, id, version, &part)?;
                tracing::info!(
                    request_id = id,
                    from = open[&id].0,
                    to,
                    "an actor died during an evaluation; its part goes to a live actor"
                );
                open.insert(id, (to, part));
                self.stats.shares_reassigned += 1;
            }
            if last_progress.elapsed() > retry_after {
                tracing::warn!(missing = open.len(), "evaluation requests unanswered; asking every actor");
                for (&id, (_, part)) in &open {
                    self.send_evaluation_part(ControlMessage::EVERY_ACTOR, id, version, part)?;
                }
                self.stats.eval_retries += 1;
                last_progress = Instant::now();
            }
            self.wait()?;
        }
        Ok(Some(totals))
    }

    fn keep_alive(&mut self) {
        self.port.poll();
    }

    fn collected_batches(&self) -> &[BatchId] {
        &self.collected
    }
}
