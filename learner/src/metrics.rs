//! Per-iteration diagnostics, one JSON object per line in `DIR/metrics.jsonl`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::ppo::update::UpdateStats;

/// Everything logged for one iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationMetrics {
    /// 1-based iteration number.
    pub iteration: u64,
    /// Policy version after this iteration's update.
    pub policy_version: u64,
    /// Environment steps trained on so far.
    pub env_steps: u64,
    /// Samples in this iteration.
    pub samples: u64,
    /// Episode statistics of the episodes finished while collecting.
    pub charts: Charts,
    /// Update diagnostics, averaged over all minibatches that took a step.
    pub losses: Losses,
    /// Wall-clock time spent.
    pub time: Timing,
}

/// `charts/`: what the agent achieved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Charts {
    /// Episodes finished.
    pub episodes: u64,
    /// Mean raw return of those episodes (None when none finished).
    pub episode_return_mean: Option<f64>,
    /// Mean length in steps.
    pub episode_length_mean: Option<f64>,
    /// Fraction of those episodes that succeeded.
    pub success_rate: Option<f64>,
    /// Step size used.
    pub step_size: f64,
    /// Mean of (current version − sample's version).
    pub policy_lag_mean: f64,
    /// Largest such lag.
    pub policy_lag_max: u64,
    /// Rewards the reward scaler clipped to ±`ppo.reward_normalisation.clip`
    /// in this iteration's samples (0 when scaling is off). Absent in records
    /// written before it was counted: read as 0.
    #[serde(default)]
    pub rewards_clipped: u64,
}

/// `losses/`: the update's diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Losses {
    /// Clipped surrogate loss.
    pub policy_loss: f64,
    /// Value MSE.
    pub value_loss: f64,
    /// Mean policy entropy (nats).
    pub entropy: f64,
    /// Approximate KL (k3).
    pub approx_kl: f64,
    /// Fraction of clipped ratios.
    pub clip_fraction: f64,
    /// Explained variance of V_old against the returns.
    pub explained_variance: Option<f64>,
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    /// Minibatch steps.
    pub minibatches: u64,
    /// Minibatches skipped for a NaN or infinite loss or gradient norm (no
    /// step; left out of the averages above). Absent in records written
    /// before it existed, which never skipped: read as 0.
    #[serde(default)]
    pub skipped_minibatches: u64,
    /// V-trace only (`ppo.off_policy_correction = "vtrace"`, else null): the
    /// mean |log π/μ| (nats) of the iteration's samples, the learner's
    /// weights against the behaviour log-probability the actor stored: 0
    /// on-policy, larger the older the samples.
    #[serde(default)]
    pub vtrace_log_ratio_abs_mean: Option<f64>,
    /// V-trace only: the fraction of samples whose ratio ρ̄ = `ppo.vtrace_rho_clip` truncated.
    #[serde(default)]
    pub vtrace_rho_truncated_fraction: Option<f64>,
}

impl Losses {
    /// From the update's stats and the batch's explained variance.
    pub fn new(u: &UpdateStats, explained_variance: f64) -> Self {
        Self {
            policy_loss: u.policy_loss,
            value_loss: u.value_loss,
            entropy: u.entropy,
            approx_kl: u.approx_kl,
            clip_fraction: u.clip_fraction,
            explained_variance: explained_variance.is_finite().then_some(explained_variance),
            grad_norm: u.grad_norm,
            minibatches: u.minibatches,
            skipped_minibatches: u.skipped_minibatches,
            vtrace_log_ratio_abs_mean: None,
            vtrace_rho_truncated_fraction: None,
        }
    }
}

/// `time/`: seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Waiting for samples (s).
    pub collect_s: f64,
    /// Normalisation, values, GAE and the PPO update (s).
    pub update_s: f64,
    /// Publishing the new weights to every actor after the update (s: the
    /// snapshot and the broadcast). Absent in records written before it was
    /// kept: read as 0.
    #[serde(default)]
    pub publish_s: f64,
    /// The whole iteration (s).
    pub iteration_s: f64,
    /// Samples / iteration time.
    pub samples_per_s: f64,
}

/// Reading or writing `metrics.jsonl` failed.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// I/O.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A line is not an iteration record.
    #[error("{path}:{line}: not a metrics record ({message}); move the file away to start fresh")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Why.
        message: String,
    },
}

/// Reads every record of `path` (none if it does not exist).
pub fn read_all(path: &Path) -> Result<Vec<IterationMetrics>, MetricsError> {
    read_lines(path)
}

/// The complete lines of a JSON-lines file, each read as a `T` (none if the
/// file does not exist). A last line without its newline was cut by a kill
/// mid-write: it is dropped (resuming redoes that iteration anyway).
pub fn read_lines<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>, MetricsError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(MetricsError::Io { path: path.to_owned(), source }),
    };
    let complete = if text.ends_with('\n') { &text[..] } else { &text[..text.rfind('\n').map_or(0, |i| i + 1)] };
    complete
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| MetricsError::Parse {
                path: path.to_owned(),
                line: i + 1,
                message: e.to_string(),
            })
        })
        .collect()
}

/// Rewrites `path` atomically with `records` (used by `--resume` to drop
/// iterations after the checkpoint it continues from).
pub fn rewrite(path: &Path, records: &[IterationMetrics]) -> Result<(), MetricsError> {
    let mut text = String::new();
    for r in records {
        text.push_str(&serde_json::to_string(r).expect("metrics serialise"));
        text.push('\n');
    }
    grasp_protocol::policy::file::write_atomically(path, text.as_bytes())
        .map_err(|source| MetricsError::Io { path: path.to_owned(), source })
}

