//! The stop's check of the report's scene: once a stopping evaluation of
//! drawn scenes meets the rule, the same weights must also pick the
//! report's scene at every collar friction of
//! `training.stop_fixed_scene_frictions` before the run stops.
//!
//! Each point runs episodes `0..training.stop_fixed_scene_episodes` of
//! `SeedSet::fixed_scene_stopping(eval_seed)` (the same seeds at every μ, a
//! set no drawn evaluation, training episode or study uses) and passes when
//! its success rate reaches `training.stop_fixed_scene_success_rate`. The
//! points run in order and the check ends at the first that cannot pass
//! (that point itself ends as soon as it cannot), so a check that fails
//! costs a fraction of one that passes. Every check is a line of
//! `DIR/stop_checks.jsonl` ([`StopCheckRecord`]).

use grasp_protocol::config::TrainingConfig;
use grasp_protocol::evaluation::{EvaluationRequest, EvaluationScene, EvaluationTotals, StoppingRule};

use crate::rollout::{EvaluationStop, RolloutSource, SourceError};

/// One point of a check: the report's scene at one collar friction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopCheckPoint {
    /// Which episodes (the seed set and the scene with its μ).
    pub request: EvaluationRequest,
    /// What they gave (fewer episodes than asked when the point failed early).
    pub result: EvaluationTotals,
    /// Whether the point reached the bar.
    pub passed: bool,
}

/// One check (a line of `DIR/stop_checks.jsonl`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopCheckRecord {
    /// The iteration after which it ran (its drawn stopping evaluation's).
    pub iteration: u64,
    /// Environment steps trained on by then.
    pub env_steps: u64,
    /// Wall-clock time since the run started, when it ended (s).
    pub wall_s: f64,
    /// The weights version checked.
    pub policy_version: u64,
    /// The success rate every point had to reach (`training.stop_fixed_scene_success_rate`).
    pub success_rate_bar: f64,
    /// The points that ran, in order; after a failed one none runs.
    pub points: Vec<StopCheckPoint>,
    /// Whether every point of `training.stop_fixed_scene_frictions` ran and passed: the run stops.
    pub passed: bool,
}

impl StopCheckRecord {
    /// One phrase for the progress line: `report's scene 4000 of 4000`
    /// when it passed, else where it missed, e.g. `report's scene missed
    /// at μ 0.9 (34 of 35)`.
    pub fn phrase(&self) -> String {
        let successes: u64 = self.points.iter().map(|p| p.result.successes()).sum();
        let episodes: u64 = self.points.iter().map(|p| p.result.episodes).sum();
        match self.points.iter().find(|p| !p.passed) {
            None => format!("report's scene {successes} of {episodes}"),
            Some(p) => {
                let mu = match p.request.scene {
                    EvaluationScene::FixedScene { end_effector_friction } => end_effector_friction,
                    EvaluationScene::Drawn => f64::NAN,
                };
                format!("report's scene missed at μ {mu} ({} of {})", p.result.successes(), p.result.episodes)
            }
        }
    }
}

/// The check of a run of `training`.
#[derive(Debug, Clone, PartialEq)]
pub struct StopCheck {
    requests: Vec<EvaluationRequest>,
    rule: StoppingRule,
}

impl StopCheck {
    /// The check `training` asks for; `None` when
    /// `training.stop_fixed_scene_frictions` is empty (the stop is the drawn rule alone).
    pub fn of(training: &TrainingConfig) -> Option<Self> {
        (!training.stop_fixed_scene_frictions.is_empty()).then(|| Self {
            requests: training
                .stop_fixed_scene_frictions
                .iter()
                .map(|&mu| EvaluationRequest::fixed_scene_stopping(training, mu))
                .collect(),
            // The bar is on the point estimate: 1.0 is every episode.
            rule: StoppingRule { target_success_rate: training.stop_fixed_scene_success_rate, confidence_z: 0.0 },
        })
    }

    /// The requests, one per friction, in order.
    pub fn requests(&self) -> &[EvaluationRequest] {
        &self.requests
    }

    /// Runs the check on `source`'s published weights: the points in order
    /// until one fails. Returns the points that ran and whether all passed.
    pub fn run(&self, source: &mut dyn RolloutSource) -> Result<(Vec<StopCheckPoint>, bool), SourceError> {
        let mut points = Vec::with_capacity(self.requests.len());
        for request in &self.requests {
            let result =
                source.evaluate(request, EvaluationStop::OnceUnreachable { rule: self.rule })?.ok_or_else(|| {
                    SourceError {
                        source_name: source.name().to_owned(),
                        message: "the source cannot evaluate the report's scene".into(),
                    }
                })?;
            let passed = result.episodes == request.episodes && self.rule.is_met(&result);
            points.push(StopCheckPoint { request: *request, result, passed });
            if !passed {
                return Ok((points, false));
            }
        }
        Ok((points, true))
    }
}

#[cfg(test)]
mod tests {
    use grasp_protocol::config::Config;
    use grasp_protocol::evaluation::EpisodeOutcome;
    use grasp_protocol::policy::PolicySnapshot;
    use grasp_protocol::seeds::SeedSet;

