//! Failed draws, replayed: a share of an actor's training episodes start
//! again from the seed of an earlier training episode that ended without
//! a success, so the rare draws the policy fails on come back while it can
//! still learn them (prioritised level replay, Jiang et al. 2021, with a
//! failure as the whole score).
//!
//! An episode is a function of its seed (`Environment::reset`), so a
//! replayed seed is the same scene, the same start and the same planner's
//! error; only the policy's sampled actions differ. Every seed stays a
//! training seed (`grasp_protocol::seeds`): nothing an evaluation draws is
//! ever replayed. Configured by `randomisation.training_failed_draw_share`,
//! `training_failed_draw_replays` and `training_failed_draw_memory`; with a
//! share of 0 nothing is kept and no random number is drawn, so a run is
//! what it was without the keys, bit for bit.

use std::collections::VecDeque;

use grasp_protocol::config::RandomisationConfig;
use rand::Rng;

/// Where a training episode's seed came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeStart {
    /// The episode's seed.
    pub seed: u64,
    /// How many times this seed ran before: 0 for a fresh draw.
    pub replays: u32,
}

/// Training episodes that replayed a failed draw, over an actor's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct ReplayedDraws {
    /// Episodes started from a waiting failed draw.
    pub episodes: u64,
    /// Of those, the episodes that ended in a success.
    pub successes: u64,
}

/// Failed training draws waiting to be replayed, and the counts of what was
/// replayed (one actor's; lost when the actor restarts).
#[derive(Debug, Clone)]
pub struct FailedDraws {
    /// The share of episodes that replay a waiting draw, in [0, 1].
    share: f64,
    /// The most times one draw is replayed.
    max_replays: u32,
    /// The most draws kept waiting; the oldest is dropped past it.
    memory: usize,
    /// Waiting draws, oldest first, with the replays they have had.
    waiting: VecDeque<EpisodeStart>,
    /// What was replayed so far.
    replayed: ReplayedDraws,
}

impl FailedDraws {
    /// The replay of `randomisation`'s training keys; none without the section.
    pub fn new(randomisation: Option<&RandomisationConfig>) -> Self {
        let (share, max_replays, memory) = randomisation.map_or((0.0, 0, 0), |r| {
            (r.training_failed_draw_share, r.training_failed_draw_replays, r.training_failed_draw_memory as usize)
        });
        Self { share, max_replays, memory, waiting: VecDeque::new(), replayed: ReplayedDraws::default() }
    }

    /// The next episode's start: with probability `share`, while a failed
    /// draw waits, the oldest one waiting; else `fresh()`, the next fresh
    /// seed. Draws from `rng` only when a draw waits.
    pub fn next_start(&mut self, rng: &mut impl Rng, fresh: impl FnOnce() -> u64) -> EpisodeStart {
        if !self.waiting.is_empty() && rng.random_bool(self.share) {
            let start = self.waiting.pop_front().expect("a draw waits");
            self.replayed.episodes += 1;
            return EpisodeStart { seed: start.seed, replays: start.replays + 1 };
        }
        EpisodeStart { seed: fresh(), replays: 0 }
    }

    /// Records how the episode from `start` ended: a failure waits to be
    /// replayed if it has replays left (the oldest waiting one is dropped
    /// when `memory` draws already wait); a success waits for nothing.
    pub fn record(&mut self, start: EpisodeStart, success: bool) {
        if start.replays > 0 && success {
            self.replayed.successes += 1;
        }
        // A share of 0 keeps nothing (and `next_start` then draws nothing);
        // `max_replays` 0 lets every draw go here too.
        if success || self.share == 0.0 || start.replays >= self.max_replays {
            return;
        }
        if self.waiting.len() == self.memory {
            self.waiting.pop_front();
        }
        self.waiting.push_back(start);
    }

    /// Draws waiting now.
    pub fn waiting(&self) -> usize {
        self.waiting.len()
    }

