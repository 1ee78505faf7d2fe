//! A training run and its artefacts in a run directory:
//! `metrics.jsonl` (one line per iteration), `batches.jsonl` (the batches
//! each iteration used, for sources that receive batches), `checkpoints/`
//! (last K + best), `plots/` (PNG, redrawn every `ppo.run.plot_every_iterations`),
//! `tensorboard/` (event files with every scalar of the JSON logs).
//!
//! Crashes: a checkpoint is written every `ppo.run.checkpoint_every_iterations`,
//! at the end, and when the run ends with an error or an interrupt
//! (SIGINT/SIGTERM) after an iteration not yet saved; `--resume` continues
//! from the newest one and drops the per-iteration records after it (those
//! iterations are redone), so a `kill -9` loses at most one checkpoint
//! interval and the logs never show an iteration twice.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use grasp_protocol::config::Config;

use crate::checkpoint::{self, CheckpointLoadError, CheckpointSaveError};
use crate::metrics::{self, IterationMetrics, MetricsError};
use crate::plots::{self, PlotError};
use crate::rollout::{RolloutSource, SourceError};
use crate::run_dir::{Resume, RunDir, RunRecord, RunRecordFile};
use crate::tensorboard::{self, TensorBoard, TensorBoardError};
use crate::trainer::{set_torch_threads, IterationError, Learner};

/// A training run failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The run directory cannot be used.
    #[error("{path}: {message}")]
    RunDir {
        /// The directory.
        path: PathBuf,
        /// Why, and the fix.
        message: String,
    },
    /// Resuming failed.
    #[error("cannot resume: {0}")]
    Resume(#[from] CheckpointLoadError),
    /// An iteration failed.
    #[error("iteration {iteration}: {source}")]
    Iteration {
        /// The iteration that failed.
        iteration: u64,
        /// Why.
        #[source]
        source: IterationError,
    },
    /// The source refused the first policy.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// Writing a checkpoint failed.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointSaveError),
    /// Reading or writing the metrics failed.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
    /// Drawing a plot failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Writing the TensorBoard event file failed.
    #[error(transparent)]
    TensorBoard(#[from] TensorBoardError),
    /// What runs after an iteration (evaluation, its records) failed.
    #[error("after iteration {iteration}: {message}")]
    AfterIteration {
        /// The iteration.
        iteration: u64,
        /// What failed, and the fix if known.
        message: String,
    },
}

/// What a finished run reports.
#[derive(Debug)]
pub struct RunSummary {
    /// The learner at the end.
    pub learner: Learner,
    /// Every iteration's metrics (including those before a resume).
    pub history: Vec<IterationMetrics>,
    /// This process's TensorBoard event file, still open for what follows
    /// training (the final evaluation).
    pub tensorboard: TensorBoard,
}

/// Trains until `ppo.total_iterations`, fresh or (`resume`) from the newest
/// checkpoint in `run_dir`. `on_iteration` sees every iteration's metrics.
pub fn train(
    config: &Config,
    run_dir: &Path,
    resume: bool,
    source: &mut dyn RolloutSource,
    mut on_iteration: impl FnMut(&IterationMetrics),
) -> Result<RunSummary, TrainError> {
    train_until(config, run_dir, resume, None, source, |_, m, _, _| {
        on_iteration(m);
        Ok(ControlFlow::Continue(()))
    })
}

/// As [`train`], but after every iteration (its metrics written)
/// `after_iteration` sees the learner, the metrics, the source and the
/// TensorBoard event file (for what it records, such as evaluations), and may
/// end the run early with `ControlFlow::Break` (a checkpoint is written then):
/// training goes on until `ppo.total_iterations` or that stop rule.
/// `record`, if given, is written to the run directory's `run.json` once
/// the directory is known to be usable (a fresh one, or one resumed).
pub fn train_until(
    config: &Config,
    run_dir: &Path,
    resume: bool,
    record: Option<&RunRecord>,
    source: &mut dyn RolloutSource,
    after_iteration: impl FnMut(
        &Learner,
        &IterationMetrics,
        &mut dyn RolloutSource,
        &mut TensorBoard,
    ) -> Result<ControlFlow<()>, TrainError>,
) -> Result<RunSummary, TrainError> {
    set_torch_threads(config);
    let dir = RunDir::new(run_dir);
    let run_dir_error = |message: String| TrainError::RunDir { path: run_dir.to_owned(), message };
    std::fs::create_dir_all(dir.checkpoints()).map_err(|e| run_dir_error(format!("cannot create it: {e}")))?;
    let mut resumed = None;
    let (mut learner, mut history) = if resume {
        let (latest, learner) = checkpoint::load_latest(&dir.checkpoints(), config)?;
        // Iterations after the checkpoint are redone: drop their records.
        let mut history = metrics::read_all(&dir.metrics())?;
        let recorded = history.len() as u64;
        history.retain(|m| m.iteration <= learner.iteration);
        resumed =
            Some(Resume { from_iteration: learner.iteration, iterations_redone: recorded - history.len() as u64 });
        metrics::rewrite(&dir.metrics(), &history)?;
        metrics::retain_up_to(&dir.batches(), learner.iteration)?;
        metrics::retain_up_to(&dir.evaluations(), learner.iteration)?;
        metrics::retain_up_to(&dir.stop_checks(), learner.iteration)?;
        tensorboard::retain_up_to(&dir.tensorboard(), learner.env_steps)?;
        tracing::info!(checkpoint = %latest.display(), iteration = learner.iteration, "resuming");
        (learner, history)
    } else {
        if !checkpoint::list(&dir.checkpoints()).is_empty() || dir.metrics().exists() {
            return Err(run_dir_error(
                "already holds a run (metrics.jsonl or checkpoints); pass --resume to continue it, or use a new directory"
                    .into(),
            ));
        }
        (Learner::new(config), Vec::new())
    };
    if let Some(record) = record {
        let mut record = record.clone();
        record.resumes.extend(resumed);
        dir.write_record(&record).map_err(|e| run_dir_error(e.to_string()))?;
    }
    let mut tensorboard = TensorBoard::create(&dir.tensorboard())?;
    source.publish_policy(&learner.snapshot())?;
    let mut saved = learner.iteration;
    let mut log = Log { history: &mut history, tensorboard: &mut tensorboard };
    let result = iterate_until_done(config, &dir, &mut learner, &mut log, &mut saved, source, after_iteration);
    if let Err(e) = result {
        // Interrupted or failed after an iteration that was recorded but not
        // saved yet: save it (the learner holds the state after it).
        let recorded = history.last().filter(|m| m.iteration == learner.iteration);
        if let Some(m) = recorded.filter(|_| learner.iteration > saved) {
            let score = m.charts.episode_return_mean;
            match save_checkpoint(&learner, &dir, score) {
                Ok(()) => tracing::info!(iteration = learner.iteration, error = %e, "final checkpoint written"),
                Err(save) => tracing::error!(error = %save, "the final checkpoint could not be written"),
            }
        }
        return Err(e);
    }
    Ok(RunSummary { learner, history, tensorboard })
}

/// What the iterations append to as they go.
struct Log<'a> {
    history: &'a mut Vec<IterationMetrics>,
    tensorboard: &'a mut TensorBoard,
}

