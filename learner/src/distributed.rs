//! A distributed training run: the learner's side of `deploy/run_local.sh`.
//!
//! [`train_distributed`] trains on the actors' batches ([`crate::ipc`]),
//! asks the actors for an evaluation of the deterministic policy every
//! `training.eval_every_iterations` (recorded in `DIR/evaluations.jsonl`),
//! stops at `ppo.total_iterations` or when an evaluation's success rate
//! reaches `training.target_success_rate`, runs the final evaluation
//! (`training.final_eval_episodes`), asks an actor for an animation of the
//! final evaluation's first episode (`DIR/plots/final.gif`; without one
//! after `training.render_timeout_s` the run still ends, with a warning),
//! tells the actors to stop, and writes `DIR/summary.json` ([`Summary`]).
//!
//! With `training.stop_fixed_scene_frictions`, an evaluation that meets the
//! rule stops the run only if the same weights also pass the check of the
//! report's scene ([`crate::stop_check`], each check a line of
//! `DIR/stop_checks.jsonl`); else training goes on.
//!
//! Seeds ([`grasp_protocol::seeds`]): the stopping evaluations all run
//! episodes `0..training.eval_episodes` of `SeedSet::evaluation(eval_seed)`;
//! the final evaluation runs `SeedSet::final_evaluation(eval_seed)`, whose
//! seeds no training episode and no stopping evaluation ever uses, so the
//! reported result is measured on starts that decided nothing.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals, StoppingRule};
use grasp_protocol::transport::{ConnectError, RunId};

use crate::ipc::IpcSource;
use crate::metrics::IterationMetrics;
use crate::records::{EvaluationRecord, FinalEvaluation, RunSeeds, StopReason, Summary};
use crate::rollout::{EvaluationStop, RolloutSource};
use crate::run::{train_until, TrainError};
use crate::run_dir::{RunDir, RunRecord};
use crate::stop_check::{StopCheck, StopCheckRecord};

/// What the progress callback sees after every iteration.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// The iteration's metrics.
    pub metrics: &'a IterationMetrics,
    /// The evaluation run after it, if one was due.
    pub evaluation: Option<&'a EvaluationTotals>,
    /// The episodes that evaluation asked for (`training.eval_episodes`):
    /// more than it ran when it ended early.
    pub evaluation_episodes: u64,
    /// The check of the report's scene run after that evaluation, if it
    /// met the stopping rule and the run has a check
    /// (`training.stop_fixed_scene_frictions`): the run stops if it passed.
    pub stop_check: Option<&'a StopCheckRecord>,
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
}

