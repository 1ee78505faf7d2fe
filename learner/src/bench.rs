//! `learner bench`: the PPO update's speed, as `deploy/bench.sh` reports it.
//!
//! - `ppo_iteration_ms`: the learner's side of one iteration (normalisation,
//!   values, reward scaling, GAE, the PPO update of both networks) with the
//!   config's `[ppo]` as it is; for `report.toml` that is the report's
//!   setting: 1-5-2 policy and 1-5-1 value, 256 samples, 10 epochs,
//!   minibatch 64. Median over iterations.
//! - `ppo_samples_per_s`: the same with the larger workload the issue names:
//!   64 × 64 hidden layers in both networks, 16-entry observations (the
//!   `full` preset), 4096 samples, 10 epochs, minibatch 256; samples / median
//!   iteration time.
//!
//! - `learner bench --scaling` (`deploy/bench.sh` group `scale`): the update
//!   time per iteration (`ppo_update_ms_<N>_samples_<T>_threads`) with the
//!   config's `[ppo]` (for robust.toml: 128 × 128, minibatch 512, 10 epochs)
//!   at N = 1,024, 4,096 and 16,384 samples and T = 1 and 2 libtorch
//!   threads ([`SCALING`]).
//!
//! - `learner bench --update-bound` (`deploy/bench.sh` group `replay`):
//!   `learner_update_bound_samples_per_s`, the config's samples per
//!   iteration / the median time of its update alone (normalisation,
//!   values, GAE or V-trace, the PPO epochs): what a learner fed by a
//!   perfect transport would consume, the bound `replay_samples_per_s_<N>_actors`
//!   is measured against ([`update_bound`]).
//!
//! Samples come from the in-process point source (not timed). Threads:
//! `ppo.torch_threads`, except in the scaling lines.

use std::time::Instant;

use grasp_protocol::config::{Config, ObservationPreset};

use crate::rollout::RolloutSource;
use crate::toy::PointReachSource;
use crate::trainer::{set_torch_threads, IterationError, Learner};

/// Iterations run before timing starts.
pub const WARMUP_ITERATIONS: usize = 3;
/// Timed iterations of the report workload.
pub const REPORT_ITERATIONS: usize = 30;
/// Timed iterations of the large workload.
pub const LARGE_ITERATIONS: usize = 8;
/// The large workload's hidden sizes (both networks).
pub const LARGE_HIDDEN: [u64; 2] = [64, 64];
/// The large workload's samples per iteration.
pub const LARGE_SAMPLES: u64 = 4096;
/// The large workload's minibatch.
pub const LARGE_MINIBATCH: u64 = 256;
/// The large workload's epochs.
pub const LARGE_EPOCHS: u64 = 10;
/// The scaling lines: (name, samples per iteration, libtorch threads, timed iterations).
pub const SCALING: [(&str, u64, u64, usize); 6] = [
    ("ppo_update_ms_1024_samples_1_threads", 1024, 1, 12),
    ("ppo_update_ms_1024_samples_2_threads", 1024, 2, 12),
    ("ppo_update_ms_4096_samples_1_threads", 4096, 1, 8),
    ("ppo_update_ms_4096_samples_2_threads", 4096, 2, 8),
    ("ppo_update_ms_16384_samples_1_threads", 16384, 1, 5),
    ("ppo_update_ms_16384_samples_2_threads", 16384, 2, 5),
];
/// How long the benchmark runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchLength {
    /// The counts above: the numbers to quote.
    Full,
    /// One warm-up and one timed iteration per line (`--short`, the test
    /// command's): that every line runs, not a number to quote.
    Short,
}

impl BenchLength {
    /// Iterations run before timing starts.
    fn warmup(self) -> usize {
        match self {
            Self::Full => WARMUP_ITERATIONS,
            Self::Short => 1,
        }
    }

    /// Timed iterations of a line whose full count is `full`.
    fn timed(self, full: usize) -> usize {
        match self {
            Self::Full => full,
            Self::Short => 1,
        }
    }
}

/// Environments of the point source.
const ENVS: usize = 8;

/// One line of bench output.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchLine {
    /// `ppo_iteration_ms` or `ppo_samples_per_s`.
    pub name: &'static str,
    /// The number.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
}

/// CPU time of the calling thread (s): with `torch_threads = 1` libtorch
/// computes on this thread, so this is the update's cost without the time
/// other processes took the core away.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    } else {
        f64::NAN
    }
}