/// Appends one record as a line.
pub fn append(path: &Path, record: &IterationMetrics) -> Result<(), MetricsError> {
    append_line(path, record)
}

/// Appends `record` as one JSON line to `path` (created if missing). One
/// `write` call: a kill cuts at most this last line, which the readers drop.
pub fn append_line(path: &Path, record: &impl Serialize) -> Result<(), MetricsError> {
    let io = |source| MetricsError::Io { path: path.to_owned(), source };
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(io)?;
    let mut line = serde_json::to_string(record).expect("a record serialises");
    line.push('\n');
    f.write_all(line.as_bytes()).map_err(io)
}

/// One line of `DIR/batches.jsonl`: the batches an iteration trained on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchesRecord {
    /// The iteration (as in `metrics.jsonl`).
    pub iteration: u64,
    /// Its batches.
    pub batches: Vec<crate::rollout::BatchId>,
    /// Per actor host: how many of the iteration's samples came from it and
    /// how old they were. With actors on other hosts (`grasp-tunnel`), the
    /// remote hosts' policy lag. Empty in records written before it was kept.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub hosts: BTreeMap<String, HostSamples>,
}

impl BatchesRecord {
    /// The record of `iteration`, which trained weights version
    /// `trained_version` (the version before its update) on `batches`.
    pub fn new(iteration: u64, trained_version: u64, batches: &[crate::rollout::BatchId]) -> Self {
        // Per host: its samples and the sum of their lags.
        let mut sums: BTreeMap<String, (HostSamples, u64)> = BTreeMap::new();
        for b in batches {
            let lag = trained_version.saturating_sub(b.policy_version);
            let (h, lag_sum) = sums.entry(b.host.clone()).or_default();
            h.batches += 1;
            h.samples += b.transitions;
            *lag_sum += lag * b.transitions;
            h.policy_lag_max = h.policy_lag_max.max(lag);
        }
        let hosts = sums
            .into_iter()
            .map(|(host, (mut h, lag_sum))| {
                h.policy_lag_mean = if h.samples == 0 { 0.0 } else { lag_sum as f64 / h.samples as f64 };
                (host, h)
            })
            .collect();
        Self { iteration, batches: batches.to_vec(), hosts }
    }
}

/// One host's share of an iteration's samples ([`BatchesRecord::hosts`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HostSamples {
    /// Batches from the host's actors.
    pub batches: u64,
    /// Their transitions.
    pub samples: u64,
    /// Mean over those samples of (trained version − the sample's version).
    pub policy_lag_mean: f64,
    /// The largest such lag.
    pub policy_lag_max: u64,
}

/// Keeps only the records of `path` (JSON lines with an `iteration` field)
/// up to `iteration`, rewriting it atomically; a missing file stays missing.
/// `--resume` does this to every per-iteration log, since the iterations
/// after the checkpoint are redone.
pub fn retain_up_to(path: &Path, iteration: u64) -> Result<(), MetricsError> {
    if !path.exists() {
        return Ok(());
    }
    let mut text = String::new();
    for v in read_lines::<serde_json::Value>(path)? {
        if v.get("iteration").and_then(serde_json::Value::as_u64).is_some_and(|i| i <= iteration) {
            text.push_str(&v.to_string());
            text.push('\n');
        }
    }
    grasp_protocol::policy::file::write_atomically(path, text.as_bytes())
        .map_err(|source| MetricsError::Io { path: path.to_owned(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(host: &str, policy_version: u64, transitions: u64) -> crate::rollout::BatchId {
        crate::rollout::BatchId {
            actor_id: 0,
            port: "00000000000000aa".into(),
            host: host.into(),
            latency_ms: 0.0,
            sequence: 0,
            policy_version,
            transitions,
            replayed: false,
        }
    }

    #[test]
    fn a_batches_record_gives_each_hosts_samples_and_their_policy_lag() {
        // Trained version 7: host a's batches are 0 and 2 versions old, b's 1.
        let batches = [batch("a", 7, 256), batch("a", 5, 256), batch("b", 6, 128)];
        let record = BatchesRecord::new(3, 7, &batches);
        let a = &record.hosts["a"];
        assert_eq!((a.batches, a.samples, a.policy_lag_max), (2, 512, 2));
        assert!((a.policy_lag_mean - 1.0).abs() < 1e-12, "{a:?}");
        let b = &record.hosts["b"];
        assert_eq!((b.batches, b.samples, b.policy_lag_max), (1, 128, 1));
        assert!((b.policy_lag_mean - 1.0).abs() < 1e-12, "{b:?}");
        // Written and read back; records without hosts still read.
        let line = serde_json::to_string(&record).unwrap();
        assert!(line.contains("\"policy_lag_mean\"") && !line.contains("lag_sum"), "{line}");
        let back: BatchesRecord = serde_json::from_str(&line).unwrap();
        assert_eq!(back.hosts["a"].policy_lag_max, 2);
        let old: BatchesRecord = serde_json::from_str(r#"{"iteration": 1, "batches": []}"#).unwrap();
        assert!(old.hosts.is_empty());
    }

    #[test]
    fn a_line_cut_mid_write_is_dropped_and_a_bad_complete_line_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.jsonl");
        std::fs::write(&path, "").unwrap();
        assert!(read_all(&path).unwrap().is_empty());
        std::fs::write(&path, "{\"iteration\": 1, \"polic").unwrap();
        assert!(read_all(&path).unwrap().is_empty());
        std::fs::write(&path, "not json\n").unwrap();
        let err = read_all(&path).unwrap_err();
        assert!(err.to_string().contains("metrics.jsonl:1"), "{err}");
        assert!(read_all(&dir.path().join("missing.jsonl")).unwrap().is_empty());
    }
}
