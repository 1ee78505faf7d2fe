//! Evaluation results, as sums from the episodes to the run's summary.
//!
//! An evaluation is a set of episodes of the deterministic policy (the
//! Gaussian's mean). Its result is [`EvaluationTotals`]: counts and sums,
//! which add up exactly when several actors split an evaluation. The one
//! type travels from `actor eval` and the actors' answers
//! ([`crate::transport::EvalResult`]) to `DIR/evaluations.jsonl` and
//! `summary.json`; means (success rate, mean return and length) are
//! computed where they are shown: in the JSON it serialises to, and by its
//! methods.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::seeds::SeedSet;

/// Which episodes an evaluation runs: indices `first_episode..first_episode +
/// episodes` of a seed set. Several actors split one evaluation into
/// contiguous ranges and together run exactly the episodes one actor would.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationRequest {
    /// The seed set.
    pub seeds: SeedSet,
    /// Index of the first episode in the set.
    pub first_episode: u64,
    /// How many episodes.
    pub episodes: u64,
}

impl EvaluationRequest {
    /// Episodes `0..episodes` of `seeds`.
    pub fn first(seeds: SeedSet, episodes: u64) -> Self {
        Self { seeds, first_episode: 0, episodes }
    }

    /// The seed of the request's `i`-th episode (`i < episodes`).
    pub fn episode_seed(&self, i: u64) -> u64 {
        self.seeds.episode_seed(self.first_episode + i)
    }
}

/// Episodes by how they ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::EndCounts")]
#[repr(C)]
#[serde(deny_unknown_fields)]
pub struct EndCounts {
    /// The cuboid lay horizontal and stable on the end effector.
    pub success: u64,
    /// The cuboid fell.
    pub fell: u64,
    /// The time limit was reached.
    pub time_limit: u64,
    /// The physics produced a non-finite state.
    pub physics_blow_up: u64,
    /// The policy produced a non-finite action.
    pub invalid_action: u64,
}

impl EndCounts {
    /// All episodes counted.
    pub fn total(&self) -> u64 {
        self.success + self.fell + self.time_limit + self.physics_blow_up + self.invalid_action
    }

    fn add(&mut self, other: &Self) {
        self.success += other.success;
        self.fell += other.fell;
        self.time_limit += other.time_limit;
        self.physics_blow_up += other.physics_blow_up;
        self.invalid_action += other.invalid_action;
    }
}

/// How one episode ended, for [`EvaluationTotals::record`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeOutcome {
    /// Horizontal and stable on the end effector.
    Success,
    /// The cuboid fell.
    Fell,
    /// The time limit.
    TimeLimit,
    /// A non-finite physics state.
    PhysicsBlowUp,
    /// A non-finite action.
    InvalidAction,
}

/// The sums of an evaluation: episodes, how they ended, their returns and
/// lengths. Also the wire form inside [`crate::transport::EvalResult`].
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("grasp::EvaluationTotals")]
#[repr(C)]
#[serde(into = "EvaluationJson", try_from = "EvaluationJson")]
pub struct EvaluationTotals {
    /// Episodes run.
    pub episodes: u64,
    /// Sum of their undiscounted returns (reward units).
    pub return_sum: f64,
    /// Sum of their lengths (control steps).
    pub length_sum_steps: u64,
    /// How they ended (adds up to `episodes`).
    pub ends: EndCounts,
}

impl EvaluationTotals {
    /// Adds one finished episode.
    pub fn record(&mut self, outcome: EpisodeOutcome, episode_return: f64, length_steps: u64) {
        self.episodes += 1;
        self.return_sum += episode_return;
        self.length_sum_steps += length_steps;
        let e = &mut self.ends;
        match outcome {
            EpisodeOutcome::Success => e.success += 1,
            EpisodeOutcome::Fell => e.fell += 1,
            EpisodeOutcome::TimeLimit => e.time_limit += 1,
            EpisodeOutcome::PhysicsBlowUp => e.physics_blow_up += 1,
            EpisodeOutcome::InvalidAction => e.invalid_action += 1,
        }
    }

    /// Adds another part of the same evaluation (another actor's share).
    pub fn add(&mut self, other: &Self) {
        self.episodes += other.episodes;
        self.return_sum += other.return_sum;
        self.length_sum_steps += other.length_sum_steps;
        self.ends.add(&other.ends);
    }

    /// Episodes that succeeded.
    pub fn successes(&self) -> u64 {
        self.ends.success
    }

    /// successes / episodes (0 when no episode ran).
    pub fn success_rate(&self) -> f64 {
        self.ends.success as f64 / self.episodes.max(1) as f64
    }

    /// Mean undiscounted return per episode (0 when none ran).
    pub fn mean_return(&self) -> f64 {
        self.return_sum / self.episodes.max(1) as f64
    }

    /// Mean episode length in control steps (0 when none ran).
    pub fn mean_length(&self) -> f64 {
        self.length_sum_steps as f64 / self.episodes.max(1) as f64
    }

