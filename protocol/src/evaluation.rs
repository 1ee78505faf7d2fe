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

use crate::config::TrainingConfig;
use crate::seeds::SeedSet;

/// Where an evaluation's episodes stand.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum EvaluationScene {
    /// Drawn as the actor's config draws evaluations (its `[randomisation]`
    /// judged ranges, or its one scene without them).
    #[default]
    Drawn,
    /// The report's scene ([`Config::at_fixed_scene`](crate::config::Config::at_fixed_scene))
    /// with the cuboid–collar friction coefficient at this μ
    /// (dimensionless; the desk pair as the config has it), as
    /// `actor sweep --fixed-scene` sets it.
    FixedScene {
        /// The cuboid–end-effector friction coefficient.
        end_effector_friction: f64,
    },
}

impl EvaluationScene {
    /// Whether the episodes are drawn (what every request was before fixed scenes existed).
    pub fn is_drawn(&self) -> bool {
        matches!(self, Self::Drawn)
    }
}

/// Which episodes an evaluation runs: indices `first_episode..first_episode +
/// episodes` of a seed set, in `scene`. Several actors split one evaluation
/// into contiguous ranges and together run exactly the episodes one actor would.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationRequest {
    /// The seed set.
    pub seeds: SeedSet,
    /// Index of the first episode in the set.
    pub first_episode: u64,
    /// How many episodes.
    pub episodes: u64,
    /// Where they stand (absent in records: drawn).
    #[serde(default, skip_serializing_if = "EvaluationScene::is_drawn")]
    pub scene: EvaluationScene,
}

impl EvaluationRequest {
    /// Episodes `0..episodes` of `seeds`.
    pub fn first(seeds: SeedSet, episodes: u64) -> Self {
        Self { seeds, first_episode: 0, episodes, scene: EvaluationScene::Drawn }
    }

    /// Every evaluation during a run of `training` (the stopping rule's):
    /// episodes `0..training.eval_episodes` of `SeedSet::evaluation(eval_seed)`,
    /// the same starts every time, so versions are compared on them.
    pub fn stopping(training: &TrainingConfig) -> Self {
        Self::first(SeedSet::evaluation(training.eval_seed), training.eval_episodes)
    }

    /// The final evaluation of a run of `training`: episodes
    /// `0..training.final_eval_episodes` of `SeedSet::final_evaluation(eval_seed)`,
    /// whose seeds no training episode and no stopping evaluation uses. The
    /// one definition the learner's final evaluation and the ceiling search
    /// (`actor ceiling`) both use.
    pub fn final_evaluation(training: &TrainingConfig) -> Self {
        Self::first(SeedSet::final_evaluation(training.eval_seed), training.final_eval_episodes)
    }

    /// The stop's check of the report's scene at collar friction
    /// `end_effector_friction` in a run of `training`: episodes
    /// `0..training.stop_fixed_scene_episodes` of
    /// `SeedSet::fixed_scene_stopping(eval_seed)`, the same seeds at every μ
    /// (as a sweep has them).
    pub fn fixed_scene_stopping(training: &TrainingConfig, end_effector_friction: f64) -> Self {
        Self {
            scene: EvaluationScene::FixedScene { end_effector_friction },
            ..Self::first(SeedSet::fixed_scene_stopping(training.eval_seed), training.stop_fixed_scene_episodes)
        }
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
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

    /// Wilson's score interval's lower end for the success rate at `z`
    /// standard errors (1.96: 95 % two-sided): the rate the episodes show
    /// with the luck of a small sample taken out. 0 when no episode ran.
    pub fn success_rate_lower_bound(&self, z: f64) -> f64 {
        wilson_lower_bound(self.ends.success, self.episodes, z)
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
        self.can_still_clear(&StoppingRule { target_success_rate: target, confidence_z: 0.0 }, episodes)
    }

    /// Whether these episodes, the first of an evaluation of `episodes`,
    /// still allow the whole to meet `rule`: true unless even with every
    /// remaining episode a success it would not. The same test
    /// [`StoppingRule::is_met`] makes on the whole.
    pub fn can_still_clear(&self, rule: &StoppingRule, episodes: u64) -> bool {
        let remaining = episodes.saturating_sub(self.episodes);
        rule.is_met_by(self.ends.success + remaining, episodes)
    }

    /// Whether the end counts add up to the episodes and the sums are finite.
    pub fn is_consistent(&self) -> bool {
        self.ends.total() == self.episodes && self.return_sum.is_finite()
    }
}

/// When an evaluation stops a run: its success rate clears
/// `training.target_success_rate` with `training.target_confidence_z`
/// standard errors to spare (Wilson's lower bound; z = 0: the rate itself).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StoppingRule {
    /// The rate to clear.
    pub target_success_rate: f64,
    /// Standard errors of Wilson's score interval (0: the point estimate).
    pub confidence_z: f64,
}

impl StoppingRule {
    /// The rule of a run of `training`.
    pub fn of(training: &TrainingConfig) -> Self {
        Self { target_success_rate: training.target_success_rate, confidence_z: training.target_confidence_z }
    }

    /// Whether an evaluation with these totals stops the run.
    pub fn is_met(&self, totals: &EvaluationTotals) -> bool {
        self.is_met_by(totals.successes(), totals.episodes)
    }

