//! TensorBoard event files of a run, `RUN_DIR/tensorboard/events.out.tfevents.*`:
//! every scalar of `metrics.jsonl` and `evaluations.jsonl`, and the final
//! evaluation, so that `tensorboard --logdir runs` shows every run side by side.
//!
//! Written here rather than by a crate: the Rust TensorBoard writers on
//! crates.io are unmaintained (`tensorboard-rs`: protobuf 2 and image 0.23;
//! `syntaxdot-summary`: prost 0.9) or pull in much more than scalars need
//! (`tfrecord`), and the format is small: [`record`] (TFRecord framing with a
//! masked CRC-32C) around [`proto`] (hand-encoded `Event`/`Summary` messages).
//! `learner/tests/tensorboard.rs` reads the files back with TensorBoard's
//! own reader.
//!
//! **Tags** (CleanRL's namespaces), one per number of the JSON records, by
//! one rule: a field `group.name` of an iteration's record is `group/name`
//! (`charts/episode_return_mean`, `losses/approx_kl`, `time/samples_per_s`),
//! a top-level field is `charts/name` (`charts/iteration`,
//! `charts/policy_version`, `charts/env_steps`, `charts/samples`); an
//! evaluation's fields are `eval/name`, its result's `eval/success_rate`,
//! `eval/mean_return`, `eval/ends/fell` and so on (its `request` is left
//! out: seed identifiers, not measurements); the final evaluation's result
//! is `final_eval/...`. A null (no episode ended in that iteration) writes no
//! point. Values are 32-bit floats (TensorBoard's `simple_value`), so
//! integers above 2²⁴ lose their last digits; the step does not.
//!
//! **Step** = environment steps trained on (`env_steps`), so runs with
//! different batch sizes line up; the iteration is the scalar
//! `charts/iteration`. An evaluation is at the step of the iteration it
//! followed, the final evaluation at the run's last step.
//!
//! **Files**: each process that trains writes a new file (named by its start
//! time in µs, so names sort in the order they were written, as TensorBoard
//! reads them), first the `file_version` event `brain.Event:2`, then one
//! event per iteration and one per evaluation, each framed whole in a
//! buffer and written with one `write` call, so a kill leaves at most a torn
//! last record, which TensorBoard's reader and [`retain_up_to`] skip.
//! `--resume` keeps the points up to the checkpoint it continues from and
//! drops the later ones from the older files ([`retain_up_to`], like the
//! JSON logs), so the redone iterations appear once, as in `metrics.jsonl`.

pub mod proto;
pub mod record;

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use grasp_protocol::evaluation::EvaluationTotals;
use serde_json::Value;

use crate::metrics::IterationMetrics;
use crate::records::EvaluationRecord;

/// What every event file starts with (TensorFlow's current event format).
pub const FILE_VERSION: &str = "brain.Event:2";
/// What TensorBoard looks for in an event file's name.
const NAME_MARK: &str = "tfevents";

/// Writing or trimming an event file failed.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot {action} the TensorBoard event file: {source}")]
pub struct TensorBoardError {
    /// The file or folder.
    pub path: PathBuf,
    /// What was being done ("create", "write", "read", "rewrite").
    pub action: &'static str,
    /// What the operating system said.
    #[source]
    pub source: std::io::Error,
}

/// The event file this process writes.
#[derive(Debug)]
pub struct TensorBoard {
    path: PathBuf,
    file: File,
    buffer: Vec<u8>,
    event: Vec<u8>,
}

