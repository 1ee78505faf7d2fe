//! The run directory's record, `run.json` ([`RunRecord`]), and the config
//! a run uses. The directory's file names are `grasp_protocol::run_dir`'s
//! (one owner for the learner, the tests and the scripts):
//!
//! | file | written by | holds |
//! |---|---|---|
//! | `run.json` | [`crate::run`] at a fresh start, updated by `--resume` | [`RunRecord`]: the config file and the command-line overrides the run uses |
//! | `metrics.jsonl` | [`crate::run`] | one [`crate::metrics::IterationMetrics`] per iteration |
//! | `batches.jsonl` | [`crate::run`] | the batches each iteration trained on |
//! | `evaluations.jsonl` | [`crate::distributed`] | one evaluation record per evaluation during training |
//! | `summary.json` | [`crate::distributed`] | the run's result ([`crate::records::Summary`]) |
//! | `checkpoints/` | [`crate::checkpoint`] | the last checkpoints and the best |
//! | `plots/` | [`crate::plots`] | PNG plots: `success_rate.png`, `return.png`, `losses.png`, `throughput.png` |
//! | `tensorboard/` | [`crate::tensorboard`] | TensorBoard event files, one per process that trained |

use std::path::{Path, PathBuf};

use grasp_protocol::config::{Config, OverrideError, Overrides};
use serde::{Deserialize, Serialize};

pub use grasp_protocol::run_dir::RunDir;

/// Reading and writing a run directory's `run.json` ([`RunRecord`]).
pub trait RunRecordFile {
    /// The run's record, or `None` if the run predates it or never started.
    fn read_record(&self) -> Result<Option<RunRecord>, RunRecordError>;
    /// Writes the run's record (atomically).
    fn write_record(&self, record: &RunRecord) -> Result<(), RunRecordError>;
}

impl RunRecordFile for RunDir {
    /// The run's record, or `None` if the run predates it or never started.
    fn read_record(&self) -> Result<Option<RunRecord>, RunRecordError> {
        let path = self.record();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(RunRecordError::Io { path, source }),
        };
        serde_json::from_str(&text).map(Some).map_err(|e| RunRecordError::Parse { path, message: e.to_string() })
    }

    /// Writes the run's record (atomically).
    fn write_record(&self, record: &RunRecord) -> Result<(), RunRecordError> {
        let path = self.record();
        let text = serde_json::to_string_pretty(record).expect("a run record serialises") + "\n";
        grasp_protocol::policy::file::write_atomically(&path, text.as_bytes())
            .map_err(|source| RunRecordError::Io { path, source })
    }
}

/// `run.json`: what a run was started with, beyond its config file's
/// contents, so that `--resume` and `verify-run` need no repeated flags.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    /// The config file, as given to `learner train`.
    pub config: String,
    /// The command-line overrides in force (`--iterations`, `--seed`,
    /// `--target-success-rate`; later resumes' flags replace earlier ones).
    pub overrides: Overrides,
    /// Every `--resume` of the run, in order.
    #[serde(default)]
    pub resumes: Vec<Resume>,
}

/// One `--resume`: where it continued from and what it redid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resume {
    /// The iteration of the checkpoint it continued from.
    pub from_iteration: u64,
    /// Iterations recorded after that checkpoint, dropped to be done again
    /// (what the crash cost).
    pub iterations_redone: u64,
}

/// Reading or writing `run.json` failed.
#[derive(Debug, thiserror::Error)]
pub enum RunRecordError {
    /// I/O.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// Not a run record.
    #[error("{path}: not a grasp run record ({message}); restore it or start a new run directory")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Working out the config a run uses failed.
#[derive(Debug, thiserror::Error)]
pub enum RunConfigError {
    /// `run.json` could not be read.
    #[error(transparent)]
    Record(#[from] RunRecordError),
    /// An override is invalid under the config's rules.
    #[error(transparent)]
    Override(#[from] OverrideError),
}

/// The config run `dir` uses and the record to keep: the file's config
/// (`file`, loaded from `config_path`), with the overrides recorded in
/// `run.json` when `continuing` an existing run (`--resume`, `verify-run`),
/// and then the `flags` given now. A fresh run records `flags` alone.
pub fn run_config(
    file: &Config,
    config_path: &Path,
    dir: &RunDir,
    continuing: bool,
    flags: &Overrides,
) -> Result<(Config, RunRecord), RunConfigError> {
    let recorded = if continuing { dir.read_record()? } else { None }.unwrap_or_default();
    let overrides = recorded.overrides.then(flags);
    let config = file.with_overrides(&overrides)?;
    Ok((config, RunRecord { config: config_path.display().to_string(), overrides, resumes: recorded.resumes }))
}
