//! `actor`: runs episodes of the picking task.
//!
//! - `actor eval --config FILE --policy scripted|zero|random|WEIGHTS_FILE --episodes N --seed S [--trace FILE]
//!   [--render FILE.gif]` prints one JSON object: episodes, successes, success_rate, mean_return, mean_length, the
//!   sums they come from and how the episodes ended (`grasp_protocol::evaluation::EvaluationTotals`), and
//!   `joint_peaks`: the largest joint speeds and accelerations of any physics step, beside the URDF's speed limits
//!   (and, for `physics.arm = "velocity"`, the largest torques the motion needed and the steps past the effort limits),
//!   and `tool_path`: how far the tool point strayed from the planned path (RMS and largest, m, over every control
//!   step; `grasp_actor::eval::PathErrorGatherer`);
//!   `--render` draws the episodes, one after another, as an animated GIF (`grasp_actor::render`).
//! - `actor ceiling --config FILE --out VERDICTS.jsonl [--try-policy FILE]... [--judge FILE] [--tries N]` searches
//!   each draw of the final evaluation for a controller that picks it and prints the ceiling and its table by
//!   slice of the drawn ranges (`grasp_actor::ceiling`).
//! - `actor bench --config FILE [--seconds S] [--hold-state FILE.json]` prints the simulation's benchmark
//!   lines; `--hold-state` also writes the state they are measured in (`grasp_actor::bench::HoldState`).
//! - `actor sweep --config FILE --policy P --label L --friction LIST | --joint-acceleration-limit LIST |
//!   --action-delay LIST [--episodes N] [--seed S] [--fixed-scene]` prints one JSON line per value of the knob
//!   (`grasp_protocol::sweep::SweepPoint`; `grasp_actor::sweep`).
//! - `actor run --config FILE --run-id ID --actor-id N [--seed S] [--log-format json]`
//!   joins training run ID as actor N (see `grasp_actor::run`), and prints
//!   a JSON report when it ends.
//!
//! The flags are defined in `cli.rs`. Every command takes `--log-format text|json` and `--exit-with-parent`
//! (SIGTERM when the launcher ends; `grasp_protocol::process`).
//!
//! Exit status: 0 on success (for `run`: stopped by the learner or by
//! SIGINT/SIGTERM), 3 for `run` when the learner was gone for
//! `training.learner_gone_timeout_s`, 2 on bad input (command line, config,
//! files), 1 otherwise.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;

use grasp_actor::ceiling::{search, slices, CeilingError, NamedPolicy};
use grasp_actor::env::{EnvError, Environment};
use grasp_actor::eval::{evaluate_observed, EpisodeObserver, PathErrorGatherer, PeakGatherer};
use grasp_actor::policy::{LearnedPolicy, Policy, RandomPolicy, ScriptedPolicy, ZeroPolicy};
use grasp_actor::recording::RecordingError;
use grasp_actor::render::Recorder;
use grasp_actor::run::{ActorReport, ActorRunError, ActorSettings, RunEnd};
use grasp_actor::trace::TraceWriter;
use grasp_protocol::config::{Config, Overrides};
use grasp_protocol::evaluation::EvaluationRequest;
use grasp_protocol::logging;
use grasp_protocol::process::ExitWithParentError;
use grasp_protocol::seeds::SeedSet;
use grasp_protocol::sweep::Knob;
use grasp_protocol::transport::{ConnectError, HostName, RunId};

mod cli;
use cli::{Cli, Command, JoinArgs};

/// Bad input: reported with exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct BadInput(String);

fn main() -> ExitCode {
    grasp_protocol::process::restrict_new_files_to_owner();
    let cli = Cli::parse();
    logging::init(cli.log.log_format);
    if let Err(e) = cli.process.apply() {
        eprintln!("actor: {e}");
        // A gone launcher is a SIGTERM that came early: status 0, as for SIGTERM.
        return ExitCode::from(if matches!(e, ExitWithParentError::ParentGone) { 0 } else { 2 });
    }
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let bad_input = e.downcast_ref::<BadInput>().is_some();
            if e.downcast_ref::<LearnerGone>().is_some() {
                eprintln!("actor: {e:#}");
                return ExitCode::from(3);
            }
            eprintln!("actor: error: {e:#}");
            ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}

