//! The run's records: what `summary.json` and `evaluations.jsonl` hold,
//! the final evaluation the plots mark, and the transport's counters.
//!
//! A leaf: it imports nothing of this crate, so the modules that write the
//! records ([`crate::distributed`], [`crate::ipc`]) and those that read them
//! ([`crate::plots`], [`crate::tensorboard`], [`crate::verify`]) all depend
//! on it and never on each other.

use std::path::Path;

use grasp_protocol::config::{Config, Overrides};
use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals};

/// Why the run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// An evaluation reached `training.target_success_rate`.
    TargetReached,
    /// `ppo.total_iterations` were done.
    MaxIterations,
    /// SIGINT or SIGTERM.
    Interrupted,
}

/// Which episodes a run's decisions and results came from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunSeeds {
    /// The actors train on `SeedSet::training(training_base_seed, actor id)`
    /// (the learner's `training.actor_seed`; `deploy/run_local.sh --seed`
    /// gives the actors the same).
    pub training_base_seed: u64,
    /// Every evaluation during training (the stopping rule's).
    pub evaluations: EvaluationRequest,
    /// The final evaluation: disjoint from both of the above.
    pub final_eval: EvaluationRequest,
}

impl RunSeeds {
    /// The seeds `config` gives a run.
    pub fn of(config: &Config) -> Self {
        let t = &config.training;
        Self {
            training_base_seed: t.actor_seed,
            evaluations: EvaluationRequest::stopping(t),
            final_eval: EvaluationRequest::final_evaluation(t),
        }
    }
}

/// `DIR/summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// The config file the run used.
    pub config: String,
    /// The command-line overrides applied to it.
    pub overrides: Overrides,
    /// Distinct actors that delivered batches.
    pub actors: usize,
    /// Iterations done (including those before a resume).
    pub iterations: u64,
    /// Environment steps trained on.
    pub env_steps: u64,
    /// Wall-clock time of this process's run, final evaluation included (s).
    pub wall_s: f64,
    /// Wall-clock time until an evaluation first reached the target (s); null if never.
    pub time_to_target_s: Option<f64>,
    /// Why the run stopped.
    pub stop_reason: StopReason,
    /// Which seeds trained, stopped and judged the run.
    pub seeds: RunSeeds,
    /// The final weights' evaluation with the deterministic policy on the
    /// held-out seeds of `seeds.final_eval`; null when interrupted.
    pub final_eval: Option<EvaluationTotals>,
    /// The last whole evaluation during training (`seeds.evaluations`):
    /// the one that stopped the run when the target was reached. Reported
    /// beside `final_eval`: a stopping evaluation is chosen by its own
    /// luck, the final one is not. Null if none ran whole.
    #[serde(default)]
    pub stopping_eval: Option<EvaluationTotals>,
    /// The last check of the report's scene before a stop
    /// (`training.stop_fixed_scene_frictions`; `DIR/stop_checks.jsonl` has
    /// them all): the one that let the run stop when the target was
    /// reached. Absent when none ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_check: Option<crate::stop_check::StopCheckRecord>,
    /// What the transport counted: batches used and dropped, retries, shares
    /// of dead actors handed on (this process's run only, not before a resume).
    pub transport: IpcStats,
    /// The learner process's peak resident memory (kB, `VmHWM` of
    /// /proc/self/status) when the run ended; absent where unknown and in
    /// summaries written before it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learner_peak_rss_kb: Option<u64>,
}

/// This process's peak resident memory (kB), from /proc/self/status; `None` off Linux.
pub fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// One evaluation during training (`DIR/evaluations.jsonl`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvaluationRecord {
    /// The iteration after which it ran.
    pub iteration: u64,
    /// Environment steps trained on by then.
    pub env_steps: u64,
    /// Wall-clock time since the run started (s).
    pub wall_s: f64,
    /// The weights version evaluated.
    pub policy_version: u64,
    /// Which episodes.
    pub request: EvaluationRequest,
    /// What they gave.
    pub result: EvaluationTotals,
}

