//! Evaluations: the request split into contiguous parts (so the seeds do
//! not depend on how many actors share the work), handed out one part per
//! actor at a time, with retries and dead actors' parts reassigned.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals};
use grasp_protocol::transport::ControlMessage;

use super::IpcSource;
use crate::rollout::{EvaluationStop, SourceError};

impl IpcSource {
    /// Asks `actor` for the evaluation `part` with weights `version` under a
    /// new request id, and returns the id.
    pub(super) fn send_new_evaluation_part(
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
    pub(super) fn send_evaluation_part(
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

    /// [`RolloutSource::evaluate`](crate::rollout::RolloutSource::evaluate): `request` in
    /// contiguous parts of `training.eval_part_episodes`, one part per actor
    /// at a time; the part of an actor that dies goes to a live one at once,
    /// and unanswered parts go to every actor after `training.collect_retry_s`.
    pub(super) fn evaluate_in_parts(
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
}