/// `actor run` ended because no learner was connected: exit status 3.
#[derive(Debug, thiserror::Error)]
#[error("no learner was connected for training.learner_gone_timeout_s = {0} s; exiting (status 3)")]
struct LearnerGone(f64);

/// The environment of `config`; ranges of `[randomisation]` that do not
/// suit the robot are bad input (exit 2), naming the key.
fn build_environment(config: &Config, path: &std::path::Path) -> anyhow::Result<Environment> {
    Environment::new(config).map_err(|e| match e {
        EnvError::Range(range) => BadInput(format!("{}: {range}", path.display())).into(),
        e => anyhow::Error::from(e).context("building the environment"),
    })
}

fn load_config(path: &std::path::Path) -> anyhow::Result<Config> {
    Config::load(path).map_err(|e| BadInput(e.to_string()).into())
}

fn make_policy(name: &str, config: &Config) -> anyhow::Result<Box<dyn Policy>> {
    Ok(match name {
        "zero" => Box::new(ZeroPolicy),
        "random" => {
            Box::new(RandomPolicy::new(config.control.max_tool_speed_y_m_s, config.control.max_angular_speed_rad_s))
        }
        "scripted" => Box::new(ScriptedPolicy::new(&config.scripted, config.physics.control_period_s)),
        path => {
            let learned = LearnedPolicy::load(std::path::Path::new(path), config).map_err(|e| {
                BadInput(format!(
                    "{e} (--policy takes scripted, zero, random, or a weights file written by the learner)"
                ))
            })?;
            tracing::info!(path, policy_version = learned.policy_version(), "loaded a learned policy");
            Box::new(learned)
        }
    })
}

/// Creates (or truncates) the `--render` file; one that cannot be created
/// is bad input (exit 2), naming the path.
fn create_render_file(path: &Path) -> anyhow::Result<std::fs::File> {
    std::fs::File::create(path).map_err(|e| {
        BadInput(format!(
            "{}: cannot create the --render file: {e} (does its folder exist, and may this user write there?)",
            path.display()
        ))
        .into()
    })
}

