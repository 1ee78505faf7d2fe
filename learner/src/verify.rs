//! `learner verify-run`: checks that a distributed run directory holds
//! together after crashes and restarts (what `deploy/chaos.sh` asks at the end).
//!
//! - `metrics.jsonl`: iterations 1, 2, … n with no gap or repeat; policy
//!   versions +1 and env steps + samples per iteration.
//! - `batches.jsonl`: one record per iteration of `metrics.jsonl`; every
//!   batch whole (`transport.transitions_per_batch` transitions, so no part
//!   of a batch was used), none used twice (named by its sender's port and
//!   sequence number), made by weights not newer than the iteration's and
//!   at most `training.max_policy_lag` versions older; their transitions add
//!   up to the iteration's samples.
//! - `evaluations.jsonl`: strictly increasing iterations, none after n.
//! - `stop_checks.jsonl` (the checks of the report's scene before a stop):
//!   strictly increasing iterations, each one of an evaluation's; when the
//!   run reached its target, the last one passed, at iteration n.
//! - `checkpoints/`: every complete checkpoint loads under the config and
//!   agrees with `metrics.jsonl` at its iteration; when the run ended
//!   (`summary.json`), the newest is at iteration n.
//!
//! It also reports what `summary.json` and `run.json` say (stop reason, final
//! success rate, resumes and the iterations they redid), so scripts read
//! a run's results through this command rather than by scraping files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use grasp_protocol::config::Config;

use crate::checkpoint::{self, CheckpointLoadError};
use crate::metrics::{self, BatchesRecord, IterationMetrics, MetricsError};
use crate::records::{StopReason, Summary};
use crate::run_dir::{RunDir, RunRecordError, RunRecordFile};
use crate::stop_check::StopCheckRecord;

/// What a consistent run directory holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunCheck {
    /// Iterations in `metrics.jsonl` (1..=n).
    pub iterations: u64,
    /// Env steps trained on, over all iterations (the last iteration's `env_steps`).
    pub env_steps: u64,
    /// The learner's time waiting for the iterations' samples (s, summed over iterations).
    pub collect_s: f64,
    /// The learner's time in PPO updates (s, summed over iterations).
    pub update_s: f64,
    /// The learner's time publishing weights after the updates (s, summed).
    pub publish_s: f64,
    /// The iterations' whole time (s, summed: collect, update and publish; the
    /// periodic evaluations are not in it).
    pub iteration_s: f64,
    /// Batches used over all iterations.
    pub batches: u64,
    /// Distinct actor ports (actor processes) whose batches were used.
    pub actor_ports: u64,
    /// Distinct actor ids whose batches were used.
    pub actor_ids: u64,
    /// Of the batches used, those an `actor replay` sent (from a recording).
    pub replayed_batches: u64,
    /// Median latency of the batches used, from the actor's send to the
    /// learner's receipt (ms; `batches.jsonl`), null with none recorded.
    pub batch_latency_ms_p50: Option<f64>,
    /// Their 99th percentile (nearest rank, ms).
    pub batch_latency_ms_p99: Option<f64>,
    /// Evaluations recorded.
    pub evaluations: u64,
    /// Checks of the report's scene before a stop recorded (`stop_checks.jsonl`).
    pub stop_checks: u64,
    /// Of those, the ones that passed.
    pub stop_checks_passed: u64,
    /// Complete checkpoints on disk.
    pub checkpoints: u64,
    /// Iteration of the newest checkpoint.
    pub newest_checkpoint: u64,
    /// Whether `summary.json` exists (the run ended).
    pub finished: bool,
    /// Why the run stopped (`summary.json`), if it ended.
    pub stop_reason: Option<StopReason>,
    /// Wall-clock time until an evaluation first reached the target (s,
    /// `summary.json`); null if none did or the run has not ended.
    pub time_to_target_s: Option<f64>,
    /// The final evaluation's success rate (`summary.json`), if it ran.
    pub final_eval_success_rate: Option<f64>,
    /// Times the run was resumed (`run.json`).
    pub resumes: u64,
    /// The most iterations one resume had to redo (what a crash cost).
    pub iterations_redone_max: u64,
    /// Batches dropped as too old (`summary.json`'s transport), if it ended.
    pub batches_stale: Option<u64>,
    /// Shares of dead actors handed to live ones (`summary.json`), if it ended.
    pub shares_reassigned: Option<u64>,
    /// Collect requests sent again (`summary.json`), if it ended.
    pub collect_retries: Option<u64>,
    /// Batches the learner's port refused on arrival, all causes
    /// (`summary.json`), if it ended.
    pub batches_rejected: Option<u64>,
    /// Batches missing from the actors' sequence numbers (`summary.json`), if it ended.
    pub batches_lost: Option<u64>,
    /// The learner's peak resident memory (kB, `summary.json`), if known.
    pub learner_peak_rss_kb: Option<u64>,
}

