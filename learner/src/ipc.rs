//! The actors' rollout source: batches over iceoryx2 shared memory
//! (`grasp_protocol::transport`), from `actor run` processes.
//!
//! - [`publish_policy`](RolloutSource::publish_policy) publishes the weights,
//!   their layout fingerprint and the observation statistics to every actor
//!   (a late joiner gets the newest at once).
//! - [`collect`](RolloutSource::collect) asks the actors for batches of the
//!   current version (`Collect`): with the synchronous lag policy
//!   (`training.max_policy_lag = 0`) the ⌈min_steps / transitions_per_batch⌉
//!   batches are spread over the actors (round robin), which then wait for
//!   the next weights; with a lag > 0 the actors collect without
//!   end and batches up to `max_policy_lag` versions old are used. Older
//!   batches are dropped and counted. If nothing usable arrives for
//!   `training.collect_retry_s`, the request is sent again to the actors
//!   connected then (an actor died holding part of the quota).
//! - [`evaluate`](RolloutSource::evaluate) splits the episodes over the
//!   actors seen so far (contiguous index ranges, so the seeds do not depend
//!   on the number of actors), and gathers their results; a request not
//!   answered within `training.collect_retry_s` is sent to every actor
//!   (the first answer counts).
//! - [`keep_alive`](RolloutSource::keep_alive) serves late joiners during an update.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::policy::{PolicySnapshot, RunningStatistics};
use grasp_protocol::transport::{ConnectError, ControlMessage, LearnerPort, NormaliserStats, RunId, Wake};

use crate::rollout::{
    BatchId, Bootstrap, EpisodeSummary, Evaluation, Fragment, RolloutBatch, RolloutSource, SourceError,
};

/// How long one wait for batches lasts at most; the learner serves its
/// transport (late joiners, clean-up) at least this often.
const WAIT_SLICE: Duration = Duration::from_millis(200);

/// Counters of the IPC source.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct IpcStats {
    /// Batches used for training.
    pub batches_used: u64,
    /// Batches dropped for being older than `training.max_policy_lag` versions.
    pub batches_stale: u64,
    /// Collect requests sent again after `training.collect_retry_s` without a batch.
    pub collect_retries: u64,
    /// Evaluation requests sent again to every actor.
    pub eval_retries: u64,
}

/// The IPC source.
pub struct IpcSource {
    port: LearnerPort,
    config: Config,
    version: Option<u64>,
    collect_requested: Option<u64>,
    next_request_id: u64,
    actors_seen: BTreeSet<u32>,
    last_batch_actors: BTreeSet<u32>,
    pending: Vec<(BatchId, Fragment, Vec<EpisodeSummary>)>,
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
            next_request_id: 1,
            actors_seen: BTreeSet::new(),
            last_batch_actors: BTreeSet::new(),
            pending: Vec::new(),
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

