//! The files of a run directory, named in one place for every crate,
//! test and script: the learner writes them, `verify-run` and the tests
//! read them, and scripts ask the binaries (`learner verify-run`,
//! `learner run-progress`) instead of naming files.
//!
//! | file | written by | holds |
//! |---|---|---|
//! | `run.json` | the learner at a fresh start, updated by `--resume` | the config file and the command-line overrides the run uses |
//! | `metrics.jsonl` | the learner | one line per iteration |
//! | `batches.jsonl` | the learner | the batches each iteration trained on |
//! | `evaluations.jsonl` | the learner | one evaluation record per evaluation during training |
//! | `summary.json` | the learner | the run's result |
//! | `checkpoints/` | the learner | the last checkpoints and the best |
//! | `plots/` | the learner | PNG plots and `final.gif` |
//! | `tensorboard/` | the learner | TensorBoard event files, one per process that trained |
//! | `logs/` | `deploy/run_local.sh` | each process's log and report |

use std::path::{Path, PathBuf};

/// A run directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run directory at `root` (nothing is created).
    pub fn new(root: &Path) -> Self {
        Self { root: root.to_owned() }
    }

    /// The directory itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `run.json`: the run's record (`grasp_learner::run_dir::RunRecord`).
    pub fn record(&self) -> PathBuf {
        self.root.join("run.json")
    }

    /// `metrics.jsonl`.
    pub fn metrics(&self) -> PathBuf {
        self.root.join("metrics.jsonl")
    }

    /// `checkpoints/`.
    pub fn checkpoints(&self) -> PathBuf {
        self.root.join("checkpoints")
    }

    /// `plots/`.
    pub fn plots(&self) -> PathBuf {
        self.root.join("plots")
    }

    /// `plots/final.gif`: one final-evaluation episode of the final weights,
    /// drawn by an actor.
    pub fn final_animation(&self) -> PathBuf {
        self.plots().join("final.gif")
    }

    /// `tensorboard/`: the event files.
    pub fn tensorboard(&self) -> PathBuf {
        self.root.join("tensorboard")
    }

    /// `batches.jsonl`: which batches each iteration trained on, for
    /// sources that receive batches.
    pub fn batches(&self) -> PathBuf {
        self.root.join("batches.jsonl")
    }

    /// `evaluations.jsonl`.
    pub fn evaluations(&self) -> PathBuf {
        self.root.join("evaluations.jsonl")
    }

    /// `stop_checks.jsonl`: the stop's checks of the report's scene
    /// (`training.stop_fixed_scene_frictions`), one line each.
    pub fn stop_checks(&self) -> PathBuf {
        self.root.join("stop_checks.jsonl")
    }

    /// `summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.root.join("summary.json")
    }

    /// `logs/`: the processes' logs and reports (`deploy/run_local.sh`).
    pub fn logs(&self) -> PathBuf {
        self.root.join("logs")
    }

    /// True if `checkpoints/` holds anything (a run to resume).
    pub fn holds_checkpoints(&self) -> bool {
        self.checkpoints().read_dir().is_ok_and(|mut d| d.next().is_some())
    }
}