/// The run directory is inconsistent, or cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// A log could not be read.
    #[error(transparent)]
    Read(#[from] MetricsError),
    /// A checkpoint does not load.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointLoadError),
    /// `run.json` cannot be read.
    #[error(transparent)]
    Record(#[from] RunRecordError),
    /// `summary.json` is not a summary.
    #[error("{path}: not a run summary ({message})")]
    Summary {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Something does not hold together.
    #[error("{path}: {message}")]
    Inconsistent {
        /// The file where it shows.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

fn inconsistent(path: &Path, message: String) -> VerifyError {
    VerifyError::Inconsistent { path: path.to_owned(), message }
}

/// Checks the run directory `run_dir` of a run trained with `config` (see the module docs).
pub fn verify_run(run_dir: &Path, config: &Config) -> Result<RunCheck, VerifyError> {
    let dir = RunDir::new(run_dir);
    let record = dir.read_record()?;
    let history = metrics::read_all(&dir.metrics())?;
    if history.is_empty() {
        return Err(inconsistent(&dir.metrics(), "no iteration recorded".into()));
    }
    check_metrics(&dir.metrics(), &history)?;
    let tally = check_batches(&dir.batches(), &history, config)?;
    let n = history.len() as u64;
    let evaluated = check_evaluations(&dir.evaluations(), n)?;
    let summary = read_summary(&dir.summary())?;
    let reached = summary.as_ref().is_some_and(|s| s.stop_reason == StopReason::TargetReached);
    let checked = !config.training.stop_fixed_scene_frictions.is_empty();
    let checks = check_stop_checks(&dir.stop_checks(), &evaluated, n, reached && checked)?;
    let finished = summary.is_some();
    let all = checkpoint::list(&dir.checkpoints());
    for (iteration, json, _) in &all {
        let learner = checkpoint::load(json, config)?;
        let m = history.get((*iteration as usize).wrapping_sub(1)).filter(|m| m.iteration == *iteration);
        let agrees = m.is_some_and(|m| m.policy_version == learner.policy_version && m.env_steps == learner.env_steps);
        if !agrees {
            return Err(inconsistent(
                json,
                format!(
                    "checkpoint at iteration {iteration} (policy version {}, {} env steps) does not match metrics.jsonl",
                    learner.policy_version, learner.env_steps
                ),
            ));
        }
    }
    let newest_checkpoint = all.last().map_or(0, |c| c.0);
    if finished && newest_checkpoint != n {
        return Err(inconsistent(
            &dir.checkpoints(),
            format!("the run ended at iteration {n} but the newest checkpoint is at {newest_checkpoint}"),
        ));
    }
    let time_total = |part: fn(&IterationMetrics) -> f64| history.iter().map(part).sum::<f64>();
    Ok(RunCheck {
        iterations: n,
        env_steps: history.last().map_or(0, |m| m.env_steps),
        collect_s: time_total(|m| m.time.collect_s),
        update_s: time_total(|m| m.time.update_s),
        publish_s: time_total(|m| m.time.publish_s),
        iteration_s: time_total(|m| m.time.iteration_s),
        batches: tally.batches,
        actor_ports: tally.ports,
        actor_ids: tally.actor_ids,
        replayed_batches: tally.replayed,
        batch_latency_ms_p50: percentile(&tally.latencies_ms, 0.50),
        batch_latency_ms_p99: percentile(&tally.latencies_ms, 0.99),
        evaluations: evaluated.len() as u64,
        stop_checks: checks.len() as u64,
        stop_checks_passed: checks.iter().filter(|c| c.passed).count() as u64,
        checkpoints: all.len() as u64,
        newest_checkpoint,
        finished,
        stop_reason: summary.as_ref().map(|s| s.stop_reason),
        time_to_target_s: summary.as_ref().and_then(|s| s.time_to_target_s),
        final_eval_success_rate: summary.as_ref().and_then(|s| s.final_eval).map(|e| e.success_rate()),
        resumes: record.as_ref().map_or(0, |r| r.resumes.len() as u64),
        iterations_redone_max: record.iter().flat_map(|r| &r.resumes).map(|r| r.iterations_redone).max().unwrap_or(0),
        batches_stale: summary.as_ref().map(|s| s.transport.batches_stale),
        shares_reassigned: summary.as_ref().map(|s| s.transport.shares_reassigned),
        collect_retries: summary.as_ref().map(|s| s.transport.collect_retries),
        batches_rejected: summary.as_ref().map(|s| s.transport.batches_rejected),
        batches_lost: summary.as_ref().map(|s| s.transport.batches_lost),
        learner_peak_rss_kb: summary.as_ref().and_then(|s| s.learner_peak_rss_kb),
    })
}

fn read_summary(path: &Path) -> Result<Option<Summary>, VerifyError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(VerifyError::Summary { path: path.to_owned(), message: e.to_string() }),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| VerifyError::Summary { path: path.to_owned(), message: e.to_string() })
}

fn check_metrics(path: &Path, history: &[IterationMetrics]) -> Result<(), VerifyError> {
    let mut previous: Option<&IterationMetrics> = None;
    for (i, m) in history.iter().enumerate() {
        let expected = i as u64 + 1;
        if m.iteration != expected {
            return Err(inconsistent(
                path,
                format!("line {}: iteration {} where {expected} was due (a gap or a repeat)", i + 1, m.iteration),
            ));
        }
        let (version, steps) =
            previous.map_or((m.policy_version.saturating_sub(1), 0), |p| (p.policy_version, p.env_steps));
        if m.policy_version != version + 1 || m.env_steps != steps + m.samples {
            return Err(inconsistent(
                path,
                format!(
                    "iteration {}: policy version {} and env steps {} do not follow from the previous iteration's {version} and {steps} plus {} samples",
                    m.iteration, m.policy_version, m.env_steps, m.samples
                ),
            ));
        }
        previous = Some(m);
    }
    Ok(())
}

/// What `batches.jsonl` holds, once it checked out.
struct BatchTally {
    /// Batches used.
    batches: u64,
    /// Distinct sending ports.
    ports: u64,
    /// Distinct actor ids.
    actor_ids: u64,
    /// Batches from `actor replay`.
    replayed: u64,
    /// Every batch's latency (ms), sorted.
    latencies_ms: Vec<f64>,
}

/// The `q` quantile of the sorted latencies (nearest rank, ms), rounded to µs; `None` if empty.
fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    grasp_protocol::sweep::nearest_rank(sorted, q).map(|ms| (ms * 1e3).round() / 1e3)
}

fn check_batches(path: &Path, history: &[IterationMetrics], config: &Config) -> Result<BatchTally, VerifyError> {
    let records: Vec<BatchesRecord> = metrics::read_lines(path)?;
    if records.len() != history.len() {
        return Err(inconsistent(
            path,
            format!("{} records for {} iterations in metrics.jsonl", records.len(), history.len()),
        ));
    }
    let whole = config.transport.transitions_per_batch;
    let max_lag = config.training.max_policy_lag;
    let mut used: HashMap<(&str, u64), u64> = HashMap::new();
    let mut ids = std::collections::BTreeSet::new();
    let mut total = 0u64;
    let (mut replayed, mut latencies_ms) = (0u64, Vec::new());
    for (r, m) in records.iter().zip(history) {
        if r.iteration != m.iteration {
            return Err(inconsistent(path, format!("iteration {} where {} was due", r.iteration, m.iteration)));
        }
        let mut samples = 0u64;
        for b in &r.batches {
            let at =
                format!("iteration {}: batch {} of actor {} (port {})", r.iteration, b.sequence, b.actor_id, b.port);
            if b.transitions != whole {
                return Err(inconsistent(path, format!("{at} has {} transitions, not {whole}", b.transitions)));
            }
            let acting = m.policy_version.saturating_sub(1);
            if b.policy_version > acting || acting - b.policy_version > max_lag {
                return Err(inconsistent(
                    path,
                    format!(
                        "{at} comes from weights version {}; the iteration trained on version {acting} with lag at most {max_lag}",
                        b.policy_version
                    ),
                ));
            }
            if let Some(first) = used.insert((b.port.as_str(), b.sequence), r.iteration) {
                return Err(inconsistent(path, format!("{at} was already used in iteration {first}")));
            }
            ids.insert(b.actor_id);
            samples += b.transitions;
            replayed += u64::from(b.replayed);
            latencies_ms.push(b.latency_ms);
        }
        if samples != m.samples {
            return Err(inconsistent(
                path,
                format!(
                    "iteration {}: the batches hold {samples} transitions, metrics.jsonl says {}",
                    r.iteration, m.samples
                ),
            ));
        }
        total += r.batches.len() as u64;
    }
    let ports = used.keys().map(|(p, _)| *p).collect::<std::collections::BTreeSet<_>>().len() as u64;
    latencies_ms.sort_by(f64::total_cmp);
    Ok(BatchTally { batches: total, ports, actor_ids: ids.len() as u64, replayed, latencies_ms })
}

/// The iterations of `evaluations.jsonl`'s records, checked.
fn check_evaluations(path: &Path, n: u64) -> Result<Vec<u64>, VerifyError> {
    let records: Vec<serde_json::Value> = metrics::read_lines(path)?;
    let mut iterations = Vec::with_capacity(records.len());
    for v in &records {
        let iteration = v.get("iteration").and_then(serde_json::Value::as_u64).unwrap_or(0);
        let last = iterations.last().copied().unwrap_or(0);
        if iteration <= last || iteration > n {
            return Err(inconsistent(
                path,
                format!("evaluation after iteration {iteration} follows one after {last} (run of {n} iterations)"),
            ));
        }
        iterations.push(iteration);
    }
    Ok(iterations)
}

/// `stop_checks.jsonl`'s records, checked against the evaluations'
/// iterations `evaluated` and the run's `n` iterations; `reached`: the run
/// reached its target with a check configured, so its last check passed.
fn check_stop_checks(
    path: &Path,
    evaluated: &[u64],
    n: u64,
    reached: bool,
) -> Result<Vec<StopCheckRecord>, VerifyError> {
    let checks: Vec<StopCheckRecord> = metrics::read_lines(path)?;
    let mut last = 0u64;
    for c in &checks {
        if c.iteration <= last || c.iteration > n {
            return Err(inconsistent(
                path,
                format!("check after iteration {} follows one after {last} (run of {n} iterations)", c.iteration),
            ));
        }
        if evaluated.binary_search(&c.iteration).is_err() {
            return Err(inconsistent(
                path,
                format!("check after iteration {}, where evaluations.jsonl has no evaluation", c.iteration),
            ));
        }
        last = c.iteration;
    }
    if reached && checks.is_empty() {
        return Err(inconsistent(
            path,
            format!(
                "the run reached its target at iteration {n} with training.stop_fixed_scene_frictions set, \
                 but no check of the report's scene is recorded"
            ),
        ));
    }
    if let Some(c) = checks.last().filter(|_| reached) {
        if !c.passed || c.iteration != n {
            return Err(inconsistent(
                path,
                format!(
                    "the run reached its target at iteration {n}, but the last check (iteration {}) {}",
                    c.iteration,
                    if c.passed { "is not at the end" } else { "failed" }
                ),
            ));
        }
    }
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_at(iteration: u64, passed: bool) -> StopCheckRecord {
        StopCheckRecord {
            iteration,
            env_steps: iteration * 100,
            wall_s: 1.0,
            policy_version: iteration,
            success_rate_bar: 1.0,
            points: Vec::new(),
            passed,
        }
    }

    /// `checks` written as `stop_checks.jsonl` in `dir`, then checked.
    fn verify(dir: &Path, checks: &[StopCheckRecord], evaluated: &[u64], n: u64, reached: bool) -> Result<u64, String> {
        let path = dir.join("stop_checks.jsonl");
        let _ = std::fs::remove_file(&path);
        for c in checks {
            metrics::append_line(&path, c).unwrap();
        }
        check_stop_checks(&path, evaluated, n, reached).map(|c| c.len() as u64).map_err(|e| e.to_string())
    }

    #[test]
    fn a_run_that_stopped_on_a_failed_or_missing_check_is_inconsistent() {
        let dir = tempfile::tempdir().unwrap();
        let good = [check_at(10, false), check_at(20, true)];
        assert_eq!(verify(dir.path(), &good, &[10, 20], 20, true), Ok(2));
        assert_eq!(verify(dir.path(), &good[..1], &[10, 20], 20, false), Ok(1), "a run that trained on");
        let err = verify(dir.path(), &[check_at(10, true), check_at(20, false)], &[10, 20], 20, true).unwrap_err();
        assert!(err.contains("stop_checks.jsonl") && err.contains("last check (iteration 20) failed"), "{err}");
        let err = verify(dir.path(), &good[..1], &[10, 20], 20, true).unwrap_err();
        assert!(err.contains("last check (iteration 10)"), "{err}");
        let err = verify(dir.path(), &[], &[10, 20], 20, true).unwrap_err();
        assert!(err.contains("no check of the report's scene is recorded"), "{err}");
        let err = verify(dir.path(), &[check_at(15, true)], &[10, 20], 20, false).unwrap_err();
        assert!(err.contains("iteration 15") && err.contains("no evaluation"), "{err}");
        let err = verify(dir.path(), &[check_at(20, false), check_at(10, false)], &[10, 20], 20, false).unwrap_err();
        assert!(err.contains("follows one after 20"), "{err}");
    }
}
