//! Bad input to `learner train` and `actor run` (the processes of a
//! distributed run): a bad config or command line exits with status 2 and
//! a message that names the key or flag, before anything starts.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use grasp_protocol::run_dir::RunDir;
use grasp_tests::{binary, run_with_watchdog, tiny_training_config, unique_run_id, ConfigEdit};

const LIMIT: Duration = Duration::from_secs(60);

/// Runs `binary args`; returns (exit code, stderr).
fn run_binary(name: &str, args: &[&str], dir: &Path) -> (Option<i32>, String) {
    let out = run_with_watchdog(Command::new(binary(name)).args(args).current_dir(dir), LIMIT);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_bad_config_or_command_line_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = tiny_training_config(dir.path(), &[]);
    let variant = |name: &str, edit: fn(ConfigEdit) -> ConfigEdit| {
        edit(ConfigEdit::load(&good)).write(&dir.path().join(name)).to_str().unwrap().to_owned()
    };
    let good = good.to_str().unwrap();
    let unknown = variant("unknown.toml", |c| c.add("training.learner_gone_timeout", "1.0"));
    let range = variant("range.toml", |c| c.set("training.learner_gone_timeout_s", "-1.0"));
    let kind = variant("type.toml", |c| c.set("training.collect_retry_s", "\"soon\""));
    let preset = variant("preset.toml", |c| c.set("observation.preset", "\"everything\""));
    let run_dir = dir.path().join("run");
    let run_dir = run_dir.to_str().unwrap();
    let run = unique_run_id("bad-input");
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        (
            "learner",
            vec!["train", "--config", &unknown, "--run-dir", run_dir, "--run-id", &run],
            "learner_gone_timeout",
        ),
        (
            "learner",
            vec!["train", "--config", &range, "--run-dir", run_dir, "--run-id", &run],
            "training.learner_gone_timeout_s",
        ),
        (
            "learner",
            vec!["train", "--config", &kind, "--run-dir", run_dir, "--run-id", &run],
            "training.collect_retry_s",
        ),
        ("learner", vec!["train", "--config", &preset, "--run-dir", run_dir, "--run-id", &run], "observation.preset"),
        ("learner", vec!["train", "--config", "missing.toml", "--run-dir", run_dir, "--run-id", &run], "missing.toml"),
        ("learner", vec!["train", "--config", good, "--run-dir", run_dir], "--run-id"),
        ("learner", vec!["train", "--config", good, "--run-dir", run_dir, "--run-id", "no spaces"], "no spaces"),
        (
            "learner",
            vec!["train", "--config", good, "--run-dir", run_dir, "--run-id", &run, "--iterations", "0"],
            "--iterations",
        ),
        (
            "learner",
            vec!["train", "--config", good, "--run-dir", run_dir, "--run-id", &run, "--target-success-rate", "2.5"],
            "training.target_success_rate",
        ),
        ("learner", vec!["train", "--config", good, "--run-dir", run_dir, "--run-id", &run, "--seed", "ten"], "--seed"),
        (
            "learner",
            vec!["train", "--config", good, "--run-dir", run_dir, "--resume", "--resume-if-present"],
            "--resume",
        ),
        ("learner", vec!["train", "--config", good, "--run-dir", run_dir, "--actors", "2"], "--actors"),
        ("learner", vec!["verify-run", "--config", &unknown, "--run-dir", run_dir], "learner_gone_timeout"),
        (
            "actor",
            vec!["run", "--config", &range, "--run-id", &run, "--actor-id", "0"],
            "training.learner_gone_timeout_s",
        ),
        ("actor", vec!["run", "--config", &preset, "--run-id", &run, "--actor-id", "0"], "observation.preset"),
        ("actor", vec!["run", "--config", good, "--run-id", "a/b", "--actor-id", "0"], "a/b"),
        ("actor", vec!["run", "--config", good, "--run-id", &run, "--actor-id", "999"], "transport.max_actors"),
        ("actor", vec!["run", "--config", good, "--run-id", &run], "--actor-id"),
        ("actor", vec!["run", "--config", good, "--run-id", &run, "--actor-id", "zero"], "--actor-id"),
        (
            "actor",
            vec!["run", "--config", good, "--run-id", &run, "--actor-id", "0", "--solver-iterations", "0"],
            "physics.solver_iterations",
        ),
        (
            "learner",
            vec!["train", "--config", good, "--run-dir", run_dir, "--run-id", &run, "--solver-iterations", "65"],
            "physics.solver_iterations",
        ),
        (
            "actor",
            vec!["eval", "--config", good, "--policy", "zero", "--solver-iterations", "0"],
            "--solver-iterations",
        ),
    ];
    for (binary_name, args, needle) in cases {
        let (code, stderr) = run_binary(binary_name, &args, dir.path());
        assert_eq!(code, Some(2), "{binary_name} {args:?}: exit status 2\n{stderr}");
        assert!(stderr.contains(needle), "{binary_name} {args:?}: the message names {needle}:\n{stderr}");
    }
    assert!(!RunDir::new(Path::new(run_dir)).metrics().exists(), "nothing started");
}

/// `[randomisation]` ranges that the robot cannot serve (cuboids wider than
/// the collar holds, starts out of the arm's reach) are refused by the
/// actor, `eval` and `run` alike, with exit status 2 naming the key, before
/// any episode runs.
#[test]
fn randomisation_ranges_the_robot_cannot_serve_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, key: &str, value: &str| {
        ConfigEdit::preset("robust.toml").set(key, value).write(&dir.path().join(name)).to_str().unwrap().to_owned()
    };
    let wide = write("wide.toml", "randomisation.cuboid_side_m", "[0.04, 0.07]");
    let far = write("far.toml", "randomisation.start_offset_y_m", "[-0.03, 0.6]");
    let run = unique_run_id("bad-ranges");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["eval", "--config", &wide, "--policy", "zero", "--episodes", "1"], "randomisation.cuboid_side_m"),
        (vec!["eval", "--config", &far, "--policy", "zero", "--episodes", "1"], "randomisation.start_offset"),
        (vec!["run", "--config", &wide, "--run-id", &run, "--actor-id", "0"], "randomisation.cuboid_side_m"),
    ];
    for (args, needle) in cases {
        let (code, stderr) = run_binary("actor", &args, dir.path());
        assert_eq!(code, Some(2), "actor {args:?}: exit status 2\n{stderr}");
        assert!(stderr.contains(needle), "actor {args:?}: the message names {needle}:\n{stderr}");
    }
}
