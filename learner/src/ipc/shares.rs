//! Who owes which batches: the synchronous lag policy's requests spread
//! over the actors alive now (this host's node list and the remote actors
//! heard through a tunnel), and the share of an actor that died handed to
//! the live ones at once.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use grasp_protocol::transport::ControlMessage;

use super::IpcSource;
use crate::rollout::SourceError;

impl IpcSource {
    /// The actors alive now, looked at most every
    /// `transport.cleanup_interval_ms`, or now when `force`d: this host's
    /// (iceoryx2's node list) and the remote ones, which that list cannot
    /// show (they reach this host through a tunnel): an actor never listed
    /// here whose last batch came within `tunnel.remote_actor_timeout_s`.
    pub(super) fn live_actors(&mut self, force: bool) -> &BTreeSet<u32> {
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
    pub(super) fn remote_actors(&self, recent: bool) -> Vec<u32> {
        let timeout = Duration::from_secs_f64(self.config.tunnel.remote_actor_timeout_s);
        self.heard
            .iter()
            .filter(|(a, (at, _))| !self.local_ever.contains(a) && (at.elapsed() < timeout) == recent)
            .map(|(a, _)| *a)
            .collect()
    }

    /// Asks for the batches still missing for `version`. Synchronous: the
    /// `missing_steps` in batches, spread over the actors alive now (round
    /// robin from `version`, so one actor is not always first; one message
    /// to every actor when their shares are equal), or the same
    /// share to every actor when some live actor has not delivered yet (it
    /// may not see a message addressed to another) or `broadcast` is set
    /// (one batch each while actors on other hosts may be uncounted: one
    /// joined since the last request, or went silent);
    /// with a lag > 0: every actor, without end.
    pub(super) fn request_collect(
        &mut self,
        version: u64,
        missing_steps: usize,
        broadcast: bool,
    ) -> Result<(), SourceError> {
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
            // One message to every actor, with what each owes: when some may
            // not be counted (remote actors this host has not heard from:
            // one batch each, the rest once those came, see `collect`; it
            // does not cover a request made before they joined,
            // docs/scale.md), or when every live actor owes the same (one
            // message, not a burst of N in every actor's queue).
            let every_share = if broadcast || live.is_empty() || newcomer || joined || !lapsed.is_empty() {
                Some(share_of_every_actor(batches, live.len(), joined || !lapsed.is_empty()))
            } else if batches.is_multiple_of(live.len() as u64) {
                Some(batches / live.len() as u64)
            } else {
                None
            };
            match every_share {
                Some(each) => {
                    self.port.send_collect(every, version, each).map_err(|e| send_error(self, e))?;
                    self.owed = live.iter().map(|&a| (a, each)).collect();
                }
                None => {
                    for (actor, share) in round_robin(&live, version, batches) {
                        self.port.send_collect(actor, version, share).map_err(|e| send_error(self, e))?;
                        self.owed.insert(actor, share);
                    }
                }
            }
        }
        self.collect_requested = Some(version);
        Ok(())
    }

    /// Gives the batches owed by actors that are no longer alive to the live
    /// ones at once, so a crashed actor costs its share of throughput, not
    /// a `training.collect_retry_s` wait per iteration.
    pub(super) fn reassign_dead_shares(&mut self, version: u64) -> Result<(), SourceError> {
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

/// What a request to every actor asks of each: `batches` over the `known`
/// live actors, or one batch when a tunnel may bring actors not counted
/// yet (the rest is asked for once those came).
fn share_of_every_actor(batches: u64, known: usize, uncounted: bool) -> u64 {
    if uncounted {
        1
    } else {
        batches.div_ceil(known.max(1) as u64)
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

#[cfg(test)]
mod tests {
    use super::{round_robin, share_of_every_actor};

    /// With actors behind a tunnel that the learner had not heard from, a
    /// request to every actor asked each for the whole iteration (33
    /// batches of 32 remote replay actors); now one each while any may be
    /// uncounted. (A request made before they joined still over-asks:
    /// docs/scale.md.)
    #[test]
    fn a_request_to_every_actor_asks_one_batch_while_actors_may_be_uncounted() {
        assert_eq!(share_of_every_actor(33, 1, true), 1);
        assert_eq!(share_of_every_actor(33, 1, false), 33, "every actor is known: one share of the whole");
        assert_eq!(share_of_every_actor(33, 8, false), 5);
        assert_eq!(share_of_every_actor(33, 0, false), 33, "no actor known yet and no tunnel");
    }

    #[test]
    fn round_robin_spreads_the_batches_from_the_versions_position() {
        assert_eq!(round_robin(&[4, 5, 6], 1, 4), vec![(5, 2), (6, 1), (4, 1)]);
        assert_eq!(round_robin(&[4, 5, 6], 0, 2), vec![(4, 1), (5, 1)]);
        assert!(round_robin(&[], 0, 2).is_empty());
    }
}