    /// Sleeps until something arrives (at most `WAIT_SLICE`); an error on SIGINT/SIGTERM.
    fn wait(&mut self) -> Result<(), SourceError> {
        match self.port.wait(WAIT_SLICE) {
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
            let id = BatchId {
                actor_id: h.actor_id,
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

    /// Asks for the batches still missing for `version`. Synchronous: the
    /// `missing_steps` in batches, spread over the actors that delivered
    /// before (round robin from `version`, so one actor is not always first),
    /// or over every actor when some connected actor has not delivered yet or
    /// `broadcast` is set; with a lag > 0: every actor, without end.
    fn request_collect(&mut self, version: u64, missing_steps: usize, broadcast: bool) -> Result<(), SourceError> {
        let every = ControlMessage::EVERY_ACTOR;
        let send_error = |s: &Self, e| s.error(format!("cannot send the collect request: {e}"));
        if self.config.training.max_policy_lag > 0 {
            self.port.send_collect(every, version, u64::MAX).map_err(|e| send_error(self, e))?;
        } else {
            let per_batch = self.config.transport.transitions_per_batch as usize;
            let batches = missing_steps.div_ceil(per_batch).max(1) as u64;
            let connected = self.port.connected_actors().max(1);
            let known: Vec<u32> = self.actors_seen.iter().copied().collect();
            if broadcast || known.is_empty() || connected > known.len() {
                let each = batches.div_ceil(connected as u64);
                self.port.send_collect(every, version, each).map_err(|e| send_error(self, e))?;
            } else {
                let n = known.len() as u64;
                let offset = version % n;
                for i in 0..n {
                    let actor = known[((offset + i) % n) as usize];
                    // Actor i of the rotation gets ⌈(batches − i) / n⌉ batches.
                    let share = (batches + n - 1 - i) / n;
                    if share > 0 {
                        self.port.send_collect(actor, version, share).map_err(|e| send_error(self, e))?;
                    }
                }
            }
        }
        self.collect_requested = Some(version);
        Ok(())
    }
}

/// One received batch as a fragment, with its episodes (the batch carries
/// sums only: each of its n episodes is given the mean return and length,
/// and the first `successes` of them success, so means and rates are exact).
fn convert(
    header: &grasp_protocol::transport::BatchHeader,
    transitions: &[grasp_protocol::transport::Transition],
    dim: usize,
) -> (Fragment, Vec<EpisodeSummary>) {
    let n = header.transitions as usize;
    let used = &transitions[..n];
    let mut f = Fragment {
        env_id: u64::from(header.actor_id),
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
        f.observations.extend_from_slice(&tr.observation[..dim]);
        f.actions.extend_from_slice(&tr.action);
        f.log_probs.push(tr.log_prob);
        f.rewards.push(tr.reward);
        f.terminated.push(tr.terminal == 1);
        f.truncated.push(tr.truncated == 1);
        if tr.truncated == 1 {
            let next = truncated_next.next().expect("the batch check matched truncations to the header's table");
            f.bootstraps.push(Bootstrap { step: t, observation: next[..dim].to_vec() });
        } else if t + 1 == n && tr.terminal == 0 {
            f.bootstraps.push(Bootstrap { step: t, observation: header.final_observation[..dim].to_vec() });
        }
    }
    let e = &header.episodes;
    let k = f64::from(e.episodes.max(1));
    let episodes = (0..e.episodes)
        .map(|i| EpisodeSummary {
            raw_return: e.return_sum / k,
            length: (e.length_sum_steps as f64 / k).round() as u64,
            success: i < e.successes,
        })
        .collect();
    (f, episodes)
}

impl RolloutSource for IpcSource {
    fn name(&self) -> &str {
        "ipc"
    }

    fn publish_policy(&mut self, policy: &PolicySnapshot) -> Result<(), SourceError> {
        let dim = policy.layout().observation_dim;
        let statistics =
            policy.normaliser().map(|n| n.statistics.clone()).unwrap_or_else(|| RunningStatistics::new(dim));
        let version = policy.policy_version();
        self.port
            .publish_weights(
                version,
                policy.layout().fingerprint(),
                &NormaliserStats::from_statistics(&statistics),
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
            for (id, fragment, episodes) in std::mem::take(&mut self.pending) {
                let lag = version.saturating_sub(fragment.policy_versions[0]);
                if lag > max_lag {
                    self.stats.batches_stale += 1;
                    continue;
                }
                lags.push(lag);
                steps += fragment.len();
                self.stats.batches_used += 1;
                self.actors_seen.insert(fragment.env_id as u32);
                self.last_batch_actors.insert(fragment.env_id as u32);
                out.fragments.push(fragment);
                out.episodes.extend(episodes);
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
            }
            self.wait()?;
        }
        // Fragments in arrival order differ between runs with several actors;
        // sorted by actor (stable), one actor's order is kept.
        out.fragments.sort_by_key(|f| f.env_id);
        let lag_max = lags.iter().copied().max().unwrap_or(0);
        let lag_mean = lags.iter().sum::<u64>() as f64 / lags.len().max(1) as f64;
        tracing::debug!(policy_version = version, steps, lag_mean, lag_max, "collected");
        Ok(out)
    }

    fn evaluate(&mut self, episodes: u64) -> Result<Option<Evaluation>, SourceError> {
        let version = self.current()?;
        let actors: Vec<u32> = if self.actors_seen.is_empty() {
            vec![ControlMessage::EVERY_ACTOR]
        } else {
            self.actors_seen.iter().copied().collect()
        };
        let share = episodes.div_ceil(actors.len() as u64);
        // request id → (actor, first episode, episodes)
        let mut open: BTreeMap<u64, (u32, u64, u64)> = BTreeMap::new();
        let mut first = 0u64;
        for &actor in &actors {
            let count = share.min(episodes - first);
            if count == 0 {
                break;
            }
            let id = self.next_request_id;
            self.next_request_id += 1;
            self.port
                .send_evaluate(actor, id, version, first, count)
                .map_err(|e| self.error(format!("cannot send an evaluation request: {e}")))?;
            open.insert(id, (actor, first, count));
            first += count;
        }
        let retry_after = Duration::from_secs_f64(self.config.training.collect_retry_s);
        let mut last_progress = Instant::now();
        let (mut n, mut successes, mut return_sum, mut length_sum) = (0u64, 0u64, 0.0f64, 0u64);
        while !open.is_empty() {
            while let Some(r) = self
                .port
                .receive_eval_result()
                .map_err(|e| self.error(format!("receiving an evaluation result failed: {e}")))?
            {
                if open.remove(&r.request_id).is_some() {
                    if r.policy_version != version {
                        tracing::warn!(
                            actor_id = r.actor_id,
                            got = r.policy_version,
                            version,
                            "evaluation of another version"
                        );
                    }
                    n += r.episodes;
                    successes += r.successes;
                    return_sum += r.return_sum;
                    length_sum += r.length_sum_steps;
                    last_progress = Instant::now();
                }
            }
            if open.is_empty() {
                break;
            }
            // Batches that arrive meanwhile (lag > 0) wait in `pending`.
            self.drain_batches()?;
            if last_progress.elapsed() > retry_after {
                tracing::warn!(missing = open.len(), "evaluation requests unanswered; asking every actor");
                for (&id, &(_, first, count)) in &open {
                    self.port
                        .send_evaluate(ControlMessage::EVERY_ACTOR, id, version, first, count)
                        .map_err(|e| self.error(format!("cannot send an evaluation request: {e}")))?;
                }
                self.stats.eval_retries += 1;
                last_progress = Instant::now();
            }
            self.wait()?;
        }
        let k = n.max(1) as f64;
        Ok(Some(Evaluation {
            policy_version: version,
            episodes: n,
            successes,
            success_rate: successes as f64 / k,
            mean_return: return_sum / k,
            mean_length: length_sum as f64 / k,
        }))
    }

    fn keep_alive(&mut self) {
        self.port.poll();
    }

    fn collected_batches(&self) -> &[BatchId] {
        &self.collected
    }
}