impl TensorBoard {
    /// A new event file in `folder` (created if missing), starting with the
    /// `file_version` event.
    pub fn create(folder: &Path) -> Result<Self, TensorBoardError> {
        let error = |path: &Path, source| TensorBoardError { path: path.to_owned(), action: "create", source };
        std::fs::create_dir_all(folder).map_err(|e| error(folder, e))?;
        let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
        let name = format!(
            "events.out.{NAME_MARK}.{:010}.{:06}.{}.{}",
            now.as_secs(),
            now.subsec_micros(),
            hostname(),
            std::process::id()
        );
        let path = folder.join(name);
        let file = File::options().write(true).create_new(true).open(&path).map_err(|e| error(&path, e))?;
        let mut writer = Self { path, file, buffer: Vec::new(), event: Vec::new() };
        writer.write(0, proto::What::FileVersion(FILE_VERSION))?;
        Ok(writer)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An iteration's scalars, at step `env_steps`.
    pub fn write_iteration(&mut self, m: &IterationMetrics) -> Result<(), TensorBoardError> {
        self.write_scalars(m.env_steps, &iteration_scalars(m))
    }

    /// An evaluation during training, at the step of the iteration it followed.
    pub fn write_evaluation(&mut self, e: &EvaluationRecord) -> Result<(), TensorBoardError> {
        self.write_scalars(e.env_steps, &evaluation_scalars(e))
    }

    /// A check of the report's scene before a stop, at the step of the
    /// iteration it followed: `stop_check/passed` (0 or 1),
    /// `stop_check/points` (how many ran) and `stop_check/episodes`.
    pub fn write_stop_check(&mut self, c: &crate::stop_check::StopCheckRecord) -> Result<(), TensorBoardError> {
        let episodes: u64 = c.points.iter().map(|p| p.result.episodes).sum();
        let scalars = [
            ("stop_check/passed".to_owned(), f64::from(u8::from(c.passed))),
            ("stop_check/points".to_owned(), c.points.len() as f64),
            ("stop_check/episodes".to_owned(), episodes as f64),
        ];
        self.write_scalars(c.env_steps, &scalars)
    }

    /// The final evaluation, at the run's last step `env_steps`.
    pub fn write_final_evaluation(&mut self, env_steps: u64, e: &EvaluationTotals) -> Result<(), TensorBoardError> {
        self.write_scalars(env_steps, &final_evaluation_scalars(e))
    }

    fn write_scalars(&mut self, step: u64, scalars: &[(String, f64)]) -> Result<(), TensorBoardError> {
        let values: Vec<(String, f32)> = scalars.iter().map(|(t, v)| (t.clone(), *v as f32)).collect();
        self.write(step, proto::What::Scalars(&values))
    }

    /// One event, framed and written whole.
    fn write(&mut self, step: u64, what: proto::What<'_>) -> Result<(), TensorBoardError> {
        let wall_time_s = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
        self.event.clear();
        proto::encode_event(wall_time_s, step as i64, what, &mut self.event);
        self.buffer.clear();
        record::frame(&self.event, &mut self.buffer);
        self.file.write_all(&self.buffer).map_err(|source| TensorBoardError {
            path: self.path.clone(),
            action: "write",
            source,
        })
    }
}

/// The machine's name for the file name (TensorFlow's convention), or
/// `localhost` where it cannot be read.
fn hostname() -> String {
    let name = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let name: String = name.trim().chars().filter(|c| c.is_ascii_alphanumeric() || "-_".contains(*c)).collect();
    if name.is_empty() {
        "localhost".to_owned()
    } else {
        name
    }
}

/// The scalars of an iteration's record: `group/name`, top-level fields as
/// `charts/name` (see the module's doc).
pub fn iteration_scalars(m: &IterationMetrics) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    let record = serde_json::to_value(m).expect("metrics serialise");
    for (name, v) in record.as_object().expect("a struct serialises to an object") {
        let tag = if v.is_object() { name.clone() } else { format!("charts/{name}") };
        flatten(&tag, v, &mut out);
    }
    out
}

/// The scalars of an evaluation record: `eval/name`, its result's fields as
/// `eval/success_rate` etc.; the request (seed identifiers) is left out.
pub fn evaluation_scalars(e: &EvaluationRecord) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    let record = serde_json::to_value(e).expect("an evaluation record serialises");
    for (name, v) in record.as_object().expect("a struct serialises to an object") {
        match name.as_str() {
            "request" => {}
            "result" => flatten("eval", v, &mut out),
            _ => flatten(&format!("eval/{name}"), v, &mut out),
        }
    }
    out
}

/// The scalars of the final evaluation: `final_eval/success_rate` etc.
pub fn final_evaluation_scalars(e: &EvaluationTotals) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    flatten("final_eval", &serde_json::to_value(e).expect("an evaluation serialises"), &mut out);
    out
}

/// Every number under `v`, tagged `prefix/path/to/it`; nulls, strings and
/// arrays give none.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, f64)>) {
    match v {
        Value::Number(n) => out.extend(n.as_f64().map(|x| (prefix.to_owned(), x))),
        Value::Object(fields) => {
            for (name, v) in fields {
                flatten(&format!("{prefix}/{name}"), v, out);
            }
        }
        Value::Null | Value::Bool(_) | Value::String(_) | Value::Array(_) => {}
    }
}

/// The event files in `folder`, in name order (the order they were
/// written); none if the folder does not exist.
pub fn event_files(folder: &Path) -> Result<Vec<PathBuf>, TensorBoardError> {
    let entries = match std::fs::read_dir(folder) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(TensorBoardError { path: folder.to_owned(), action: "read", source }),
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().contains(NAME_MARK)))
        .filter(|p| !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
        .collect();
    files.sort();
    Ok(files)
}

