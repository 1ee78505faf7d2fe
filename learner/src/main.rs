//! The learner binary: `learner train` and `learner bench`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use grasp_learner::{bench, run, toy::PointReachSource};
use grasp_protocol::config::Config;
use grasp_protocol::logging::{self, LogArgs};

/// grasp's PPO learner (CPU libtorch).
#[derive(Debug, Parser)]
#[command(name = "learner", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    log: LogArgs,
}

/// Where `train` gets its samples.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Source {
    /// TEST/DEMO ONLY: an in-process 1-D point that must reach a target
    /// (grasp_learner::toy), not the grasping task. The actors' source over
    /// iceoryx2 arrives with the distributed-training issue.
    DemoPointReach,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Trains with PPO, writing DIR/metrics.jsonl, DIR/checkpoints/ and DIR/plots/.
    ///
    /// The only data source so far is `--source demo-point-reach`, an
    /// in-process toy for tests and demos (not the grasping task); the
    /// actors' source arrives with the distributed-training issue.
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
        /// Where samples come from (see above).
        #[arg(long, value_enum)]
        source: Source,
        /// Environments of the demo source.
        #[arg(long, default_value_t = 8)]
        demo_envs: usize,
    },
    /// Prints the PPO speed lines (ppo_iteration_ms, ppo_samples_per_s) as JSON.
    Bench {
        /// The config file; its `[ppo]` section gives the report workload.
        #[arg(long)]
        config: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    logging::init(cli.log.log_format);
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("learner: error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

fn execute(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Train { config, run_dir, resume, source, demo_envs } => {
            let config = Config::load(&config)?;
            let mut source = match source {
                Source::DemoPointReach => {
                    tracing::warn!("training on the demo point-reach source, not the grasping task");
                    PointReachSource::new(demo_envs.max(1), config.observation.preset.dim(), config.ppo.seed)
                }
            };
            let summary = run::train(&config, &run_dir, resume, &mut source, |m| {
                tracing::info!(
                    iteration = m.iteration,
                    return_mean = m.charts.episode_return_mean,
                    success_rate = m.charts.success_rate,
                    approx_kl = m.losses.approx_kl,
                    update_ms = m.time.update_s * 1e3,
                    "iteration"
                );
            })
            .with_context(|| format!("training in {}", run_dir.display()))?;
            tracing::info!(iterations = summary.learner.iteration, run_dir = %run_dir.display(), "done");
            Ok(())
        }
        Command::Bench { config } => {
            let config = Config::load(&config)?;
            for line in bench::run(&config)? {
                println!("{}", serde_json::to_string(&line)?);
            }
            Ok(())
        }
    }
}

/// The error and its causes on one line, each cause once (library errors
/// already quote their source in their message).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}