/// Draws the recorded episodes and writes the GIF into `file` (at `path`).
fn write_render(path: &Path, mut file: std::fs::File, recorder: Recorder, config: &Config) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let animation = recorder.into_recording().render(&config.render, config.physics.control_period_s)?;
    file.write_all(&animation.gif).with_context(|| format!("{}: cannot write the animation", path.display()))?;
    file.sync_all().with_context(|| format!("{}: cannot write the animation", path.display()))?;
    tracing::info!(
        path = %path.display(),
        episodes = animation.episodes,
        frames = animation.frames,
        bytes = animation.gif.len(),
        render_s = started.elapsed().as_secs_f64(),
        "animation written"
    );
    Ok(())
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Eval {
            config: config_path,
            policy,
            episodes,
            seed,
            trace,
            fixed_scene,
            render,
            solver_iterations,
            arm,
        } => {
            let config = load_config(&config_path)?;
            let config = if fixed_scene { config.at_fixed_scene() } else { config };
            let config = config
                .with_overrides(&Overrides { solver_iterations, arm, ..Overrides::default() })
                .map_err(|e| BadInput(e.to_string()))?;
            let mut policy = make_policy(&policy, &config)?;
            let mut env = build_environment(&config, &config_path)?;
            let mut writer = match &trace {
                Some(path) => Some(
                    TraceWriter::create(path)
                        .map_err(|e| BadInput(format!("{}: cannot create the trace file: {e}", path.display())))?,
                ),
                None => None,
            };
            // Created now, so a path that cannot be written fails before any episode runs.
            let mut render_file = match &render {
                Some(path) => Some((path, create_render_file(path)?, Recorder::new())),
                None => None,
            };
            tracing::info!(episodes, seed, "evaluating");
            let request = EvaluationRequest::first(SeedSet::study(seed), u64::from(episodes));
            let mut peaks = PeakGatherer::default();
            let mut path_error = PathErrorGatherer::default();
            let mut observers: Vec<&mut dyn EpisodeObserver> = vec![&mut peaks, &mut path_error];
            if let Some(w) = writer.as_mut() {
                observers.push(w);
            }
            if let Some((_, _, recorder)) = render_file.as_mut() {
                observers.push(recorder);
            }
            let report = evaluate_observed(&mut env, policy.as_mut(), &request, &mut observers)?;
            if let Some(w) = writer {
                w.finish()?;
            }
            if let Some((path, file, recorder)) = render_file {
                write_render(path, file, recorder, &config)?;
            }
            let mut json = serde_json::to_value(report)?;
            json["joint_peaks"] = serde_json::json!({
                "speed_rad_s": peaks.peaks.speed_rad_s,
                "acceleration_rad_s2": peaks.peaks.acceleration_rad_s2,
                "speed_limits_rad_s": env.joint_speed_limits_rad_s(),
                "torque_nm": peaks.peaks.torque_nm,
                "steps_over_effort_limit": peaks.peaks.steps_over_effort_limit,
                "effort_limits_nm": env.scene().motor_torque_limits_nm(),
            });
            json["tool_path"] = serde_json::json!({
                "rms_m": path_error.rms_m(),
                "max_m": path_error.max_m,
                "control_steps": path_error.steps,
            });
            println!("{json}");
            Ok(())
        }
        Command::Run { join, seed, solver_iterations, record } => {
            let (config, settings) = join_run(join, seed, Overrides { solver_iterations, ..Overrides::default() })?;
            let report = grasp_actor::run::run(&config, &settings, record.as_deref()).map_err(run_error)?;
            finish_run(&config, &report)
        }
        Command::Replay { join, recording, steps_per_s } => {
            if !(steps_per_s.is_finite() && steps_per_s >= 0.0) {
                return Err(
                    BadInput(format!("--steps-per-s {steps_per_s}: must be 0 (as fast as it can) or more")).into()
                );
            }
            let (config, settings) = join_run(join, None, Overrides::default())?;
            let report = grasp_actor::replay::replay(&config, &settings, &recording, steps_per_s).map_err(run_error)?;
            finish_run(&config, &report)
        }
        Command::Ceiling { config: config_path, try_policies, judge, episodes, tries, threads, out, json } => {
            let mut config = load_config(&config_path)?;
            let ceiling = config
                .ceiling
                .as_mut()
                .ok_or_else(|| BadInput(format!("{}: {}", config_path.display(), CeilingError::NoSearch)))?;
            if let Some(t) = tries {
                ceiling.tries_per_draw = t;
            }
            if config.randomisation.is_none() {
                return Err(BadInput(format!(
                    "{}: the config has no [randomisation]: every draw is the fixed scene, nothing to slice",
                    config_path.display()
                ))
                .into());
            }
            build_environment(&config, &config_path)?;
            let mut request = EvaluationRequest::final_evaluation(&config.training);
            if let Some(n) = episodes {
                request.episodes = n.min(request.episodes);
            }
            let load = |path: &Path| -> Result<NamedPolicy, CeilingError> {
                let policy = LearnedPolicy::load(path, &config)
                    .map_err(|e| CeilingError::Policy(format!("{}: {e}", path.display())))?;
                Ok(NamedPolicy { name: path.display().to_string(), policy: Box::new(policy) })
            };
            // Every file loads before the search starts (bad input, exit 2).
            for p in try_policies.iter().chain(judge.iter()) {
                load(p).map_err(|e| BadInput(e.to_string()))?;
            }
            let make = || -> Result<(Vec<NamedPolicy>, Option<NamedPolicy>), CeilingError> {
                let tried = try_policies.iter().map(|p| load(p)).collect::<Result<Vec<_>, _>>()?;
                Ok((tried, judge.as_deref().map(load).transpose()?))
            };
            let mut file = std::fs::File::create(&out)
                .map_err(|e| BadInput(format!("{}: cannot create the --out file: {e}", out.display())))?;
            tracing::info!(draws = request.episodes, seeds = ?request.seeds, threads, "searching");
            let started = std::time::Instant::now();
            let verdicts = search(&config, &request, threads, &make)?;
            for v in &verdicts {
                writeln!(file, "{}", serde_json::to_string(v)?)?;
            }
            file.sync_all().with_context(|| format!("{}: cannot write the verdicts", out.display()))?;
            let summary = slices::summary(&verdicts);
            let rows = slices::slices(&config, &verdicts);
            tracing::info!(
                ceiling = summary.ceiling,
                episodes_run = summary.episodes_run,
                seconds = started.elapsed().as_secs_f64(),
                "searched"
            );
            if json {
                println!("{}", serde_json::to_string(&summary)?);
                for r in &rows {
                    println!("{}", serde_json::to_string(r)?);
                }
            } else {
                print!("{}", slices::markdown(&summary, &rows));
            }
            Ok(())
        }
        Command::Sweep {
            config: config_path,
            policy,
            label,
            friction,
            joint_acceleration_limit,
            action_delay,
            episodes,
            seed,
            fixed_scene,
            arm,
        } => {
            // clap's group lets exactly one through.
            let (knob, values) = match (friction, joint_acceleration_limit, action_delay) {
                (Some(v), None, None) => (Knob::Friction, v),
                (None, Some(v), None) => (Knob::JointAccelerationLimit, v),
                (None, None, Some(v)) => (Knob::ActionDelay, v),
                _ => {
                    return Err(
                        BadInput("give one of --friction, --joint-acceleration-limit, --action-delay".into()).into()
                    )
                }
            };
            let config = load_config(&config_path)?
                .with_overrides(&Overrides { arm, ..Overrides::default() })
                .map_err(|e| BadInput(e.to_string()))?;
            let config = if fixed_scene { config.at_fixed_scene() } else { config };
            let mut policy = make_policy(&policy, &config)?;
            let request = EvaluationRequest::first(SeedSet::study(seed), u64::from(episodes));
            let mut out = std::io::stdout().lock();
            let mut failed = None;
            grasp_actor::sweep::sweep(&config, policy.as_mut(), &label, knob, &values, &request, |point| {
                tracing::info!(
                    knob = knob.name(),
                    value = point.value,
                    success_rate = point.totals.success_rate(),
                    "sweep point"
                );
                if let Err(e) = serde_json::to_writer(&mut out, &point).map_err(std::io::Error::from).and_then(|()| {
                    use std::io::Write;
                    writeln!(out)
                }) {
                    failed.get_or_insert(e);
                }
            })
            .map_err(|e| match e {
                grasp_actor::sweep::SweepError::Value { knob, .. } => {
                    anyhow::Error::from(BadInput(format!("--{} {e}", knob.name().replace('_', "-"))))
                }
                // Ranges that do not suit the robot: refused before the first point's episodes.
                grasp_actor::sweep::SweepError::Environment { source: EnvError::Range(_), .. } => {
                    anyhow::Error::from(BadInput(format!("{}: {e}", config_path.display())))
                }
                e => anyhow::Error::from(e),
            })?;
            if let Some(e) = failed {
                return Err(anyhow::Error::from(e).context("writing the sweep's lines to standard output"));
            }
            Ok(())
        }
        Command::ProcessLog { log, report } => {
            let read = |path: &Path| {
                std::fs::read_to_string(path).map_err(|e| BadInput(format!("{}: cannot read it: {e}", path.display())))
            };
            let found = grasp_actor::process_log::read(&read(&log)?);
            println!("json_lines {}", found.json_lines);
            match found.first_weights_after_ms {
                Some(ms) => println!("first_weights_after_ms {ms:.1}"),
                None => println!("first_weights_after_ms none"),
            }
            println!("restarted_learner_seen {}", found.restarted_learner_seen);
            let end = match &report {
                Some(path) => read(path)?
                    .lines()
                    .rev()
                    .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
                    .and_then(|v| v.get("end").and_then(|e| e.as_str()).map(str::to_owned)),
                None => None,
            };
            println!("end {}", end.as_deref().unwrap_or("none"));
            Ok(())
        }
        Command::Bench { config: config_path, seconds, hold_state, solver_iterations, arm, value_of } => {
            let config = load_config(&config_path)?
                .with_overrides(&Overrides { solver_iterations, arm, ..Overrides::default() })
                .map_err(|e| BadInput(e.to_string()))?;
            let mut env = build_environment(&config, &config_path)?;
            // Created now, so a path that cannot be written fails before the search for the held state.
            let mut hold_file =
                match &hold_state {
                    Some(path) => Some(std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| {
                        BadInput(format!("{}: cannot create the --hold-state file: {e}", path.display()))
                    })?)),
                    None => None,
                };
            let lines = grasp_actor::bench::run(&mut env, seconds, hold_file.as_mut().map(|f| f as &mut dyn Write))
                .with_context(|| {
                    format!("{}: cannot write the held state", hold_state.as_deref().unwrap_or(Path::new("")).display())
                })?;
            if let Some(name) = value_of {
                let line = lines.iter().find(|l| l.name == name).ok_or_else(|| {
                    let names: Vec<&str> = lines.iter().map(|l| l.name).collect();
                    BadInput(format!("--value-of {name}: no such line; actor bench prints {names:?}"))
                })?;
                println!("{}", line.value);
                return Ok(());
            }
            for line in lines {
                println!("{}", serde_json::to_string(&line)?);
            }
            Ok(())
        }
    }
}

