//! The learner binary: `learner train` and `learner bench`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use grasp_learner::distributed::{train_distributed, StopReason};
use grasp_learner::{bench, run, toy::PointReachSource};
use grasp_protocol::config::Config;
use grasp_protocol::logging::{self, LogArgs};
use grasp_protocol::transport::RunId;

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
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Source {
    /// The product: `actor run` processes of the same run id, over iceoryx2
    /// shared memory (grasp_learner::ipc). Writes DIR/summary.json at the end.
    Ipc,
    /// TEST/DEMO ONLY: an in-process 1-D point that must reach a target
    /// (grasp_learner::toy), not the grasping task.
    DemoPointReach,
}

/// How progress lines are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Progress {
    /// `iteration 12/600  env_steps 6144 ...`.
    Text,
    /// One JSON object per line.
    Json,
}

/// `verify-run` found the run directory inconsistent: exit status 1.
#[derive(Debug, thiserror::Error)]
#[error("verify-run: the run directory is inconsistent: {0}")]
struct Inconsistent(String);

/// Interrupted by SIGINT/SIGTERM: exit status 130.
#[derive(Debug, thiserror::Error)]
#[error("interrupted")]
struct Interrupted;

#[derive(Debug, Subcommand)]
enum Command {
    /// Trains with PPO, writing DIR/metrics.jsonl, DIR/checkpoints/ and DIR/plots/.
    ///
    /// With `--source ipc` (the default) the samples come from `actor run`
    /// processes started with the same `--run-id`; the learner also writes
    /// DIR/evaluations.jsonl and, at the end, DIR/summary.json, and prints
    /// one progress line per iteration on standard output. Exit status: 0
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
        /// The run's id (letters, digits, `_`, `-`), shared with its actors
        /// (`--source ipc`); it names the run's iceoryx2 files.
        #[arg(long)]
        run_id: Option<String>,
        /// Overrides `ppo.total_iterations` (the most iterations of the run).
        #[arg(long)]
        iterations: Option<u64>,
        /// Overrides `ppo.seed` (initial weights and minibatch shuffling).
        #[arg(long)]
        seed: Option<u64>,
        /// Overrides `training.target_success_rate`; above 1 the run never
        /// stops at a target (what `deploy/soak.sh` passes).
        #[arg(long)]
        target_success_rate: Option<f64>,
        /// Progress lines on standard output: `text` for people, `json` for programs.
        #[arg(long, value_enum, default_value_t = Progress::Text)]
        progress: Progress,
        /// Environments of the demo source.
        #[arg(long, default_value_t = 8)]
        demo_envs: usize,
    },
    /// Checks that a distributed run directory holds together (no gap or
    /// repeat of iterations, no batch used twice or in part, checkpoints
    /// that load and agree with the metrics) and prints `key value` lines.
    /// Exit status: 0 consistent, 1 not (the message says where), 2 bad input.
    VerifyRun {
        /// The config file the run was trained with.
        #[arg(long)]
        config: PathBuf,
        /// The run directory.
        #[arg(long)]
        run_dir: PathBuf,
        /// The `--iterations` the run was trained with, if any (checkpoints record the config with it).
        #[arg(long)]
        iterations: Option<u64>,
    },
    /// Prints the PPO speed lines (ppo_iteration_ms, ppo_samples_per_s) as JSON.
    Bench {
        /// The config file; its `[ppo]` section gives the report workload.
        #[arg(long)]
        config: PathBuf,
    },
}