/// Keeps, in every event file of `folder`, the events up to step `max_step`
/// (and the `file_version` events) and drops the later ones and a torn or
/// corrupt tail (logged), rewriting a file atomically only where something
/// was dropped. `--resume` calls this with the checkpoint's env steps, since
/// the iterations after it are redone.
pub fn retain_up_to(folder: &Path, max_step: u64) -> Result<(), TensorBoardError> {
    for path in event_files(folder)? {
        let error = |action, source| TensorBoardError { path: path.clone(), action, source };
        let bytes = std::fs::read(&path).map_err(|e| error("read", e))?;
        let (records, tail) = record::read(&bytes);
        if tail != record::Tail::Clean {
            tracing::warn!(file = %path.display(), ?tail, "TensorBoard event file: dropping its damaged end");
        }
        let mut kept = Vec::with_capacity(bytes.len());
        let mut dropped = 0usize;
        for data in &records {
            match proto::event_step(data) {
                Ok(step) if step <= max_step as i64 => record::frame(data, &mut kept),
                Ok(_) => dropped += 1,
                Err(e) => {
                    tracing::warn!(file = %path.display(), error = %e, "TensorBoard event file: dropping an event that does not parse");
                    dropped += 1;
                }
            }
        }
        if dropped > 0 || tail != record::Tail::Clean {
            grasp_protocol::policy::file::write_atomically(&path, &kept).map_err(|e| error("rewrite", e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steps(path: &Path) -> Vec<i64> {
        let bytes = std::fs::read(path).unwrap();
        let (records, tail) = record::read(&bytes);
        assert_eq!(tail, record::Tail::Clean);
        records.iter().map(|r| proto::event_step(r).unwrap()).collect()
    }

    #[test]
    fn resuming_keeps_the_points_up_to_the_checkpoint_and_drops_a_torn_tail() {
        let dir = tempfile::tempdir().unwrap();
        let mut tb = TensorBoard::create(dir.path()).unwrap();
        for step in [100, 200, 300] {
            tb.write_scalars(step, &[("charts/x".to_owned(), step as f64)]).unwrap();
        }
        let path = tb.path().to_owned();
        drop(tb);
        assert_eq!(steps(&path), [0, 100, 200, 300]);
        // A write cut short by a kill: half a record at the end.
        let mut bytes = std::fs::read(&path).unwrap();
        let whole = bytes.len();
        let half = bytes[whole - 20..whole - 10].to_vec();
        bytes.extend_from_slice(&half);
        std::fs::write(&path, &bytes).unwrap();

        retain_up_to(dir.path(), 200).unwrap();
        assert_eq!(steps(&path), [0, 100, 200]);
        let inode = || std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(&path).unwrap());
        let before = inode();
        retain_up_to(dir.path(), 200).unwrap();
        assert_eq!(inode(), before, "nothing to drop: not rewritten");

        // The next process's file sorts after the first.
        let next = TensorBoard::create(dir.path()).unwrap();
        assert_eq!(event_files(dir.path()).unwrap(), vec![path, next.path().to_owned()]);
    }

    #[test]
    fn tags_follow_the_json_records_field_by_field() {
        let m: IterationMetrics = serde_json::from_value(serde_json::json!({
            "iteration": 3, "policy_version": 3, "env_steps": 768, "samples": 256,
            "charts": {"episodes": 0, "episode_return_mean": null, "episode_length_mean": null,
                       "success_rate": null, "step_size": 0.0003, "policy_lag_mean": 0.0, "policy_lag_max": 0},
            "losses": {"policy_loss": -0.01, "value_loss": 2.5, "entropy": 1.4, "approx_kl": 0.002,
                       "clip_fraction": 0.1, "explained_variance": 0.5, "grad_norm": 0.7, "minibatches": 40,
                       "skipped_minibatches": 0},
            "time": {"collect_s": 0.1, "update_s": 0.2, "iteration_s": 0.3, "samples_per_s": 853.3}
        }))
        .unwrap();
        let scalars = iteration_scalars(&m);
        let tags: Vec<&str> = scalars.iter().map(|(t, _)| t.as_str()).collect();
        for tag in
            ["charts/iteration", "charts/env_steps", "charts/step_size", "losses/approx_kl", "time/samples_per_s"]
        {
            assert!(tags.contains(&tag), "{tag} in {tags:?}");
        }
        assert!(!tags.contains(&"charts/success_rate"), "a null writes no point");
        // The header's 4, charts' 5 non-null (episodes, step size, lag mean
        // and max, and rewards_clipped, 0 when absent), losses' 9, time's 5
        // (publish_s, 0 when absent).
        assert!(tags.contains(&"charts/rewards_clipped") && tags.contains(&"time/publish_s"), "{tags:?}");
        assert_eq!(tags.len(), 4 + 5 + 9 + 5, "{tags:?}");
        assert!(scalars.contains(&("losses/value_loss".to_owned(), 2.5)));
    }
}
