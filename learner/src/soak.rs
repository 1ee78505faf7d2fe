//! `learner soak-check`: the verdict of `deploy/soak.sh` on the samples it
//! took of a long run (one TSV line per process per sample: time, process,
//! resident memory, open file descriptors, the run's files in `/dev/shm`
//! and under `/tmp/iceoryx2`), so that the script only samples and prints.
//!
//! The first fifth of the time is warm-up. For each process, the median of
//! the last tenth of the samples after it, against the first tenth's, must
//! show resident memory grown by less than [`MAX_RSS_GROWTH_PERCENT`] and no
//! more file descriptors; the run's shared-memory and iceoryx2 files must
//! not grow either; and nothing may be left in `/dev/shm` after the stop.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The largest growth of a process's resident memory that passes (%).
pub const MAX_RSS_GROWTH_PERCENT: f64 = 5.0;
/// Fewer distinct sample times than this cannot tell a trend.
pub const MIN_SAMPLES: usize = 6;

/// One sample of one process.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Seconds since the soak started.
    pub t_s: f64,
    /// Which process (`learner`, `actor-0`, ...).
    pub process: String,
    /// Resident memory (kB).
    pub rss_kb: f64,
    /// Open file descriptors.
    pub fds: f64,
    /// The run's files in `/dev/shm` at that moment.
    pub shm_files: f64,
    /// The run's files under `/tmp/iceoryx2` at that moment.
    pub iox_files: f64,
}

/// The samples file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum SoakCheckError {
    /// I/O.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A line is not a sample.
    #[error(
        "{path}: line {line}: {message} (expected t_s, process, rss_kb, fds, shm_files, iox_files, tab-separated)"
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Reads the samples file `soak.sh` writes (a header line, then samples).
pub fn read_samples(path: &Path) -> Result<Vec<Sample>, SoakCheckError> {
    let text = std::fs::read_to_string(path).map_err(|source| SoakCheckError::Io { path: path.to_owned(), source })?;
    let mut samples = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1).filter(|(_, l)| !l.trim().is_empty()) {
        let bad = |message: String| SoakCheckError::Parse { path: path.to_owned(), line: i + 1, message };
        let cells: Vec<&str> = line.split('\t').collect();
        if cells.len() != 6 {
            return Err(bad(format!("{} fields", cells.len())));
        }
        let number = |k: usize| cells[k].parse::<f64>().map_err(|e| bad(format!("field {}: {e}", k + 1)));
        samples.push(Sample {
            t_s: number(0)?,
            process: cells[1].to_owned(),
            rss_kb: number(2)?,
            fds: number(3)?,
            shm_files: number(4)?,
            iox_files: number(5)?,
        });
    }
    Ok(samples)
}

/// The verdict: `key value` lines to print, and the failures (none: `soak ok`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SoakVerdict {
    /// The numbers, in order.
    pub lines: Vec<(String, String)>,
    /// What failed, for people.
    pub failures: Vec<String>,
}