/// Medians of `iterations` timed `train_on` calls under `config`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateTiming {
    /// Median wall-clock time (s): what the bench lines report.
    pub wall_s: f64,
    /// Median CPU time of the learner's thread (s): a diagnostic for loaded machines.
    pub thread_cpu_s: f64,
}

/// Times `iterations` `train_on` calls under `config` (after `warmup` untimed ones).
pub fn median_update_s(config: &Config, warmup: usize, iterations: usize) -> Result<UpdateTiming, IterationError> {
    set_torch_threads(config);
    let mut learner = Learner::new(config);
    let mut source = PointReachSource::new(ENVS, config.observation.preset.dim(), config.ppo.seed);
    let samples = config.ppo.samples_per_iteration as usize;
    let mut wall = Vec::with_capacity(iterations);
    let mut cpu = Vec::with_capacity(iterations);
    for i in 0..warmup + iterations {
        source.publish_policy(&learner.snapshot())?;
        let batch = source.collect(samples)?;
        let (start, start_cpu) = (Instant::now(), thread_cpu_s());
        learner.train_on(&batch, &mut || {})?;
        if i >= warmup {
            wall.push(start.elapsed().as_secs_f64());
            cpu.push(thread_cpu_s() - start_cpu);
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok(UpdateTiming { wall_s: median(wall), thread_cpu_s: median(cpu) })
}

/// The large workload: `config` with the sizes above.
pub fn large_config(config: &Config) -> Config {
    let mut c = config.clone();
    c.observation.preset = ObservationPreset::Full;
    c.ppo.policy_network.hidden_sizes = LARGE_HIDDEN.to_vec();
    c.ppo.value_network.hidden_sizes = LARGE_HIDDEN.to_vec();
    c.ppo.samples_per_iteration = LARGE_SAMPLES;
    c.ppo.minibatch_size = LARGE_MINIBATCH;
    c.ppo.epochs_per_iteration = LARGE_EPOCHS;
    c
}

/// The scaling lines of [`SCALING`], each the median update time (ms) of
/// `config` with that many samples and threads; the thread CPU time goes to
/// the log (with 2 threads it covers only the calling one).
pub fn scaling(config: &Config, length: BenchLength) -> Result<Vec<BenchLine>, IterationError> {
    let mut lines = Vec::with_capacity(SCALING.len());
    for (name, samples, threads, iterations) in SCALING {
        let mut c = config.clone();
        c.ppo.samples_per_iteration = samples;
        c.ppo.torch_threads = threads;
        let t = median_update_s(&c, length.warmup(), length.timed(iterations))?;
        tracing::info!(name, wall_ms = t.wall_s * 1e3, thread_cpu_ms = t.thread_cpu_s * 1e3, "update scaling");
        lines.push(BenchLine { name, value: t.wall_s * 1e3, unit: "ms" });
    }
    Ok(lines)
}

/// Timed iterations of the update-bound line.
pub const UPDATE_BOUND_ITERATIONS: usize = 5;

/// `learner_update_bound_samples_per_s` of `config` as it is.
pub fn update_bound(config: &Config, length: BenchLength) -> Result<BenchLine, IterationError> {
    let t = median_update_s(config, length.warmup(), length.timed(UPDATE_BOUND_ITERATIONS))?;
    let samples = config.ppo.samples_per_iteration as f64;
    tracing::info!(samples, wall_ms = t.wall_s * 1e3, thread_cpu_ms = t.thread_cpu_s * 1e3, "update bound");
    Ok(BenchLine { name: "learner_update_bound_samples_per_s", value: samples / t.wall_s, unit: "samples/s" })
}

/// Both lines.
pub fn run(config: &Config, length: BenchLength) -> Result<Vec<BenchLine>, IterationError> {
    let report = median_update_s(config, length.warmup(), length.timed(REPORT_ITERATIONS))?;
    tracing::info!(wall_ms = report.wall_s * 1e3, thread_cpu_ms = report.thread_cpu_s * 1e3, "report workload");
    let large = median_update_s(&large_config(config), length.warmup(), length.timed(LARGE_ITERATIONS))?;
    tracing::info!(wall_ms = large.wall_s * 1e3, thread_cpu_ms = large.thread_cpu_s * 1e3, "large workload");
    Ok(vec![
        BenchLine { name: "ppo_iteration_ms", value: report.wall_s * 1e3, unit: "ms" },
        BenchLine { name: "ppo_samples_per_s", value: LARGE_SAMPLES as f64 / large.wall_s, unit: "samples/s" },
    ])
}