/// Counters of the IPC source (in `summary.json` as `transport`).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct IpcStats {
    /// Batches used for training.
    pub batches_used: u64,
    /// Of those, batches an `actor replay` sent (taken from a recording,
    /// no physics: a load test). Absent in summaries written before replays existed: read as 0.
    #[serde(default)]
    pub batches_replayed: u64,
    /// Batches dropped for being older than `training.max_policy_lag` versions.
    pub batches_stale: u64,
    /// Batches the learner's port refused on arrival (any cause:
    /// fingerprint, size, values, age; `grasp_protocol::transport` counts them by cause).
    #[serde(default)]
    pub batches_rejected: u64,
    /// Batches missing from an actor port's sequence numbers: lost on the
    /// way (a publish that timed out on a full queue).
    #[serde(default)]
    pub batches_lost: u64,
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

/// The final evaluation of a run (the held-out episodes of `summary.json`),
/// drawn as a marked point at the run's last iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalEvaluation {
    /// The run's last iteration.
    pub iteration: u64,
    /// Environment steps trained on by then.
    pub env_steps: u64,
    /// What the episodes gave.
    pub result: EvaluationTotals,
}

impl Summary {
    /// What a person wants to read when the run ends, a line each: how it
    /// stopped, the last evaluation during training and the final one on
    /// the held-out episodes (each with
    /// Wilson's 95 % lower bound), and where the plots, the final pick's
    /// animation, the TensorBoard files and this summary are. `target` is
    /// `training.target_success_rate`; `dir` the run directory, `run` its id;
    /// `animation` whether `plots/final.gif` was written.
    pub fn closing_lines(&self, run: &str, dir: &RunDirPaths<'_>, target: f64, animation: bool) -> Vec<String> {
        let mut lines = Vec::new();
        let steps = thousands(self.env_steps);
        lines.push(match (self.stop_reason, self.time_to_target_s) {
            (StopReason::TargetReached, Some(t)) => format!(
                "run {run}: target {target} reached at iteration {} ({t:.1} s, {steps} env steps)",
                self.iterations
            ),
            (StopReason::Interrupted, _) => {
                format!(
                    "run {run}: interrupted after iteration {}, {steps} env steps; no final evaluation",
                    self.iterations
                )
            }
            _ => format!(
                "run {run}: {} iterations ({steps} env steps, {:.1} s) without reaching the target {target}",
                self.iterations, self.wall_s
            ),
        });
        if let Some(e) = &self.stopping_eval {
            lines.push(format!(
                "stopping evaluation: {} of {} episodes succeeded ({:.3}; 95 % lower bound {:.3})",
                e.successes(),
                e.episodes,
                e.success_rate(),
                e.success_rate_lower_bound(1.96)
            ));
        }
        if let Some(c) = &self.stop_check {
            let verdict = if c.passed { "passed" } else { "failed" };
            lines.push(format!(
                "check of the report's scene after iteration {}: {verdict}, {}",
                c.iteration,
                c.phrase()
            ));
        }
        if let Some(e) = &self.final_eval {
            lines.push(format!(
                "final evaluation: {} of {} held-out episodes succeeded ({:.3}; 95 % lower bound {:.3})",
                e.successes(),
                e.episodes,
                e.success_rate(),
                e.success_rate_lower_bound(1.96)
            ));
        }
        let gif =
            if animation { " (final.gif: the final policy's pick)" } else { " (no final.gif: see logs/learner.log)" };
        lines.push(format!("plots:       {}/{gif}", dir.plots.display()));
        lines.push(format!("tensorboard: tensorboard --logdir {}", dir.tensorboard.display()));
        lines.push(format!("summary:     {}", dir.summary.display()));
        lines
    }
}

/// Where a run's results are, for [`Summary::closing_lines`].
#[derive(Debug, Clone, Copy)]
pub struct RunDirPaths<'a> {
    /// `plots/`.
    pub plots: &'a Path,
    /// `tensorboard/`.
    pub tensorboard: &'a Path,
    /// `summary.json`.
    pub summary: &'a Path,
}

/// `n` with a comma between thousands: 66,560.
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousands_are_separated() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(66_560), "66,560");
        assert_eq!(thousands(1_720_320), "1,720,320");
    }
}