    /// Whether these episodes, the first of an evaluation of `episodes`,
    /// still allow a success rate of `target` at its end: true unless even
    /// with every remaining episode a success the rate would stay below it.
    /// The same comparison as `success_rate() >= target` on the whole.
    pub fn can_still_reach(&self, target: f64, episodes: u64) -> bool {
        let remaining = episodes.saturating_sub(self.episodes);
        (self.ends.success + remaining) as f64 / episodes.max(1) as f64 >= target
    }

    /// Whether the end counts add up to the episodes and the sums are finite.
    pub fn is_consistent(&self) -> bool {
        self.ends.total() == self.episodes && self.return_sum.is_finite()
    }
}

/// The JSON form: the sums, and the means beside them for people (ignored
/// when read back; the sums are the truth).
#[derive(Serialize, Deserialize)]
struct EvaluationJson {
    episodes: u64,
    successes: u64,
    success_rate: f64,
    mean_return: f64,
    mean_length: f64,
    return_sum: f64,
    length_sum_steps: u64,
    ends: EndCounts,
}

impl From<EvaluationTotals> for EvaluationJson {
    fn from(t: EvaluationTotals) -> Self {
        Self {
            episodes: t.episodes,
            successes: t.successes(),
            success_rate: t.success_rate(),
            mean_return: t.mean_return(),
            mean_length: t.mean_length(),
            return_sum: t.return_sum,
            length_sum_steps: t.length_sum_steps,
            ends: t.ends,
        }
    }
}

impl TryFrom<EvaluationJson> for EvaluationTotals {
    type Error = String;

    fn try_from(j: EvaluationJson) -> Result<Self, String> {
        let t =
            Self { episodes: j.episodes, return_sum: j.return_sum, length_sum_steps: j.length_sum_steps, ends: j.ends };
        if !t.is_consistent() || j.successes != t.successes() {
            return Err(format!(
                "the evaluation's counts disagree: {} episodes, {} successes, ends {:?}",
                j.episodes, j.successes, j.ends
            ));
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_add_up_to_the_whole_and_means_come_from_the_sums() {
        let mut a = EvaluationTotals::default();
        a.record(EpisodeOutcome::Success, 1000.0, 30);
        a.record(EpisodeOutcome::Fell, -40.0, 10);
        let mut b = EvaluationTotals::default();
        b.record(EpisodeOutcome::TimeLimit, -60.0, 60);
        let mut whole = a;
        whole.add(&b);
        assert_eq!((whole.episodes, whole.successes(), whole.length_sum_steps), (3, 1, 100));
        assert!((whole.success_rate() - 1.0 / 3.0).abs() < 1e-12);
        assert!((whole.mean_return() - 300.0).abs() < 1e-12);
        let json = serde_json::to_value(whole).unwrap();
        assert_eq!(json["successes"], 1);
        assert_eq!(json["ends"]["time_limit"], 1);
        let back: EvaluationTotals = serde_json::from_value(json).unwrap();
        assert_eq!(back, whole);
        let mut bad = serde_json::to_value(whole).unwrap();
        bad["successes"] = 2.into();
        assert!(serde_json::from_value::<EvaluationTotals>(bad).is_err());
    }

    #[test]
    fn the_target_is_out_of_reach_exactly_when_the_whole_evaluation_could_not_reach_it() {
        // 0.98 of 100 allows 2 failures: the third decides.
        let mut t = EvaluationTotals::default();
        for _ in 0..50 {
            t.record(EpisodeOutcome::Success, 1.0, 1);
        }
        t.record(EpisodeOutcome::Fell, 0.0, 1);
        t.record(EpisodeOutcome::TimeLimit, 0.0, 1);
        assert!(t.can_still_reach(0.98, 100));
        t.record(EpisodeOutcome::Fell, 0.0, 1);
        assert!(!t.can_still_reach(0.98, 100));
        // Brute force: for every way the first k of n episodes can end, "out
        // of reach" holds exactly when no ending of the rest reaches the target.
        for n in 1..=12u64 {
            for target in [0.0, 0.5, 0.7, 0.9, 0.95, 0.98, 1.0, 1.5] {
                for k in 0..=n {
                    for successes in 0..=k {
                        let mut part = EvaluationTotals::default();
                        for i in 0..k {
                            let outcome = if i < successes { EpisodeOutcome::Success } else { EpisodeOutcome::Fell };
                            part.record(outcome, 0.0, 1);
                        }
                        let best = (successes + n - k) as f64 / n as f64 >= target;
                        let any_whole_reaches = (0..=n - k).any(|more| {
                            let mut whole = part;
                            for i in 0..n - k {
                                let o = if i < more { EpisodeOutcome::Success } else { EpisodeOutcome::TimeLimit };
                                whole.record(o, 0.0, 1);
                            }
                            whole.success_rate() >= target
                        });
                        assert_eq!(part.can_still_reach(target, n), any_whole_reaches, "n {n} k {k} s {successes}");
                        assert_eq!(best, any_whole_reaches);
                    }
                }
            }
        }
    }
}