/// The config (with `overrides` and `--set`) and the settings of the actor
/// `join` names (`actor run`, `actor replay`).
fn join_run(join: JoinArgs, seed: Option<u64>, overrides: Overrides) -> anyhow::Result<(Config, ActorSettings)> {
    let JoinArgs { config, run_id, actor_id, host, set } = join;
    let config =
        load_config(&config)?.with_overrides(&Overrides { set, ..overrides }).map_err(|e| BadInput(e.to_string()))?;
    let run = RunId::new(&run_id).map_err(|e| BadInput(e.to_string()))?;
    let host = host.map(|h| HostName::new(&h).map_err(|e| BadInput(format!("--host: {e}")))).transpose()?;
    let seed = seed.unwrap_or(config.training.actor_seed);
    Ok((config, ActorSettings { run, actor_id, seed, host }))
}

/// An actor's failure: bad input (exit 2) where a restart cannot mend it.
fn run_error(e: ActorRunError) -> anyhow::Error {
    match e {
        ActorRunError::Connect(ConnectError::ActorId { .. })
        | ActorRunError::Environment(EnvError::Range(_))
        | ActorRunError::Recording(
            RecordingError::NotARecording { .. }
            | RecordingError::Corrupt { .. }
            | RecordingError::Preset { .. }
            | RecordingError::StepDim { .. }
            | RecordingError::NoEpisode { .. },
        ) => anyhow::Error::from(BadInput(e.to_string())),
        e => anyhow::Error::from(e),
    }
}

/// Prints the actor's report; no learner is exit 3.
fn finish_run(config: &Config, report: &ActorReport) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string(report)?);
    if report.end == RunEnd::LearnerGone {
        return Err(LearnerGone(config.training.learner_gone_timeout_s).into());
    }
    Ok(())
}