    /// What was replayed so far.
    pub fn replayed(&self) -> ReplayedDraws {
        self.replayed
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn replay(share: f64, max_replays: u32, memory: usize) -> FailedDraws {
        FailedDraws { share, max_replays, memory, waiting: VecDeque::new(), replayed: ReplayedDraws::default() }
    }

    /// Fresh seeds 100, 101, ... in order.
    fn fresh_from(next: &mut u64) -> impl FnOnce() -> u64 + '_ {
        move || {
            *next += 1;
            *next - 1
        }
    }

    #[test]
    fn a_failed_draw_is_replayed_until_it_succeeds_or_its_replays_run_out() {
        let mut failed = replay(1.0, 2, 8);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut next = 100;
        let first = failed.next_start(&mut rng, fresh_from(&mut next));
        assert_eq!(first, EpisodeStart { seed: 100, replays: 0 });
        failed.record(first, false);
        // Share 1: the failed draw comes back, twice, then is let go.
        let again = failed.next_start(&mut rng, fresh_from(&mut next));
        assert_eq!(again, EpisodeStart { seed: 100, replays: 1 });
        failed.record(again, false);
        let last = failed.next_start(&mut rng, fresh_from(&mut next));
        assert_eq!(last, EpisodeStart { seed: 100, replays: 2 });
        failed.record(last, false);
        assert_eq!(failed.waiting(), 0, "a draw replayed max_replays times waits no more");
        assert_eq!(failed.next_start(&mut rng, fresh_from(&mut next)), EpisodeStart { seed: 101, replays: 0 });
        assert_eq!(failed.replayed(), ReplayedDraws { episodes: 2, successes: 0 });
    }

    #[test]
    fn a_replayed_draw_that_succeeds_is_counted_and_let_go() {
        let mut failed = replay(1.0, 5, 8);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut next = 100;
        let first = failed.next_start(&mut rng, fresh_from(&mut next));
        failed.record(first, false);
        let again = failed.next_start(&mut rng, fresh_from(&mut next));
        failed.record(again, true);
        assert_eq!(failed.waiting(), 0);
        assert_eq!(failed.replayed(), ReplayedDraws { episodes: 1, successes: 1 });
        // A fresh success is no replay's.
        let fresh = failed.next_start(&mut rng, fresh_from(&mut next));
        assert_eq!(fresh.replays, 0);
        failed.record(fresh, true);
        assert_eq!(failed.replayed(), ReplayedDraws { episodes: 1, successes: 1 });
    }

    #[test]
    fn the_oldest_waiting_draw_goes_when_the_memory_is_full() {
        let mut failed = replay(1.0, 1, 2);
        for seed in [1, 2, 3] {
            failed.record(EpisodeStart { seed, replays: 0 }, false);
        }
        assert_eq!(failed.waiting(), 2);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let seeds: Vec<u64> = (0..2).map(|_| failed.next_start(&mut rng, || 0).seed).collect();
        assert_eq!(seeds, [2, 3], "the oldest waiting (1) was dropped; the rest come oldest first");
    }

    #[test]
    fn with_a_zero_share_nothing_waits_and_no_random_number_is_drawn() {
        let mut failed = replay(0.0, 2, 8);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let untouched = rng.clone();
        let mut next = 100;
        for _ in 0..10 {
            let start = failed.next_start(&mut rng, fresh_from(&mut next));
            assert_eq!(start.replays, 0);
            failed.record(start, false);
        }
        assert_eq!(failed.waiting(), 0);
        assert_eq!(rng, untouched, "the sampling stream is what it was without the keys");
        assert_eq!(next, 110);
    }

    #[test]
    fn a_share_replays_about_that_share_of_episodes_while_failures_wait() {
        let mut failed = replay(0.25, 1, 1000);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut next = 0;
        let n = 4000;
        for _ in 0..n {
            let start = failed.next_start(&mut rng, fresh_from(&mut next));
            // Every fresh draw fails, so a draw always waits.
            failed.record(start, start.replays > 0);
        }
        let ReplayedDraws { episodes: replayed, successes } = failed.replayed();
        assert_eq!(replayed, successes);
        // Binomial(4000, 0.25) after the first: mean 1000, std 27; 880..1120 is beyond 4 std.
        assert!((880..=1120).contains(&replayed), "{replayed} of {n} episodes replayed");
    }
}
