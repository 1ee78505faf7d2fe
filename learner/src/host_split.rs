//! `learner verify-run --local-host NAME`: a run's batches split by the
//! host their actor ran on, the learner's (NAME) against the others (the
//! actors that reached it through `grasp-tunnel`), so scripts read these
//! numbers from the learner rather than from `batches.jsonl`.

use std::collections::BTreeSet;
use std::path::Path;

use crate::metrics::{self, BatchesRecord, IterationMetrics, MetricsError};

/// The batches of the learner's host and of the others.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HostSplit {
    /// Batches from actors on the learner's host.
    pub local_batches: u64,
    /// Batches from actors on other hosts.
    pub remote_batches: u64,
    /// Batches that name no host (written before hosts were recorded).
    pub unnamed_host_batches: u64,
    /// The other hosts, comma-separated and sorted (`none` if none).
    pub remote_hosts: String,
    /// The actor ids of the other hosts' batches, comma-separated and sorted (`none` if none).
    pub remote_actor_ids: String,
    /// Every `actor_id@host` whose batches were used, sorted (`none` if none).
    pub actor_hosts: String,
    /// Median of the local batches' latency, from the actor's send to the
    /// learner's receive (ms; 2 decimals).
    pub local_batch_latency_ms_p50: Option<f64>,
    /// The same for the other hosts' batches (both tunnels crossed).
    pub remote_batch_latency_ms_p50: Option<f64>,
    /// Mean policy lag of the local samples (versions; 2 decimals).
    pub local_policy_lag_mean: Option<f64>,
    /// The largest policy lag of a local sample.
    pub local_policy_lag_max: Option<u64>,
    /// Mean policy lag of the other hosts' samples.
    pub remote_policy_lag_mean: Option<f64>,
    /// The largest policy lag of another host's sample.
    pub remote_policy_lag_max: Option<u64>,
    /// The other hosts' batches used per second of the learner's iteration
    /// time (collect + update + publish, summed over `metrics.jsonl`).
    pub remote_batches_per_s: Option<f64>,
}

/// Splits the run's batches (`batches`: its `batches.jsonl`, `history`: its
/// `metrics.jsonl`) between `local_host` and the others.
pub fn host_split(batches: &Path, history: &[IterationMetrics], local_host: &str) -> Result<HostSplit, MetricsError> {
    let records: Vec<BatchesRecord> = metrics::read_lines(batches)?;
    let (mut local, mut remote) = (Vec::new(), Vec::new());
    let mut unnamed = 0u64;
    let (mut remote_hosts, mut remote_ids, mut actor_hosts) = (BTreeSet::new(), BTreeSet::new(), BTreeSet::new());
    for b in records.iter().flat_map(|r| &r.batches) {
        if b.host.is_empty() {
            unnamed += 1;
            continue;
        }
        actor_hosts.insert(format!("{}@{}", b.actor_id, b.host));
        if b.host == local_host {
            local.push(b.latency_ms);
        } else {
            remote.push(b.latency_ms);
            remote_hosts.insert(b.host.clone());
            remote_ids.insert(b.actor_id);
        }
    }
    let lag = |is_local: bool| {
        let (mut samples, mut lag_sum, mut lag_max) = (0u64, 0.0f64, 0u64);
        for (host, h) in records.iter().flat_map(|r| &r.hosts) {
            if !host.is_empty() && (host == local_host) == is_local {
                samples += h.samples;
                lag_sum += h.policy_lag_mean * h.samples as f64;
                lag_max = lag_max.max(h.policy_lag_max);
            }
        }
        (samples > 0).then(|| (round2(lag_sum / samples as f64), lag_max))
    };
    let (local_lag, remote_lag) = (lag(true), lag(false));
    let seconds: f64 = history.iter().map(|m| m.time.iteration_s).sum();
    Ok(HostSplit {
        local_batches: local.len() as u64,
        remote_batches: remote.len() as u64,
        unnamed_host_batches: unnamed,
        remote_hosts: list(remote_hosts),
        remote_actor_ids: list(remote_ids),
        actor_hosts: list(actor_hosts),
        local_batch_latency_ms_p50: median(&mut local).map(round2),
        remote_batch_latency_ms_p50: median(&mut remote).map(round2),
        local_policy_lag_mean: local_lag.map(|l| l.0),
        local_policy_lag_max: local_lag.map(|l| l.1),
        remote_policy_lag_mean: remote_lag.map(|l| l.0),
        remote_policy_lag_max: remote_lag.map(|l| l.1),
        remote_batches_per_s: (seconds > 0.0).then(|| round2(remote.len() as f64 / seconds)),
    })
}

/// A live run's batches per host over iterations `(since, until]`, for a
/// script that waits for a host's batches (`learner batches-by-host`);
/// a line still being written is not read yet.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HostBatchesSince {
    /// The newest iteration recorded so far (0 before the first).
    pub last: u64,
    /// Iterations in the window trained on the local host's batches alone.
    pub alone: u64,
    /// Batches in the window per host (`""` for batches that name none).
    pub per_host: std::collections::BTreeMap<String, u64>,
}

/// The batches of `batches.jsonl` (`batches`) in iterations `(since,
/// until]` (`until` none: to the newest), per host; `alone` counts the
/// window's iterations whose batches all came from `local_host`.
pub fn batches_since(
    batches: &Path,
    local_host: &str,
    since: u64,
    until: Option<u64>,
) -> Result<HostBatchesSince, MetricsError> {
    let records: Vec<BatchesRecord> = metrics::read_lines(batches)?;
    let mut out = HostBatchesSince { last: 0, alone: 0, per_host: Default::default() };
    for r in &records {
        out.last = out.last.max(r.iteration);
        if r.iteration <= since || until.is_some_and(|u| r.iteration > u) {
            continue;
        }
        if !r.batches.is_empty() && r.batches.iter().all(|b| b.host == local_host) {
            out.alone += 1;
        }
        for b in &r.batches {
            *out.per_host.entry(b.host.clone()).or_default() += 1;
        }
    }
    Ok(out)
}

fn list<T: std::fmt::Display>(items: BTreeSet<T>) -> String {
    if items.is_empty() {
        return "none".into();
    }
    items.iter().map(T::to_string).collect::<Vec<_>>().join(",")
}

/// The median (the mean of the middle two for an even count).
fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 { values[n / 2] } else { (values[n / 2 - 1] + values[n / 2]) / 2.0 })
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

    #[test]
    fn lists_are_sorted_and_say_none_when_empty() {
        assert_eq!(list(BTreeSet::<u32>::new()), "none");
        assert_eq!(list([3u32, 1, 2].into_iter().collect()), "1,2,3");
    }
}
