//! The `actor` binary's command line (clap): its subcommands and their
//! flags, parsed in `main.rs`, which runs them. Part of the binary, not of
//! the `grasp_actor` library.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use grasp_protocol::config::ArmModel;
use grasp_protocol::logging::LogArgs;
use grasp_protocol::process::ProcessArgs;

/// `actor`'s command line.
#[derive(Parser)]
#[command(name = "actor", version, about = "grasp's actor: rapier episodes of a UR-10 picking a cuboid")]
pub(crate) struct Cli {
    /// `--log-format`.
    #[command(flatten)]
    pub(crate) log: LogArgs,
    /// `--exit-with-parent`.
    #[command(flatten)]
    pub(crate) process: ProcessArgs,
    /// What to run.
    #[command(subcommand)]
    pub(crate) command: Command,
}

/// What `actor run` and `actor replay` need to join a run.
#[derive(clap::Args)]
pub(crate) struct JoinArgs {
    /// The config file; the learner's and every actor's must be the same.
    #[arg(long)]
    pub(crate) config: PathBuf,
    /// The run's id (letters, digits, `-`): the learner's `--run-id`.
    #[arg(long)]
    pub(crate) run_id: String,
    /// This actor's id, `0..transport.max_actors`, unique in the run.
    #[arg(long)]
    pub(crate) actor_id: u32,
    /// The host name the actor's batches carry, which the learner's logs
    /// and `batches.jsonl` show (default: this machine's host name).
    #[arg(long)]
    pub(crate) host: Option<String>,
    /// `KEY=VALUE` (repeatable): replaces the config's value at the dotted
    /// KEY by the TOML VALUE; give the learner the same settings.
    #[arg(long, value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Runs evaluation episodes and prints a JSON summary on standard output.
    Eval {
        /// The config file (e.g. assets/config/report.toml).
        #[arg(long)]
        config: PathBuf,
        /// `scripted`, `zero`, `random`, or a weights file written by the learner.
        #[arg(long)]
        policy: String,
        /// Number of episodes.
        #[arg(long, default_value_t = 100)]
        episodes: u32,
        /// Seed of the run: episode i starts from episode i of the study
        /// seed set of this seed (`grasp_protocol::seeds::SeedSet::study`),
        /// which no training run and no training evaluation ever uses.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Writes one JSON line per control step to this file.
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Collapses `[randomisation]` to the fixed scene of `[scene]` and
        /// `[path]` (the report's scene): judges a policy trained on drawn
        /// scenes on the report's own one.
        #[arg(long)]
        fixed_scene: bool,
        /// Draws the episodes, one after another, as an animated GIF into
        /// this file: the side view in the path's plane, one frame per
        /// control step (`[render]` sets its size).
        #[arg(long)]
        render: Option<PathBuf>,
        /// Replaces `physics.solver_iterations`: the same episodes with a
        /// more (or less) converged contact and joint solver.
        #[arg(long)]
        solver_iterations: Option<u32>,
        /// Replaces `physics.arm`: `torque_servo` or `velocity` (the same
        /// episodes on the other arm model).
        #[arg(long, value_parser = ArmModel::from_name)]
        arm: Option<ArmModel>,
    },
    /// A sweep of one knob: for each value of `--friction` (the
    /// cuboid–end-effector pair's μ), `--joint-acceleration-limit` (rad/s²)
    /// or `--action-delay` (s), `--episodes` episodes with the knob at that
    /// value (the rest of the scene as the config has or draws it), printing
    /// one JSON line per value: success rate, ends, and how the successful
    /// episodes picked (the tool's progress along the path before the
    /// cuboid left the desk, its travel, the end effector's peak angular
    /// speed). See grasp_actor::sweep.
    #[command(group(clap::ArgGroup::new("knob").required(true).args(["friction", "joint_acceleration_limit", "action_delay"])))]
    Sweep {
        /// The config file (the policy's preset).
        #[arg(long)]
        config: PathBuf,
        /// `scripted`, `zero`, `random`, or a weights file written by the learner.
        #[arg(long)]
        policy: String,
        /// The series' name in the output (e.g. `robust`).
        #[arg(long)]
        label: String,
        /// Sweeps the friction coefficient: the values, comma-separated
        /// (each within `[scene]`'s rules).
        #[arg(long, value_delimiter = ',')]
        friction: Option<Vec<f64>>,
        /// Sweeps `control.joint_acceleration_limit_rad_s2`: the values
        /// (rad/s², comma-separated; 0 = no limit).
        #[arg(long, value_delimiter = ',')]
        joint_acceleration_limit: Option<Vec<f64>>,
        /// Sweeps the action delay (`control.action_delay_s`, or the drawn
        /// range as `[v, v]`): the values (s, comma-separated).
        #[arg(long, value_delimiter = ',')]
        action_delay: Option<Vec<f64>>,
        /// Episodes per value.
        #[arg(long, default_value_t = 200)]
        episodes: u32,
        /// Seed of the study seed set (as `actor eval --seed`): every value
        /// runs the same episode seeds.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// As `actor eval --fixed-scene`.
        #[arg(long)]
        fixed_scene: bool,
        /// Replaces `physics.arm`: `torque_servo` or `velocity` (the same
        /// sweep on the other arm model).
        #[arg(long, value_parser = ArmModel::from_name)]
        arm: Option<ArmModel>,
    },
    /// Joins a training run as one actor: waits for the learner's weights,
    /// collects and publishes trajectory batches, runs the evaluations the
    /// learner asks for, and exits on the learner's stop (status 0), on
    /// SIGINT/SIGTERM (0), or when no learner was connected for
    /// `training.learner_gone_timeout_s` (3). Prints a JSON report on standard output.
    Run {
        /// The run and this actor's place in it.
        #[command(flatten)]
        join: JoinArgs,
        /// Seed of the sampling noise and the training episodes (default: `training.actor_seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Replaces `physics.solver_iterations` (give the learner the same flag,
        /// so that the run records it).
        #[arg(long)]
        solver_iterations: Option<u32>,
        /// Also appends every fragment to this recording file (created or
        /// truncated), for `actor replay`.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
    },
    /// Joins a training run as one actor whose transitions come from a
    /// recording (`actor run --record FILE`) instead of physics: the whole
    /// protocol, batches marked replayed, evaluations answered from the
    /// recorded outcomes, no animation. A load test of the learner; exits
    /// as `actor run` does (2: a recording that cannot be read or does not fit the config).
    Replay {
        /// The run and this actor's place in it.
        #[command(flatten)]
        join: JoinArgs,
        /// The recording to replay, in a loop.
        #[arg(long, value_name = "FILE")]
        recording: PathBuf,
        /// Control steps per second to deliver (0: as fast as it can).
        #[arg(long, default_value_t = 0.0)]
        steps_per_s: f64,
    },
    /// The ceiling (`grasp_actor::ceiling`): for each draw of the final
    /// evaluation (`training.final_eval_episodes` episodes of its held-out
    /// seeds), whether anything picks it: the scripted controller, the
    /// `--try-policy` policies, or one of `[ceiling]`'s searched schedules.
    /// Writes one JSON line per draw to `--out`; prints the summary and the
    /// table by slice of the drawn ranges (with the `--judge` policy's picks
    /// beside the ceiling) as Markdown, or as JSON lines with `--json`.
    Ceiling {
        /// The config file (with `[randomisation]` and `[ceiling]`).
        #[arg(long)]
        config: PathBuf,
        /// A weights file to try on every draw the scripted controller
        /// fails, before the search (repeatable).
        #[arg(long = "try-policy")]
        try_policies: Vec<PathBuf>,
        /// A weights file judged on every draw on its own: its picks go
        /// beside the ceiling in the table.
        #[arg(long)]
        judge: Option<PathBuf>,
        /// Only the first N draws of the final evaluation (default: all of them).
        #[arg(long)]
        episodes: Option<u64>,
        /// Replaces `ceiling.tries_per_draw`.
        #[arg(long)]
        tries: Option<u32>,
        /// Threads, each with its own environment.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Writes the per-draw verdicts here, one JSON line each.
        #[arg(long)]
        out: PathBuf,
        /// Prints the summary and the slices as JSON lines instead of Markdown.
        #[arg(long)]
        json: bool,
    },
    /// What one actor process did, from its JSON log (and its report, if
    /// it wrote one: a `kill -9`ed process does not), as `key value` lines
    /// for scripts: json_lines, first_weights_after_ms (or none),
    /// restarted_learner_seen, end (the report's, or none).
    ProcessLog {
        /// The process's log (`--log-format json`).
        #[arg(long)]
        log: PathBuf,
        /// The process's standard output: its JSON report is the last line.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Prints the simulation's benchmark lines (physics_step_us, control_step_us, env_steps_per_s).
    Bench {
        /// The config file.
        #[arg(long)]
        config: PathBuf,
        /// Seconds spent measuring each line.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Writes the state the lines are measured in (the cuboid held in the
        /// collar: joint angles and speeds, the cuboid's and the end
        /// effector's world poses and velocities) to this file as one JSON
        /// object, when measuring starts; deploy/peer/mujoco_step.py reads it.
        #[arg(long)]
        hold_state: Option<PathBuf>,
        /// Replaces `physics.solver_iterations`.
        #[arg(long)]
        solver_iterations: Option<u32>,
        /// Replaces `physics.arm`: `torque_servo` or `velocity` (the same
        /// episodes on the other arm model).
        #[arg(long, value_parser = ArmModel::from_name)]
        arm: Option<ArmModel>,
        /// Prints only this line's number (for scripts), not the JSON lines.
        #[arg(long, value_name = "NAME")]
        value_of: Option<String>,
    },
}
