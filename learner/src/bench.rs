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
//! Samples come from the in-process point source (not timed). Threads:
//! `ppo.torch_threads`.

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

/// Median seconds of `iterations` timed `train_on` calls under `config`.
pub fn median_update_s(config: &Config, iterations: usize) -> Result<f64, IterationError> {
    set_torch_threads(config);
    let mut learner = Learner::new(config);
    let mut source = PointReachSource::new(ENVS, config.observation.preset.dim(), config.ppo.seed);
    let samples = config.ppo.samples_per_iteration as usize;
    let mut times = Vec::with_capacity(iterations);
    for i in 0..WARMUP_ITERATIONS + iterations {
        source.publish_policy(&learner.snapshot())?;
        let batch = source.collect(samples)?;
        let start = Instant::now();
        learner.train_on(&batch)?;
        if i >= WARMUP_ITERATIONS {
            times.push(start.elapsed().as_secs_f64());
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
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

/// Both lines.
pub fn run(config: &Config) -> Result<Vec<BenchLine>, IterationError> {
    let report = median_update_s(config, REPORT_ITERATIONS)?;
    let large = median_update_s(&large_config(config), LARGE_ITERATIONS)?;
    Ok(vec![
        BenchLine { name: "ppo_iteration_ms", value: report * 1e3, unit: "ms" },
        BenchLine { name: "ppo_samples_per_s", value: LARGE_SAMPLES as f64 / large, unit: "samples/s" },
    ])
}
