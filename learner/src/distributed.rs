//! A distributed training run: the learner's side of `deploy/run_local.sh`.
//!
//! [`train_distributed`] trains on the actors' batches ([`crate::ipc`]),
//! asks the actors for an evaluation of the deterministic policy every
//! `training.eval_every_iterations` (recorded in `DIR/evaluations.jsonl`),
//! stops at `ppo.total_iterations` or when an evaluation's success rate
//! reaches `training.target_success_rate`, runs the final evaluation
//! (`training.final_eval_episodes`, seeds from `training.eval_seed`), tells
//! the actors to stop, and writes `DIR/summary.json` ([`Summary`]).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use grasp_protocol::config::Config;
use grasp_protocol::transport::{ConnectError, RunId};

use crate::ipc::{IpcSource, IpcStats};
use crate::metrics::IterationMetrics;
use crate::rollout::{Evaluation, RolloutSource};
use crate::run::{train_with, TrainError};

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

/// `summary.json`'s final evaluation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FinalEval {
    /// Episodes (`training.final_eval_episodes`).
    pub episodes: u64,
    /// Their success rate.
    pub success_rate: f64,
    /// Their mean undiscounted return.
    pub mean_return: f64,
}

/// `DIR/summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// The config file the run used.
    pub config: String,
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
    /// The final weights' evaluation with the deterministic policy and
    /// fixed seeds; null when interrupted.
    pub final_eval: Option<FinalEval>,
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
    /// The result.
    pub evaluation: Evaluation,
}

/// What the progress callback sees after every iteration.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// The iteration's metrics.
    pub metrics: &'a IterationMetrics,
    /// The evaluation run after it, if one was due.
    pub evaluation: Option<&'a Evaluation>,
    /// `ppo.total_iterations`.
    pub max_iterations: u64,
    /// Wall-clock time since the run started (s).
    pub wall_s: f64,
}

/// A distributed run failed.
#[derive(Debug, thiserror::Error)]
pub enum DistributedError {
    /// The run's shared memory could not be opened.
    #[error("cannot open run {run}: {source}")]
    Connect {
        /// The run.
        run: String,
        /// Why.
        #[source]
        source: ConnectError,
    },
    /// Training failed.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// The final evaluation failed.
    #[error("final evaluation: {0}")]
    FinalEval(String),
    /// `summary.json` or `evaluations.jsonl` could not be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
}

/// What the run ended with.
#[derive(Debug)]
pub struct DistributedOutcome {
    /// What `summary.json` holds.
    pub summary: Summary,
    /// The IPC source's counters.
    pub stats: IpcStats,
}

/// Trains run `run` in `run_dir` (fresh, or `resume`d from its newest
/// checkpoint) with the actors that join it; `config_path` is recorded in
/// the summary. `on_progress` sees every iteration.
pub fn train_distributed(
    config: &Config,
    config_path: &Path,
    run: &RunId,
    run_dir: &Path,
    resume: bool,
    mut on_progress: impl FnMut(&Progress<'_>),
) -> Result<DistributedOutcome, DistributedError> {
    let start = Instant::now();
    let mut source =
        IpcSource::connect(config, run).map_err(|source| DistributedError::Connect { run: run.to_string(), source })?;
    let training = config.training.clone();
    let evaluations_path = crate::run::RunDir { root: run_dir.to_owned() }.evaluations();
    let mut time_to_target_s = None;
    let result = train_with(config, run_dir, resume, &mut source, |_learner, m, source: &mut dyn RolloutSource| {
        let due = training.eval_every_iterations > 0 && m.iteration % training.eval_every_iterations == 0;
        let mut evaluation = None;
        if due {
            let after = |message: String| TrainError::AfterIteration { iteration: m.iteration, message };
            let e = source.evaluate(training.eval_episodes).map_err(|e| after(e.to_string()))?;
            let e = e.ok_or_else(|| after("the source cannot evaluate".into()))?;
            let record = EvaluationRecord {
                iteration: m.iteration,
                env_steps: m.env_steps,
                wall_s: start.elapsed().as_secs_f64(),
                evaluation: e,
            };
            crate::metrics::append_line(&evaluations_path, &record).map_err(|e| after(e.to_string()))?;
            evaluation = Some(e);
        }
        on_progress(&Progress {
            metrics: m,
            evaluation: evaluation.as_ref(),
            max_iterations: config.ppo.total_iterations,
            wall_s: start.elapsed().as_secs_f64(),
        });
        if evaluation.is_some_and(|e| e.success_rate >= training.target_success_rate) {
            time_to_target_s = Some(start.elapsed().as_secs_f64());
            tracing::info!(
                iteration = m.iteration,
                success_rate = evaluation.map(|e| e.success_rate),
                "target reached"
            );
            return Ok(ControlFlow::Break(()));
        }
        Ok(ControlFlow::Continue(()))
    });
    let (stop_reason, iterations, env_steps, final_eval) = match result {
        Ok(summary) => {
            let reason = if time_to_target_s.is_some() { StopReason::TargetReached } else { StopReason::MaxIterations };
            tracing::info!(episodes = training.final_eval_episodes, "final evaluation");
            let e = source
                .evaluate(training.final_eval_episodes)
                .map_err(|e| DistributedError::FinalEval(e.to_string()))?
                .ok_or_else(|| DistributedError::FinalEval("the source cannot evaluate".into()))?;
            let final_eval =
                FinalEval { episodes: e.episodes, success_rate: e.success_rate, mean_return: e.mean_return };
            (reason, summary.learner.iteration, summary.learner.env_steps, Some(final_eval))
        }
        Err(_) if source.interrupted() => {
            tracing::warn!("interrupted: no final evaluation");
            let history = crate::metrics::read_all(&run_dir.join("metrics.jsonl")).unwrap_or_default();
            let last = history.last();
            (StopReason::Interrupted, last.map_or(0, |m| m.iteration), last.map_or(0, |m| m.env_steps), None)
        }
        Err(e) => {
            let _ = source.stop();
            return Err(e.into());
        }
    };
    if let Err(e) = source.stop() {
        tracing::warn!(error = %e, "cannot tell the actors to stop");
    }
    let summary = Summary {
        config: config_path.display().to_string(),
        actors: source.actors_seen().len(),
        iterations,
        env_steps,
        wall_s: start.elapsed().as_secs_f64(),
        time_to_target_s,
        stop_reason,
        final_eval,
    };
    let path = run_dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).expect("a summary serialises");
    std::fs::write(&path, text + "\n").map_err(|source| DistributedError::Write { path, source })?;
    Ok(DistributedOutcome { summary, stats: source.stats().clone() })
}
