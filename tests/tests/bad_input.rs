//! Bad input to `learner train` and `actor run` (the processes of a
//! distributed run): a bad config or command line exits with status 2 and
//! a message that names the key or flag, before anything starts.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use grasp_tests::{binary, run_with_watchdog, tiny_training_config, unique_run_id};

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
    let good = good.to_str().unwrap();
    let text = std::fs::read_to_string(good).unwrap();
    let variant = |name: &str, from: &str, to: &str| {
        let path = dir.path().join(name);
        assert!(text.contains(from), "the test config has `{from}`");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        path.to_str().unwrap().to_owned()
    };
    let unknown =
        variant("unknown.toml", "learner_gone_timeout_s =", "learner_gone_timeout = 1.0\nlearner_gone_timeout_s =");
    let range = variant("range.toml", "learner_gone_timeout_s = 30.0", "learner_gone_timeout_s = -1.0");
    let kind = variant("type.toml", "collect_retry_s = 10.0", "collect_retry_s = \"soon\"");
    let preset = variant("preset.toml", "preset = \"full\"", "preset = \"everything\"");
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
            vec!["train", "--config", good, "--run-dir", run_dir, "--run-id", &run, "--target-success-rate", "0"],
            "--target-success-rate",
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
    ];
    for (binary_name, args, needle) in cases {
        let (code, stderr) = run_binary(binary_name, &args, dir.path());
        assert_eq!(code, Some(2), "{binary_name} {args:?}: exit status 2\n{stderr}");
        assert!(stderr.contains(needle), "{binary_name} {args:?}: the message names {needle}:\n{stderr}");
    }
    assert!(!Path::new(run_dir).join("metrics.jsonl").exists(), "nothing started");
}
