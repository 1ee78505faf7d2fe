//! The learner binary: `learner train`, `verify-run`, `config get`, `bench` and the
//! rest of `cli.rs`'s subcommands, run here.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use grasp_learner::distributed::train_distributed;
use grasp_learner::records::{RunDirPaths, StopReason};
use grasp_learner::run_dir::{run_config, RunDir, RunRecord};
use grasp_learner::{bench, run, toy::PointReachSource};
use grasp_protocol::config::{Config, Overrides};
use grasp_protocol::logging;
use grasp_protocol::process::ExitWithParentError;
use grasp_protocol::transport::RunId;

mod cli;
use cli::{Cli, Command, ConfigCommand, Progress, Source};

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
            set,
            progress,
            demo_envs,
        } => {
            let dir = RunDir::new(&run_dir);
            let resume = resume || (resume_if_present && dir.holds_checkpoints());
            let flags = Overrides {
                total_iterations: iterations,
                seed,
                target_success_rate,
                solver_iterations,
                arm: None,
                set,
            };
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
        Command::Config { command: ConfigCommand::Get { key, config: config_path, run_dir, set } } => {
            let file = Config::load(&config_path)?;
            let config = match run_dir {
                Some(run_dir) => {
                    run_config(&file, &config_path, &RunDir::new(&run_dir), true, &Overrides::default())?.0
                }
                None => file,
            };
            let config = config.with_overrides(&Overrides { set, ..Overrides::default() })?;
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
        Command::Bench { config, scaling, update_bound, set, short } => {
            let config = Config::load(&config)?.with_overrides(&Overrides { set, ..Overrides::default() })?;
            let length = if short { bench::BenchLength::Short } else { bench::BenchLength::Full };
            let lines = if scaling {
                bench::scaling(&config, length)?
            } else if update_bound {
                vec![bench::update_bound(&config, length)?]
            } else {
                bench::run(&config, length)?
            };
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
                "stop_check": p.stop_check,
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
                let check = p.stop_check.map_or(String::new(), |c| format!("  {}", c.phrase()));
                format!(
                    "iteration {}/{}  env_steps {}  success {}  return {}  samples/s {:.0}  lag {:.1}  {:.0} s{eval}{check}",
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