    /// Whether `successes` of `episodes` stop the run. With z = 0 exactly
    /// `successes / episodes >= target` (Wilson's bound is the rate then).
    pub fn is_met_by(&self, successes: u64, episodes: u64) -> bool {
        episodes > 0 && wilson_lower_bound(successes, episodes, self.confidence_z) >= self.target_success_rate
    }
}

/// Wilson's score interval's lower end for `successes` of `n` trials at `z`
/// standard errors: (p + z²/2n − z·√(p(1 − p)/n + z²/4n²)) / (1 + z²/n),
/// p = successes/n; 0 when `n` is 0.
pub fn wilson_lower_bound(successes: u64, n: u64, z: f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let (k, n) = (successes.min(n) as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = p + z2 / (2.0 * n);
    let spread = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - spread) / (1.0 + z2 / n)).max(0.0)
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

    /// Drawn requests are written as before fixed scenes existed (records
    /// of older runs read back the same), a fixed one carries its μ.
    #[test]
    fn a_drawn_request_is_written_without_a_scene_and_a_fixed_one_with_its_friction() {
        let training = crate::config::Config::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml"),
        )
        .expect("robust.toml loads")
        .training;
        let drawn = EvaluationRequest::stopping(&training);
        let json = serde_json::to_value(drawn).unwrap();
        assert!(json.get("scene").is_none(), "{json}");
        assert_eq!(serde_json::from_value::<EvaluationRequest>(json).unwrap(), drawn);
        let fixed = EvaluationRequest::fixed_scene_stopping(&training, 0.9);
        assert_eq!(fixed.scene, EvaluationScene::FixedScene { end_effector_friction: 0.9 });
        assert_eq!(fixed.episodes, training.stop_fixed_scene_episodes);
        assert_ne!(fixed.seeds, drawn.seeds, "the check's seeds are not the stopping evaluations'");
        let json = serde_json::to_value(fixed).unwrap();
        assert_eq!(json["scene"]["fixed_scene"]["end_effector_friction"], 0.9, "{json}");
        assert_eq!(serde_json::from_value::<EvaluationRequest>(json).unwrap(), fixed);
    }

    /// Wilson's lower bound against values worked out by hand from the
    /// formula (z = 1.96): 190 of 200 → 0.91042, 200 of 200 → 0.98115,
    /// 485 of 500 → 0.95110; none of 10 → 0; no trials → 0.
    #[test]
    fn wilsons_lower_bound_matches_hand_computed_values() {
        for (k, n, want) in [(190, 200, 0.910_421), (200, 200, 0.981_154), (485, 500, 0.951_096), (0, 10, 0.0)] {
            let got = wilson_lower_bound(k, n, 1.96);
            assert!((got - want).abs() < 1e-6, "{k} of {n}: {got} against {want}");
        }
        assert_eq!(wilson_lower_bound(0, 0, 1.96), 0.0);
        assert!(wilson_lower_bound(199, 200, 1.96) < 199.0 / 200.0, "below the point estimate");
    }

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
                        // With a confidence margin the same holds against the
                        // rule's own test on the whole.
                        for z in [0.0, 1.0, 1.96] {
                            let rule = StoppingRule { target_success_rate: target, confidence_z: z };
                            let any_whole_clears = (0..=n - k).any(|more| {
                                let mut whole = part;
                                for i in 0..n - k {
                                    let o = if i < more { EpisodeOutcome::Success } else { EpisodeOutcome::TimeLimit };
                                    whole.record(o, 0.0, 1);
                                }
                                rule.is_met(&whole)
                            });
                            assert_eq!(
                                part.can_still_clear(&rule, n),
                                any_whole_clears,
                                "z {z} n {n} k {k} s {successes}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// z = 0 is the point estimate, bit for bit (the presets that keep the
    /// old rule stop where they stopped); z = 1.96 asks more of a small
    /// evaluation: 0.95 of 200 reads 0.95 but clears only 0.91.
    #[test]
    fn the_stopping_rule_is_the_point_estimate_at_z_0_and_wilsons_bound_above() {
        for n in [1u64, 7, 100, 200, 500] {
            for k in 0..=n {
                let mut t = EvaluationTotals::default();
                for i in 0..n {
                    t.record(if i < k { EpisodeOutcome::Success } else { EpisodeOutcome::Fell }, 0.0, 1);
                }
                assert_eq!(t.success_rate_lower_bound(0.0), t.success_rate(), "n {n} k {k}");
                for target in [0.5, 0.7, 0.95, 0.98] {
                    let point = StoppingRule { target_success_rate: target, confidence_z: 0.0 };
                    assert_eq!(point.is_met(&t), t.success_rate() >= target, "n {n} k {k} target {target}");
                }
            }
        }
        let rule = StoppingRule { target_success_rate: 0.93, confidence_z: 1.96 };
        assert!(!rule.is_met_by(190, 200), "0.95 of 200: lower bound 0.910");
        assert!(rule.is_met_by(194, 200), "0.97 of 200: lower bound 0.936");
        assert!(!StoppingRule { target_success_rate: 0.0, confidence_z: 1.96 }.is_met_by(0, 0), "no episodes, no stop");
    }
}
