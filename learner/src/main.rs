//! The learner binary: `learner train`, `verify-run`, `config get` and `bench`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use grasp_learner::distributed::train_distributed;
use grasp_learner::records::{RunDirPaths, StopReason};
use grasp_learner::run_dir::{run_config, RunDir, RunRecord};
use grasp_learner::{bench, run, toy::PointReachSource};
use grasp_protocol::config::{Config, Overrides};
use grasp_protocol::logging::{self, LogArgs};
use grasp_protocol::process::{ExitWithParentError, ProcessArgs};
use grasp_protocol::transport::RunId;

/// grasp's PPO learner (CPU libtorch).
#[derive(Debug, Parser)]
#[command(name = "learner", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    log: LogArgs,
    #[command(flatten)]
    process: ProcessArgs,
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

/// The soak found a leak (or too few samples): exit status 1.
#[derive(Debug, thiserror::Error)]
#[error("soak-check: {0}")]
struct SoakFailed(String);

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
        #[arg(long)]
        scaling: bool,
        /// One warm-up and one timed iteration per line: that every line
        /// runs (the test command), not a number to quote.
        #[arg(long)]
        short: bool,
    },
}

#[derive(Debug, Subcommand)]
enum ConfigCommand {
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
    },
}

fn main() -> ExitCode {
    grasp_protocol::process::restrict_new_files_to_owner();
    let cli = Cli::parse();
    logging::init(cli.log.log_format);
    if let Err(e) = cli.process.apply() {
        eprintln!("learner: {e}");
        // A gone launcher is a SIGTERM that came early.
        return ExitCode::from(if matches!(e, ExitWithParentError::ParentGone) { 130 } else { 2 });
    }
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => ExitCode::from(130),
        Err(e) if e.downcast_ref::<SoakFailed>().is_some() => ExitCode::from(1),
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
            solver_iterations,
            progress,
            demo_envs,
        } => {
            let dir = RunDir::new(&run_dir);
            let resume = resume || (resume_if_present && dir.holds_checkpoints());
            let flags = Overrides { total_iterations: iterations, seed, target_success_rate, solver_iterations };
            let (config, record) = run_config(&Config::load(&config_path)?, &config_path, &dir, resume, &flags)?;
            if source == Source::Ipc {
                let run_id = run_id.context("--source ipc needs --run-id ID (the id its actors were given)")?;
                let run = RunId::new(&run_id)?;
                return train_ipc(&config, &record, &run, &run_dir, resume, progress);
            }
            let mut source = match source {
                Source::Ipc => unreachable!("handled above"),
                Source::DemoPointReach => {
                    tracing::warn!("training on the demo point-reach source, not the grasping task");
                    PointReachSource::new(demo_envs.max(1), config.observation.preset.dim(), config.ppo.seed)
                }
            };
            let summary = run::train_until(&config, &run_dir, resume, Some(&record), &mut source, |_, m, _, _| {
                tracing::info!(
                    iteration = m.iteration,
                    return_mean = m.charts.episode_return_mean,
                    success_rate = m.charts.success_rate,
                    approx_kl = m.losses.approx_kl,
                    update_ms = m.time.update_s * 1e3,
                    "iteration"
                );
                Ok(std::ops::ControlFlow::Continue(()))
            })
            .with_context(|| format!("training in {}", run_dir.display()))?;
            tracing::info!(iterations = summary.learner.iteration, run_dir = %run_dir.display(), "done");
            Ok(())
        }
        Command::VerifyRun { config: config_path, run_dir, local_host } => {
            let dir = RunDir::new(&run_dir);
            let (config, _) =
                run_config(&Config::load(&config_path)?, &config_path, &dir, true, &Overrides::default())?;
            let check = grasp_learner::verify::verify_run(&run_dir, &config)
                .map_err(|e| Inconsistent(format!("{}: {e}", run_dir.display())))?;
            let value = serde_json::to_value(&check)?;
            for (key, v) in value.as_object().expect("a struct serialises to an object") {
                println!("{key} {v}");
            }
            if let Some(host) = local_host {
                let history = grasp_learner::metrics::read_all(&dir.metrics())?;
                let split = grasp_learner::host_split::host_split(&dir.batches(), &history, &host)?;
                for (key, v) in serde_json::to_value(&split)?.as_object().expect("a struct serialises to an object") {
                    println!("{key} {v}");
                }
            }
            Ok(())
        }
        Command::SoakCheck { samples, shm_after_stop } => {
            let verdict = grasp_learner::soak::check(&grasp_learner::soak::read_samples(&samples)?, shm_after_stop);
            for (key, value) in &verdict.lines {
                println!("{key} {value}");
            }
            if verdict.failures.is_empty() {
                println!("soak ok");
                return Ok(());
            }
            let why = verdict.failures.join("; ");
            println!("soak FAILED: {why}");
            Err(SoakFailed(why).into())
        }
        Command::RunFiles { config, run_id, remove } => {
            let config = Config::load(&config)?;
            let run = RunId::new(&run_id)?;
            let files = grasp_protocol::transport::namespace::RunFiles::of(&config.transport, &run);
            println!("shared_memory {}", files.shared_memory.len());
            println!("iceoryx2 {}", files.iceoryx2.len());
            if remove {
                println!("left {}", files.remove());
            }
            Ok(())
        }
        Command::RunProgress { run_dir } => {
            let dir = RunDir::new(&run_dir);
            let history = grasp_learner::metrics::read_all(&dir.metrics())?;
            let checkpoints = grasp_learner::checkpoint::list(&dir.checkpoints());
            println!("iterations {}", history.len());
            println!("checkpoints {}", checkpoints.len());
            println!("newest_checkpoint {}", checkpoints.last().map_or(0, |c| c.0));
            println!("finished {}", dir.summary().exists());
            Ok(())
        }
        Command::BatchesByHost { run_dir, local_host, since, until } => {
            let dir = RunDir::new(&run_dir);
            let b = grasp_learner::host_split::batches_since(&dir.batches(), &local_host, since, until)?;
            println!("last {}", b.last);
            println!("alone {}", b.alone);
            for (host, n) in &b.per_host {
                println!("{} {n}", if host.is_empty() { "unnamed" } else { host });
            }
            Ok(())
        }
        Command::Config { command: ConfigCommand::Get { key, config: config_path, run_dir } } => {
            let file = Config::load(&config_path)?;
            let config = match run_dir {
                Some(run_dir) => {
                    run_config(&file, &config_path, &RunDir::new(&run_dir), true, &Overrides::default())?.0
                }
                None => file,
            };
            let value = config.get(&key).with_context(|| {
                format!("{}: no key `{key}` (keys are dotted: `section.key`)", config_path.display())
            })?;
            match value.as_str() {
                Some(s) => println!("{s}"),
                None => println!("{value}"),
            }
            Ok(())
        }
        Command::ExportPolicy { checkpoint, output, onnx, config } => {
            let snapshot = match &config {
                // The policy must be the config's: same layout, same fingerprint.
                Some(config_path) => {
                    let config = Config::load(config_path)?;
                    let expected = config.ppo.policy_layout(config.observation.preset.dim());
                    grasp_protocol::policy::PolicySnapshot::load_expecting(&checkpoint, &expected)?
                }
                None => grasp_protocol::policy::PolicySnapshot::load(&checkpoint)?,
            };
            if let Some(output) = &output {
                snapshot.save(output)?;
            }
            if let (Some(onnx), Some(config_path)) = (&onnx, &config) {
                let control = Config::load(config_path)?.control;
                let limits = [control.max_tool_speed_y_m_s, control.max_angular_speed_rad_s];
                grasp_learner::onnx::export(&snapshot, &limits, onnx)?;
            }
            Ok(())
        }
        Command::PlotSweep { input, output } => {
            let points = grasp_learner::plots::sweep::read(&input)?;
            grasp_learner::plots::sweep::draw(&points, &output)?;
            Ok(())
        }
        Command::Bench { config, scaling, short } => {
            let config = Config::load(&config)?;
            let length = if short { bench::BenchLength::Short } else { bench::BenchLength::Full };
            let lines = if scaling { bench::scaling(&config, length)? } else { bench::run(&config, length)? };
            for line in lines {
                println!("{}", serde_json::to_string(&line)?);
            }
            Ok(())
        }
    }
}