/// Trains run `run` in `run_dir` (fresh, or `resume`d from its newest
/// checkpoint) with the actors that join it; `record` (the config file and
/// overrides) goes into `run.json` and the summary. `on_progress` sees
/// every iteration.
pub fn train_distributed(
    config: &Config,
    record: &RunRecord,
    run: &RunId,
    run_dir: &Path,
    resume: bool,
    mut on_progress: impl FnMut(&Progress<'_>),
) -> Result<DistributedOutcome, DistributedError> {
    let start = Instant::now();
    let mut source =
        IpcSource::connect(config, run).map_err(|source| DistributedError::Connect { run: run.to_string(), source })?;
    let training = config.training.clone();
    let seeds = RunSeeds::of(config);
    let dir = RunDir::new(run_dir);
    let evaluations_path = dir.evaluations();
    let mut time_to_target_s = None;
    let mut stopping_eval = None;
    let stop_check = StopCheck::of(&training);
    let stop_checks_path = dir.stop_checks();
    let mut last_stop_check: Option<StopCheckRecord> = None;
    // Whether an evaluation during training ran every episode it asked for.
    let is_whole = |e: &EvaluationTotals| e.episodes == seeds.evaluations.episodes;
    let rule = StoppingRule::of(&training);
    let stop_during_training = if training.eval_stop_once_target_unreachable {
        EvaluationStop::OnceUnreachable { rule }
    } else {
        EvaluationStop::Never
    };
    let after_iteration = |learner: &crate::trainer::Learner,
                           m: &IterationMetrics,
                           source: &mut dyn RolloutSource,
                           tensorboard: &mut crate::tensorboard::TensorBoard| {
        let due = training.eval_every_iterations > 0 && m.iteration.is_multiple_of(training.eval_every_iterations);
        let after = |message: String| TrainError::AfterIteration { iteration: m.iteration, message };
        let mut evaluation = None;
        if due {
            let e = source.evaluate(&seeds.evaluations, stop_during_training).map_err(|e| after(e.to_string()))?;
            let e = e.ok_or_else(|| after("the source cannot evaluate".into()))?;
            if !is_whole(&e) {
                tracing::info!(
                    iteration = m.iteration,
                    episodes = e.episodes,
                    of = seeds.evaluations.episodes,
                    successes = e.successes(),
                    target = training.target_success_rate,
                    "evaluation ended early: the target is out of reach"
                );
            }
            let record = EvaluationRecord {
                iteration: m.iteration,
                env_steps: m.env_steps,
                wall_s: start.elapsed().as_secs_f64(),
                policy_version: learner.policy_version,
                request: seeds.evaluations,
                result: e,
            };
            crate::metrics::append_line(&evaluations_path, &record).map_err(|e| after(e.to_string()))?;
            tensorboard.write_evaluation(&record)?;
            if is_whole(&e) {
                stopping_eval = Some(e);
            }
            evaluation = Some(e);
        }
        // Only a whole evaluation can reach the target (one that ended early
        // could not have); with a check of the report's scene, it must pass too.
        let met = evaluation.is_some_and(|e| is_whole(&e) && rule.is_met(&e));
        let mut check_record = None;
        if let Some(check) = stop_check.as_ref().filter(|_| met) {
            let (points, passed) = check.run(source).map_err(|e| after(e.to_string()))?;
            let record = StopCheckRecord {
                iteration: m.iteration,
                env_steps: m.env_steps,
                wall_s: start.elapsed().as_secs_f64(),
                policy_version: learner.policy_version,
                success_rate_bar: training.stop_fixed_scene_success_rate,
                points,
                passed,
            };
            crate::metrics::append_line(&stop_checks_path, &record).map_err(|e| after(e.to_string()))?;
            tensorboard.write_stop_check(&record)?;
            let last = record.points.last().expect("a check runs at least one point");
            tracing::info!(
                iteration = m.iteration,
                passed,
                points = record.points.len(),
                of = check.requests().len(),
                last_scene = ?last.request.scene,
                last_successes = last.result.successes(),
                last_episodes = last.result.episodes,
                "the report's scene checked before the stop"
            );
            check_record = Some(record);
        }
        on_progress(&Progress {
            metrics: m,
            evaluation: evaluation.as_ref(),
            evaluation_episodes: seeds.evaluations.episodes,
            stop_check: check_record.as_ref(),
            max_iterations: config.ppo.total_iterations,
            wall_s: start.elapsed().as_secs_f64(),
        });
        let stops = met && check_record.as_ref().is_none_or(|c| c.passed);
        if check_record.is_some() {
            last_stop_check = check_record;
        }
        if stops {
            time_to_target_s = Some(start.elapsed().as_secs_f64());
            tracing::info!(
                iteration = m.iteration,
                success_rate = evaluation.map(|e| e.success_rate()),
                lower_bound = evaluation.map(|e| e.success_rate_lower_bound(rule.confidence_z)),
                confidence_z = rule.confidence_z,
                "target reached"
            );
            return Ok(ControlFlow::Break(()));
        }
        Ok(ControlFlow::Continue(()))
    };
    let result = train_until(config, run_dir, resume, Some(record), &mut source, after_iteration);
    let (stop_reason, iterations, env_steps, final_eval) = match result {
        Ok(summary) => {
            let reason = if time_to_target_s.is_some() { StopReason::TargetReached } else { StopReason::MaxIterations };
            tracing::info!(episodes = training.final_eval_episodes, seeds = ?seeds.final_eval.seeds, "final evaluation");
            let e = source
                .evaluate(&seeds.final_eval, EvaluationStop::Never)
                .map_err(|e| DistributedError::FinalEval(e.to_string()))?
                .ok_or_else(|| DistributedError::FinalEval("the source cannot evaluate".into()))?;
            let mut tensorboard = summary.tensorboard;
            tensorboard.write_final_evaluation(summary.learner.env_steps, &e).map_err(TrainError::from)?;
            write_final_animation(&mut source, &dir, &seeds.final_eval, training.render_timeout_s);
            (reason, summary.learner.iteration, summary.learner.env_steps, Some(e))
        }
        Err(_) if source.interrupted() => {
            tracing::warn!("interrupted: no final evaluation");
            let history = crate::metrics::read_all(&dir.metrics()).unwrap_or_default();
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
        config: record.config.clone(),
        overrides: record.overrides.clone(),
        actors: source.actors_seen().len(),
        iterations,
        env_steps,
        wall_s: start.elapsed().as_secs_f64(),
        time_to_target_s,
        stop_reason,
        seeds,
        final_eval,
        stopping_eval,
        stop_check: last_stop_check,
        transport: source.stats(),
        learner_peak_rss_kb: crate::records::peak_rss_kb(),
    };
    let path = dir.summary();
    let text = serde_json::to_string_pretty(&summary).expect("a summary serialises");
    std::fs::write(&path, text + "\n").map_err(|source| DistributedError::Write { path, source })?;
    // The plots' last points: the final evaluation, beside the training's.
    let final_eval = summary.final_eval.map(|result| FinalEvaluation { iteration: iterations, env_steps, result });
    crate::plots::draw_run(&dir, final_eval.as_ref()).map_err(TrainError::from)?;
    Ok(DistributedOutcome { summary })
}

/// Asks an actor for the first episode of `final_eval` drawn with the final
/// weights and writes it to `plots/final.gif` (atomically). Never fails the
/// run: without an animation within `timeout_s`, or when it cannot be
/// written, a warning says what is missing and why.
fn write_final_animation(source: &mut IpcSource, dir: &RunDir, final_eval: &EvaluationRequest, timeout_s: f64) {
    let path = dir.final_animation();
    let request = EvaluationRequest { episodes: 1, ..*final_eval };
    let started = Instant::now();
    let animation = match source.render(&request, Duration::from_secs_f64(timeout_s)) {
        Ok(Some(a)) => a,
        Ok(None) => {
            tracing::warn!(
                path = %path.display(),
                timeout_s,
                "no actor sent the animation of the final evaluation's first episode within \
                 training.render_timeout_s; the run ends without plots/final.gif (the actors' logs say why)"
            );
            return;
        }
        Err(e) => {
            tracing::warn!(path = %path.display(), error = %e, "no animation of the final evaluation: plots/final.gif is missing");
            return;
        }
    };
    let written = std::fs::create_dir_all(dir.plots())
        .and_then(|()| grasp_protocol::policy::file::write_atomically(&path, &animation.gif));
    match written {
        Ok(()) => tracing::info!(
            path = %path.display(),
            bytes = animation.gif.len(),
            frames = animation.frames,
            actor_id = animation.actor_id,
            policy_version = animation.policy_version,
            seeds = ?request.seeds,
            first_episode = request.first_episode,
            wait_s = started.elapsed().as_secs_f64(),
            "wrote the animation of the final evaluation's first episode"
        ),
        Err(e) => {
            tracing::warn!(path = %path.display(), error = %e, "cannot write the final animation; the run ends without it")
        }
    }
}