/// The iterations until `ppo.total_iterations` or a `Break`, with their
/// records and checkpoints; `saved` tracks the newest checkpoint's iteration.
fn iterate_until_done(
    config: &Config,
    dir: &RunDir,
    learner: &mut Learner,
    log: &mut Log<'_>,
    saved: &mut u64,
    source: &mut dyn RolloutSource,
    mut after_iteration: impl FnMut(
        &Learner,
        &IterationMetrics,
        &mut dyn RolloutSource,
        &mut TensorBoard,
    ) -> Result<ControlFlow<()>, TrainError>,
) -> Result<(), TrainError> {
    let run = &config.ppo.run;
    while learner.iteration < config.ppo.total_iterations {
        let m = learner
            .iterate(source)
            .map_err(|source| TrainError::Iteration { iteration: learner.iteration + 1, source })?;
        metrics::append(&dir.metrics(), &m)?;
        log.tensorboard.write_iteration(&m)?;
        let batches = source.collected_batches();
        if !batches.is_empty() {
            // The update made version m.policy_version from the one before it.
            let record = metrics::BatchesRecord::new(m.iteration, m.policy_version.saturating_sub(1), batches);
            metrics::append_line(&dir.batches(), &record)?;
        }
        log.history.push(m);
        let m = log.history.last().expect("just pushed");
        let flow = after_iteration(learner, m, source, log.tensorboard)?;
        let last = learner.iteration == config.ppo.total_iterations || flow.is_break();
        if last || learner.iteration.is_multiple_of(run.checkpoint_every_iterations) {
            save_checkpoint(learner, dir, m.charts.episode_return_mean)?;
            *saved = learner.iteration;
        }
        if last || learner.iteration.is_multiple_of(run.plot_every_iterations) {
            plots::draw_run(dir, None)?;
        }
        if flow.is_break() {
            break;
        }
    }
    Ok(())
}

/// Writes the learner's checkpoint and prunes the old ones.
fn save_checkpoint(learner: &Learner, dir: &RunDir, score: Option<f64>) -> Result<(), TrainError> {
    checkpoint::save(learner, &dir.checkpoints(), score)?;
    let keep = learner.config.ppo.run.keep_last_checkpoints as usize;
    checkpoint::prune(&dir.checkpoints(), keep).map_err(|e| TrainError::RunDir {
        path: dir.root().to_owned(),
        message: format!("cannot delete old checkpoints in {}: {e}", dir.checkpoints().display()),
    })
}