fn main() -> ExitCode {
    grasp_protocol::process::restrict_new_files_to_owner();
    let cli = Cli::parse();
    logging::init(cli.log.log_format);
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => ExitCode::from(130),
        Err(e) if e.downcast_ref::<Inconsistent>().is_some() => {
            eprintln!("learner: {}", one_line(&e));
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("learner: error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

fn execute(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Train {
            config: config_path,
            run_dir,
            resume,
            resume_if_present,
            source,
            run_id,
            iterations,
            seed,
            target_success_rate,
            progress,
            demo_envs,
        } => {
            let resume = resume
                || (resume_if_present && run_dir.join("checkpoints").read_dir().is_ok_and(|mut d| d.next().is_some()));
            let mut config = Config::load(&config_path)?;
            config.ppo.total_iterations = iterations_override(iterations, config.ppo.total_iterations)?;
            if let Some(seed) = seed {
                config.ppo.seed = seed;
            }
            if let Some(rate) = target_success_rate {
                anyhow::ensure!(rate > 0.0, "--target-success-rate must be above 0, got {rate}");
                config.training.target_success_rate = rate;
            }
            if source == Source::Ipc {
                let run_id = run_id.context("--source ipc needs --run-id ID (the id its actors were given)")?;
                let run = RunId::new(&run_id)?;
                return train_ipc(&config, &config_path, &run, &run_dir, resume, progress);
            }
            let mut source = match source {
                Source::Ipc => unreachable!("handled above"),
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
        Command::VerifyRun { config, run_dir, iterations } => {
            let mut config = Config::load(&config)?;
            config.ppo.total_iterations = iterations_override(iterations, config.ppo.total_iterations)?;
            let check = grasp_learner::verify::verify_run(&run_dir, &config)
                .map_err(|e| Inconsistent(format!("{}: {e}", run_dir.display())))?;
            let value = serde_json::to_value(&check)?;
            for (key, v) in value.as_object().expect("a struct serialises to an object") {
                println!("{key} {v}");
            }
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

fn train_ipc(
    config: &Config,
    config_path: &std::path::Path,
    run: &RunId,
    run_dir: &std::path::Path,
    resume: bool,
    progress: Progress,
) -> anyhow::Result<()> {
    use std::io::Write;
    tracing::info!(run = %run, run_dir = %run_dir.display(), "waiting for actors");
    let outcome = train_distributed(config, config_path, run, run_dir, resume, |p| {
        let m = p.metrics;
        let line = match progress {
            Progress::Json => serde_json::json!({
                "event": "iteration",
                "iteration": m.iteration,
                "max_iterations": p.max_iterations,
                "policy_version": m.policy_version,
                "env_steps": m.env_steps,
                "episodes": m.charts.episodes,
                "success_rate": m.charts.success_rate,
                "return_mean": m.charts.episode_return_mean,
                "samples_per_s": m.time.samples_per_s,
                "policy_lag_mean": m.charts.policy_lag_mean,
                "policy_lag_max": m.charts.policy_lag_max,
                "eval": p.evaluation,
                "wall_s": p.wall_s,
            })
            .to_string(),
            Progress::Text => {
                let opt = |v: Option<f64>, prec: usize| v.map_or("-".to_owned(), |v| format!("{v:.prec$}"));
                let eval = p.evaluation.map_or(String::new(), |e| format!("  eval {:.2}", e.success_rate));
                format!(
                    "iteration {}/{}  env_steps {}  success {}  return {}  samples/s {:.0}  lag {:.1}  {:.0} s{eval}",
                    m.iteration,
                    p.max_iterations,
                    m.env_steps,
                    opt(m.charts.success_rate, 2),
                    opt(m.charts.episode_return_mean, 1),
                    m.time.samples_per_s,
                    m.charts.policy_lag_mean,
                    p.wall_s
                )
            }
        };
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    })
    .with_context(|| format!("training in {}", run_dir.display()));
    // The port is closed: if the actors have ended too, nothing of the run stays in /dev/shm.
    grasp_protocol::transport::cleanup::remove_run_leftovers(&config.transport, run);
    let outcome = outcome?;
    let s = &outcome.summary;
    tracing::info!(
        stop_reason = ?s.stop_reason,
        iterations = s.iterations,
        env_steps = s.env_steps,
        wall_s = s.wall_s,
        final_success_rate = s.final_eval.map(|e| e.success_rate),
        batches_used = outcome.stats.batches_used,
        batches_stale = outcome.stats.batches_stale,
        summary = %run_dir.join("summary.json").display(),
        "done"
    );
    if progress == Progress::Json {
        println!("{}", serde_json::json!({ "event": "summary", "summary": s }));
    }
    if s.stop_reason == StopReason::Interrupted {
        return Err(Interrupted.into());
    }
    Ok(())
}

/// `--iterations N` (at least 1) in place of `ppo.total_iterations`.
fn iterations_override(iterations: Option<u64>, configured: u64) -> anyhow::Result<u64> {
    match iterations {
        Some(n) => {
            anyhow::ensure!(n >= 1, "--iterations must be at least 1");
            Ok(n)
        }
        None => Ok(configured),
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
