//! The `learner` binary's command line (clap): its subcommands and their
//! flags, parsed in `main.rs`, which runs them. Part of the binary, not of
//! the `grasp_learner` library.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use grasp_protocol::logging::LogArgs;
use grasp_protocol::process::ProcessArgs;

/// grasp's PPO learner (CPU libtorch).
#[derive(Debug, Parser)]
#[command(name = "learner", version)]
pub(crate) struct Cli {
    /// What to run.
    #[command(subcommand)]
    pub(crate) command: Command,
    /// `--log-format`.
    #[command(flatten)]
    pub(crate) log: LogArgs,
    /// `--exit-with-parent`.
    #[command(flatten)]
    pub(crate) process: ProcessArgs,
}

/// Where `train` gets its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Source {
    /// The product: `actor run` processes of the same run id, over iceoryx2
    /// shared memory (grasp_learner::ipc). Writes DIR/summary.json at the end.
    Ipc,
    /// TEST/DEMO ONLY: an in-process 1-D point that must reach a target
    /// (grasp_learner::toy), not the grasping task.
    DemoPointReach,
}

/// How progress lines are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Progress {
    /// `iteration 12/600  env_steps 6144 ...`.
    Text,
    /// One JSON object per line.
    Json,
}

/// `learner`'s subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Trains with PPO, writing DIR/metrics.jsonl, DIR/checkpoints/ and DIR/plots/.
    ///
    /// With `--source ipc` (the default) the samples come from `actor run`
    /// processes started with the same `--run-id`; the learner also writes
    /// DIR/evaluations.jsonl and, at the end, DIR/summary.json and
    /// DIR/plots/final.gif (one final-evaluation episode drawn by an actor),
    /// and prints one progress line per iteration on standard output. Exit status: 0
    /// done, 130 interrupted (SIGINT/SIGTERM), 2 error.
    Train {
        /// The config file (e.g. assets/config/report.toml).
        #[arg(long)]
        config: PathBuf,
        /// The run directory (created if missing).
        #[arg(long)]
        run_dir: PathBuf,
        /// Continue from the newest checkpoint in the run directory.
        #[arg(long)]
        resume: bool,
        /// Resume if the run directory already holds a run, else start fresh
        /// (for a service manager restarting a crashed learner).
        #[arg(long, conflicts_with = "resume")]
        resume_if_present: bool,
        /// Where samples come from (see above).
        #[arg(long, value_enum, default_value_t = Source::Ipc)]
        source: Source,
        /// The run's id (letters, digits, `-`), shared with its actors
        /// (`--source ipc`); it names the run's iceoryx2 files.
        #[arg(long)]
        run_id: Option<String>,
        /// Overrides `ppo.total_iterations` (the most iterations of the run).
        /// Overrides are checked like the file's values and recorded in
        /// DIR/run.json: `--resume` and `verify-run` apply them again (flags
        /// given with `--resume` replace the recorded ones).
        #[arg(long)]
        iterations: Option<u64>,
        /// Overrides `ppo.seed` (initial weights and minibatch shuffling) and
        /// `training.actor_seed` (give the actors the same `--seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Overrides `training.target_success_rate`; above 1 the run never
        /// stops at a target (what `deploy/soak.sh` passes).
        #[arg(long)]
        target_success_rate: Option<f64>,
        /// Overrides `physics.solver_iterations`, recorded with the run (the
        /// actors step the physics: give them the same `--solver-iterations`).
        #[arg(long)]
        solver_iterations: Option<u32>,
        /// `KEY=VALUE` (repeatable): replaces the config's value at the dotted
        /// KEY by the TOML VALUE (`transport.max_actors=128`,
        /// `ppo.off_policy_correction='"vtrace"'`), recorded with the run;
        /// the actors need the same settings.
        #[arg(long, value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Progress lines on standard output: `text` for people, `json` for programs.
        #[arg(long, value_enum, default_value_t = Progress::Text)]
        progress: Progress,
        /// Environments of the demo source.
        #[arg(long, default_value_t = 8)]
        demo_envs: usize,
    },
    /// Checks that a distributed run directory holds together (no gap or
    /// repeat of iterations, no batch used twice or in part, checkpoints
    /// that load and agree with the metrics) and prints `key value` lines,
    /// with the run's stop reason, final success rate and resumes. The
    /// overrides the run was trained with come from DIR/run.json.
    /// With --local-host NAME, also the batches split between the
    /// learner's host NAME and the others (actors across `grasp-tunnel`):
    /// `local_batches`, `remote_batches`, their latency p50 and policy lag,
    /// `remote_hosts`, `remote_actor_ids`, `actor_hosts`, `remote_batches_per_s`.
    /// Exit status: 0 consistent, 1 not (the message says where), 2 bad input.
    VerifyRun {
        /// The config file the run was trained with.
        #[arg(long)]
        config: PathBuf,
        /// The run directory.
        #[arg(long)]
        run_dir: PathBuf,
        /// The host name the learner's own actors' batches carry.
        #[arg(long, value_name = "NAME")]
        local_host: Option<String>,
    },
    /// The run's files in /dev/shm and under /tmp/iceoryx2, by the
    /// protocol's own naming rule: prints `shared_memory N` and
    /// `iceoryx2 N`; with `--remove` (once every process of the run ended)
    /// removes them and prints `left N`, those that could not be removed.
    RunFiles {
        /// The run's config file (its transport.iceoryx2_prefix).
        #[arg(long)]
        config: PathBuf,
        /// The run id.
        #[arg(long)]
        run_id: String,
        /// Remove them.
        #[arg(long)]
        remove: bool,
    },
    /// A live (or ended) run's progress, for scripts that act at an
    /// iteration: prints `iterations N` (complete lines of metrics.jsonl),
    /// `checkpoints N` (complete checkpoints on disk), `newest_checkpoint N`
    /// (0 if none) and `finished true|false` (summary.json written).
    RunProgress {
        /// The run directory.
        #[arg(long)]
        run_dir: PathBuf,
    },
    /// A live (or ended) run's batches per host over iterations (SINCE,
    /// UNTIL], for scripts that wait on a host: prints `last N` (the newest
    /// iteration recorded), `alone N` (the window's iterations trained on
    /// the local host's batches only) and one `HOST N` line per host.
    BatchesByHost {
        /// The run directory.
        #[arg(long)]
        run_dir: PathBuf,
        /// The learner's own host (what its actors' batches name).
        #[arg(long, value_name = "NAME")]
        local_host: String,
        /// Count iterations after this one.
        #[arg(long, default_value_t = 0)]
        since: u64,
        /// Up to and including this iteration (default: the newest).
        #[arg(long)]
        until: Option<u64>,
    },
    /// Config files, read for scripts.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
    /// Writes the policy part of a checkpoint (network weights, log-std,
    /// observation normaliser; no optimiser state) to a file that
    /// `actor eval --policy` loads, as the files in assets/policies/ are
    /// made; with --onnx, also (or only) the deterministic policy as an ONNX
    /// model: raw observation in, the action the actor applies out
    /// (normaliser folded in, clipped to the config's `[control]` limits).
    #[command(group = clap::ArgGroup::new("what").required(true).multiple(true).args(["output", "onnx"]))]
    ExportPolicy {
        /// A checkpoint, `RUN_DIR/checkpoints/iteration-*.safetensors`, or
        /// a policy file (assets/policies/*.safetensors).
        #[arg(long)]
        checkpoint: PathBuf,
        /// The policy file to write.
        #[arg(long)]
        output: Option<PathBuf>,
        /// The ONNX model to write (needs --config: its action limits).
        #[arg(long, requires = "config")]
        onnx: Option<PathBuf>,
        /// The config the policy was trained with (`[control]`'s action
        /// limits; its policy layout must be the policy's).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Draws a sweep's JSON lines (`actor sweep`, collected by
    /// `deploy/sweep.sh`, one knob per file) as a PNG: success rate, the
    /// tool's progress along the path before lift-off, and the peak angular
    /// speed against the knob (μ, the acceleration limit or the delay).
    PlotSweep {
        /// The JSON lines.
        #[arg(long)]
        input: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        output: PathBuf,
    },
    /// The verdict of `deploy/soak.sh` on its samples (grasp_learner::soak):
    /// `key value` lines, then `soak ok`, or `soak FAILED: why` and exit
    /// status 1.
    SoakCheck {
        /// The samples (`DIR/soak.tsv`).
        #[arg(long)]
        samples: PathBuf,
        /// The run's files left in /dev/shm after its stop.
        #[arg(long)]
        shm_after_stop: u64,
    },
    /// Prints the PPO speed lines (ppo_iteration_ms, ppo_samples_per_s) as JSON.
    Bench {
        /// The config file; its `[ppo]` section gives the report workload.
        #[arg(long)]
        config: PathBuf,
        /// Prints the update-scaling lines instead
        /// (`ppo_update_ms_<N>_samples_<T>_threads`, grasp_learner::bench::SCALING).
        #[arg(long, conflicts_with = "update_bound")]
        scaling: bool,
        /// Prints `learner_update_bound_samples_per_s` instead: the
        /// config's update alone, the bound of a perfect transport.
        #[arg(long)]
        update_bound: bool,
        /// `KEY=VALUE` (repeatable), as `learner train --set`.
        #[arg(long, value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// One warm-up and one timed iteration per line: that every line
        /// runs (the test command), not a number to quote.
        #[arg(long)]
        short: bool,
    },
}

/// `learner config`'s subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum ConfigCommand {
    /// Prints the value at a dotted key (`transport.iceoryx2_prefix`):
    /// strings bare, other values as TOML. Exit status 2 if the file is
    /// invalid or has no such key.
    Get {
        /// The dotted key.
        key: String,
        /// The config file.
        #[arg(long)]
        config: PathBuf,
        /// A run directory: apply the overrides recorded in its run.json.
        #[arg(long)]
        run_dir: Option<PathBuf>,
        /// `KEY=VALUE` (repeatable), as `learner train --set`: applied after those.
        #[arg(long, value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}
