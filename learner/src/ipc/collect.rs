//! Collecting an iteration's batches: asked for (again at once when every
//! share came and more is needed), waited for, too old ones dropped and
//! counted, each fragment marked as carrying on its actor's last one or not.

use std::time::{Duration, Instant};

use super::IpcSource;
use crate::rollout::{RolloutBatch, SourceError};

impl IpcSource {
    /// [`RolloutSource::collect`](crate::rollout::RolloutSource::collect): at least
    /// `min_steps` transitions of batches at most `training.max_policy_lag`
    /// versions old (older ones dropped and counted), asked for and asked
    /// again as the lag policy says.
    pub(super) fn collect_batches(&mut self, min_steps: usize) -> Result<RolloutBatch, SourceError> {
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
                    self.streams.break_stream(id.actor_id);
                    continue;
                }
                fragment.continues_previous = self.streams.use_batch(&id);
                if fragment.policy_versions[0] == version {
                    if let Some(n) = self.owed.get_mut(&id.actor_id) {
                        *n = n.saturating_sub(1);
                    }
                }
                lags.push(lag);
                steps += fragment.len();
                self.stats.batches_used += 1;
                self.stats.batches_replayed += u64::from(id.replayed);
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
            } else if !self.owed.is_empty() && self.owed.values().all(|n| *n == 0) {
                // Every share asked for came and more is needed (a request
                // to every actor asked for one batch each, see
                // `request_collect`): ask for the rest now, from the actors
                // known by now.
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
}
