//! `[training]`: the distributed run around PPO: how samples are gathered
//! (the lag policy), when the actors evaluate the policy, when the run
//! stops, and how long processes wait for each other.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{in_range, int_in_range, Validate};

/// Settings of a distributed training run (`learner train --source ipc`, `actor run`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingConfig {
    /// The lag policy: samples made by weights more than this many versions
    /// older than the learner's current ones are dropped. 0 = synchronous
    /// (every sample from the current version; actors collect only what the
    /// learner asks for, then wait for the new weights); > 0 lets actors keep
    /// collecting during the update. At most `transport.reject_older_than_versions`.
    pub max_policy_lag: u64,
    /// The actors run an evaluation every this many iterations (0 = never
    /// during training; the final evaluation always runs).
    pub eval_every_iterations: u64,
    /// Episodes of each evaluation during training, split over the actors.
    pub eval_episodes: u64,
    /// The learner hands out an evaluation's episodes in parts of at most
    /// this many, one part per actor at a time, the next part to whichever
    /// actor answers first: the actors finish together, and an evaluation
    /// can end between parts.
    pub eval_part_episodes: u64,
    /// An evaluation during training ends as soon as its episodes so far
    /// have failed so often that it cannot reach `target_success_rate` even
    /// if every remaining episode succeeded: whether the run stops is decided
    /// exactly as with every episode run, and `evaluations.jsonl` then
    /// records the episodes that ran. The final evaluation always runs whole.
    pub eval_stop_once_target_unreachable: bool,
    /// Episodes of the final evaluation written to `summary.json` (the issue asks for at least 200).
    pub final_eval_episodes: u64,
    /// Seed of the evaluation episodes: episode i of every evaluation starts
    /// from `grasp_actor::eval::episode_seed(eval_seed, i)`, so evaluations
    /// of different versions see the same start states.
    pub eval_seed: u64,
    /// Training stops once an evaluation's success rate reaches this (> 1 =
    /// never), judged by `target_confidence_z`.
    pub target_success_rate: f64,
    /// How surely a stopping evaluation must clear `target_success_rate`:
    /// the lower end of Wilson's score interval for its success rate at this
    /// many standard errors must reach the target (1.96: 95 % two-sided). 0
    /// is the point estimate itself (successes / episodes). An evaluation of
    /// 200 episodes that reads 0.95 holds a policy whose rate may well be
    /// 0.92: with z > 0 a lucky evaluation stops the run less often.
    pub target_confidence_z: f64,
    /// The report's scene must be picked too before a run stops: once a
    /// stopping evaluation meets the rule above, the same weights run
    /// `stop_fixed_scene_episodes` episodes of the report's scene
    /// ([`Config::at_fixed_scene`](super::Config::at_fixed_scene)) at each
    /// of these cuboid–collar friction coefficients (dimensionless, the
    /// sweep's μ), and the run stops only if every one picks at least
    /// `stop_fixed_scene_success_rate`. Empty: no such check (the stop is
    /// the rule above alone).
    pub stop_fixed_scene_frictions: Vec<f64>,
    /// Episodes of the report's scene at each of `stop_fixed_scene_frictions`
    /// (the same seeds at every μ, a set no other evaluation uses).
    pub stop_fixed_scene_episodes: u64,
    /// The success rate each point of the check must reach (the point
    /// estimate: 1 = every episode).
    pub stop_fixed_scene_success_rate: f64,
    /// Seed of the actors' sampling noise and training episodes; actor `i`
    /// draws from its own stream of it (`actor run --seed` overrides it).
    pub actor_seed: u64,
    /// The learner re-sends its collect request (to the actors connected
    /// then) when no usable batch arrived for this long (s): covers an actor
    /// that died holding part of the iteration's quota.
    pub collect_retry_s: f64,
    /// An actor exits when no learner has been connected for this long (s).
    pub learner_gone_timeout_s: f64,
    /// An actor that finds the run's end mark (the learner's stop, left for
    /// late joiners) and no learner waits this long for one before it exits
    /// as `run_ended` (s): a learner resuming the run clears the mark when
    /// it connects, which may be a little after the actor started. At most
    /// `learner_gone_timeout_s`.
    pub run_ended_grace_s: f64,
    /// At the end of a run the learner waits this long for an actor's
    /// animation of one final-evaluation episode (`plots/final.gif`); without
    /// one the run still ends normally, with a warning (s).
    pub render_timeout_s: f64,
}

impl Validate for TrainingConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        int_in_range(p, "max_policy_lag", self.max_policy_lag, 0, 1_000)?;
        int_in_range(p, "eval_every_iterations", self.eval_every_iterations, 0, 1_000_000)?;
        int_in_range(p, "eval_episodes", self.eval_episodes, 1, 1_000_000)?;
        int_in_range(p, "eval_part_episodes", self.eval_part_episodes, 1, 1_000_000)?;
        int_in_range(p, "final_eval_episodes", self.final_eval_episodes, 1, 1_000_000)?;
        in_range(p, "target_success_rate", self.target_success_rate, 0.0, 2.0)?;
        in_range(p, "target_confidence_z", self.target_confidence_z, 0.0, 5.0)?;
        for &friction in &self.stop_fixed_scene_frictions {
            in_range(p, "stop_fixed_scene_frictions", friction, 0.0, 2.0)?;
        }
        if !self.stop_fixed_scene_frictions.is_empty() {
            int_in_range(p, "stop_fixed_scene_episodes", self.stop_fixed_scene_episodes, 1, 1_000_000)?;
            in_range(p, "stop_fixed_scene_success_rate", self.stop_fixed_scene_success_rate, 0.0, 1.0)?;
        }
        in_range(p, "collect_retry_s", self.collect_retry_s, 0.1, 3600.0)?;
        in_range(p, "learner_gone_timeout_s", self.learner_gone_timeout_s, 0.1, 86_400.0)?;
        in_range(p, "run_ended_grace_s", self.run_ended_grace_s, 0.0, self.learner_gone_timeout_s)?;
        in_range(p, "render_timeout_s", self.render_timeout_s, 0.1, 3600.0)?;
        Ok(())
    }
}