/// The median (the mean of the middle two for an even count); 0 if empty.
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Judges `samples`, with `shm_after_stop` the run's files left in `/dev/shm` after its stop.
pub fn check(samples: &[Sample], shm_after_stop: u64) -> SoakVerdict {
    let mut out = SoakVerdict::default();
    let mut times: Vec<f64> = samples.iter().map(|s| s.t_s).collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    if times.len() < MIN_SAMPLES {
        out.failures.push(format!("too few samples ({}); run longer", times.len()));
        return out;
    }
    let warm = times[times.len() - 1] / 5.0;
    let after: Vec<f64> = times.iter().copied().filter(|t| *t >= warm).collect();
    let tenth = (after.len() / 10).max(1);
    let (head, tail) = (&after[..tenth], &after[after.len() - tenth..]);
    let in_ = |set: &[f64], t: f64| set.contains(&t);
    let mut push = |k: String, v: String| out.lines.push((k, v));
    let mut by_process: BTreeMap<&str, Vec<&Sample>> = BTreeMap::new();
    for s in samples {
        by_process.entry(&s.process).or_default().push(s);
    }
    let mut failures = Vec::new();
    let (mut growth_max, mut any) = (f64::NEG_INFINITY, false);
    for (name, ss) in &by_process {
        let pick =
            |set: &[f64], f: fn(&Sample) -> f64| median(ss.iter().filter(|s| in_(set, s.t_s)).map(|s| f(s)).collect());
        let (base, last) = (pick(head, |s| s.rss_kb), pick(tail, |s| s.rss_kb));
        let growth = if base > 0.0 { 100.0 * (last - base) / base } else { 0.0 };
        let (fd_base, fd_last) = (pick(head, |s| s.fds), pick(tail, |s| s.fds));
        let fd_max = ss.iter().filter(|s| s.t_s >= warm).map(|s| s.fds).fold(0.0, f64::max);
        push(format!("{name}_rss_kb_after_warmup"), format!("{base:.0}"));
        push(format!("{name}_rss_kb_final"), format!("{last:.0}"));
        push(format!("{name}_rss_growth_percent"), format!("{growth:.2}"));
        push(format!("{name}_fds_after_warmup"), format!("{fd_base:.0}"));
        push(format!("{name}_fds_final"), format!("{fd_last:.0}"));
        push(format!("{name}_fds_max"), format!("{fd_max:.0}"));
        if growth >= MAX_RSS_GROWTH_PERCENT {
            failures.push(format!("{name}'s resident memory grew {growth:.1} %"));
        }
        if fd_last > fd_base {
            failures.push(format!("{name}'s file descriptors grew from {fd_base:.0} to {fd_last:.0}"));
        }
        growth_max = growth_max.max(growth);
        any = true;
    }
    push("rss_growth_percent_max".into(), format!("{:.2}", if any { growth_max } else { 0.0 }));
    for (key, f) in [("shm_files", (|s: &Sample| s.shm_files) as fn(&Sample) -> f64), ("iox_files", |s| s.iox_files)] {
        let pick = |set: &[f64]| median(samples.iter().filter(|s| in_(set, s.t_s)).map(f).collect());
        let (base, last) = (pick(head), pick(tail));
        let peak = samples.iter().filter(|s| s.t_s >= warm).map(f).fold(0.0, f64::max);
        push(format!("{key}_after_warmup"), format!("{base:.0}"));
        push(format!("{key}_final"), format!("{last:.0}"));
        push(format!("{key}_max"), format!("{peak:.0}"));
        if last > base {
            failures.push(format!("{key} grew from {base:.0} to {last:.0}"));
        }
    }
    push("shm_files_after_stop".into(), shm_after_stop.to_string());
    if shm_after_stop > 0 {
        failures.push(format!("{shm_after_stop} shared-memory files left after the stop"));
    }
    push("samples".into(), times.len().to_string());
    out.failures = failures;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(rss: impl Fn(f64) -> f64, fds: impl Fn(f64) -> f64) -> Vec<Sample> {
        (0..20)
            .map(|i| {
                let t = 5.0 * f64::from(i);
                Sample {
                    t_s: t,
                    process: "learner".into(),
                    rss_kb: rss(t),
                    fds: fds(t),
                    shm_files: 9.0,
                    iox_files: 20.0,
                }
            })
            .collect()
    }

    fn value<'a>(v: &'a SoakVerdict, key: &str) -> &'a str {
        &v.lines.iter().find(|(k, _)| k == key).unwrap_or_else(|| panic!("no {key} in {:?}", v.lines)).1
    }

    #[test]
    fn a_flat_run_passes_and_its_numbers_are_the_medians_of_the_first_and_last_tenth() {
        // Warm-up (t < 19 s) climbs from 100 MB; after it, flat at 200 MB
        // but for the last sample's 204 (2 %, under the 5 % limit).
        let v = check(
            &samples(
                |t| {
                    if t < 19.0 {
                        100_000.0 + t
                    } else if t >= 95.0 {
                        204_000.0
                    } else {
                        200_000.0
                    }
                },
                |_| 30.0,
            ),
            0,
        );
        assert!(v.failures.is_empty(), "{:?}", v.failures);
        assert_eq!(value(&v, "learner_rss_kb_after_warmup"), "200000");
        // 16 samples after the warm-up: the last tenth is 1 sample.
        assert_eq!(value(&v, "learner_rss_growth_percent"), "2.00");
        assert_eq!(value(&v, "samples"), "20");
        assert_eq!(value(&v, "shm_files_after_stop"), "0");
    }

    #[test]
    fn growth_leaks_and_leftovers_are_each_named() {
        let v = check(&samples(|t| 100_000.0 + 1_000.0 * t, |t| 30.0 + t), 3);
        let all = v.failures.join("; ");
        assert!(all.contains("learner's resident memory grew"), "{all}");
        assert!(all.contains("learner's file descriptors grew"), "{all}");
        assert!(all.contains("3 shared-memory files left after the stop"), "{all}");
        let short = check(&samples(|_| 1.0, |_| 1.0)[..4], 0);
        assert_eq!(short.failures, vec!["too few samples (4); run longer".to_owned()]);
    }
}