fn train_ipc(
    config: &Config,
    record: &RunRecord,
    run: &RunId,
    run_dir: &std::path::Path,
    resume: bool,
    progress: Progress,
) -> anyhow::Result<()> {
    use std::io::Write;
    tracing::info!(run = %run, run_dir = %run_dir.display(), "waiting for actors");
    let outcome = train_distributed(config, record, run, run_dir, resume, |p| {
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
                let eval = p.evaluation.map_or(String::new(), |e| {
                    if e.episodes < p.evaluation_episodes {
                        let failed = e.episodes - e.successes();
                        format!("  eval out of reach ({failed} of {} failed, of {})", e.episodes, p.evaluation_episodes)
                    } else {
                        format!("  eval {:.2}", e.success_rate())
                    }
                });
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
    let outcome = outcome?;
    let s = &outcome.summary;
    tracing::info!(
        stop_reason = ?s.stop_reason,
        iterations = s.iterations,
        env_steps = s.env_steps,
        wall_s = s.wall_s,
        final_success_rate = s.final_eval.map(|e| e.success_rate()),
        batches_used = s.transport.batches_used,
        batches_stale = s.transport.batches_stale,
        summary = %RunDir::new(run_dir).summary().display(),
        "done"
    );
    match progress {
        Progress::Json => println!("{}", serde_json::json!({ "event": "summary", "summary": s })),
        Progress::Text => {
            let dir = RunDir::new(run_dir);
            let (plots, tensorboard, summary) = (dir.plots(), dir.tensorboard(), dir.summary());
            let paths = RunDirPaths { plots: &plots, tensorboard: &tensorboard, summary: &summary };
            let animation = dir.final_animation().exists();
            let mut out = std::io::stdout().lock();
            for line in s.closing_lines(run.as_str(), &paths, config.training.target_success_rate, animation) {
                let _ = writeln!(out, "{line}");
            }
        }
    }
    if s.stop_reason == StopReason::Interrupted {
        return Err(Interrupted.into());
    }
    Ok(())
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