    use super::*;
    use crate::rollout::RolloutBatch;

    /// A source whose episodes succeed except the `fails`-th (counted over
    /// every request, from 0), recording what it was asked.
    struct Scripted {
        fails: Option<u64>,
        episodes_run: u64,
        asked: Vec<(EvaluationRequest, EvaluationStop)>,
    }

    impl RolloutSource for Scripted {
        fn name(&self) -> &str {
            "scripted"
        }
        fn publish_policy(&mut self, _: &PolicySnapshot) -> Result<(), SourceError> {
            Ok(())
        }
        fn collect(&mut self, _: usize) -> Result<RolloutBatch, SourceError> {
            unreachable!("a check collects nothing")
        }
        fn evaluate(
            &mut self,
            request: &EvaluationRequest,
            stop: EvaluationStop,
        ) -> Result<Option<EvaluationTotals>, SourceError> {
            self.asked.push((*request, stop));
            let mut totals = EvaluationTotals::default();
            for _ in 0..request.episodes {
                let outcome = if Some(self.episodes_run) == self.fails {
                    EpisodeOutcome::TimeLimit
                } else {
                    EpisodeOutcome::Success
                };
                self.episodes_run += 1;
                totals.record(outcome, 0.0, 1);
                if stop.decided(&totals, request.episodes) {
                    break;
                }
            }
            Ok(Some(totals))
        }
    }

    fn robust_training() -> TrainingConfig {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml");
        let mut training = Config::load(&path).expect("robust.toml loads").training;
        training.stop_fixed_scene_frictions = vec![0.2, 0.9, 1.0];
        training.stop_fixed_scene_episodes = 4;
        training.stop_fixed_scene_success_rate = 1.0;
        training
    }

    #[test]
    fn every_point_runs_the_report_scene_at_its_friction_on_the_checks_own_seeds() {
        let training = robust_training();
        let check = StopCheck::of(&training).expect("frictions are set");
        let mut source = Scripted { fails: None, episodes_run: 0, asked: Vec::new() };
        let (points, passed) = check.run(&mut source).unwrap();
        assert!(passed);
        assert_eq!(points.len(), 3);
        for ((p, mu), (asked, stop)) in points.iter().zip([0.2, 0.9, 1.0]).zip(&source.asked) {
            assert_eq!(p.request, *asked);
            assert_eq!(p.request.scene, EvaluationScene::FixedScene { end_effector_friction: mu });
            assert_eq!(p.request.seeds, SeedSet::fixed_scene_stopping(training.eval_seed));
            assert_eq!((p.request.first_episode, p.request.episodes), (0, 4), "the same seeds at every μ");
            assert!(p.passed && p.result.episodes == 4, "{p:?}");
            let rule = StoppingRule { target_success_rate: 1.0, confidence_z: 0.0 };
            assert_eq!(*stop, EvaluationStop::OnceUnreachable { rule }, "a point ends at its first miss");
        }
    }

    #[test]
    fn a_miss_fails_its_point_and_no_later_point_runs() {
        let check = StopCheck::of(&robust_training()).expect("frictions are set");
        // Episode 5 is the second point's (μ 0.9) second.
        let mut source = Scripted { fails: Some(5), episodes_run: 0, asked: Vec::new() };
        let (points, passed) = check.run(&mut source).unwrap();
        assert!(!passed);
        assert_eq!(points.len(), 2, "μ 1.0 never ran: {points:?}");
        assert!(points[0].passed);
        assert!(!points[1].passed);
        assert_eq!(points[1].result.episodes, 2, "the point ended at its miss");
        assert_eq!(source.asked.len(), 2);
    }

    #[test]
    fn the_progress_phrase_says_where_a_check_missed_or_what_it_picked() {
        let check = StopCheck::of(&robust_training()).expect("frictions are set");
        let record = |fails| {
            let mut source = Scripted { fails, episodes_run: 0, asked: Vec::new() };
            let (points, passed) = check.run(&mut source).unwrap();
            StopCheckRecord {
                iteration: 10,
                env_steps: 0,
                wall_s: 0.0,
                policy_version: 10,
                success_rate_bar: 1.0,
                points,
                passed,
            }
        };
        assert_eq!(record(None).phrase(), "report's scene 12 of 12");
        assert_eq!(record(Some(5)).phrase(), "report's scene missed at μ 0.9 (1 of 2)");
    }

    #[test]
    fn a_bar_below_one_lets_a_miss_pass_and_no_frictions_means_no_check() {
        let mut training = robust_training();
        training.stop_fixed_scene_success_rate = 0.75;
        let check = StopCheck::of(&training).expect("frictions are set");
        let mut source = Scripted { fails: Some(1), episodes_run: 0, asked: Vec::new() };
        let (points, passed) = check.run(&mut source).unwrap();
        assert!(passed, "3 of 4 reach 0.75: {points:?}");
        assert_eq!(points.len(), 3);
        training.stop_fixed_scene_frictions.clear();
        assert!(StopCheck::of(&training).is_none());
    }
}
