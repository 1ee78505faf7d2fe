//! `deploy/chaos.sh --short`: a small training run in which random actors,
//! and the learner once, are `kill -9`ed at random moments and restarted
//! (the learner with `--resume`); the script checks that the run ended
//! normally and holds together (`learner verify-run`: no gap or repeat of
//! iterations, no batch used twice or in part, checkpoints that load), that
//! the actors waited for the dead learner and rejoined the resumed one, and
//! that no shared memory is left. Its own folder and run id; a watchdog.

use std::process::Command;
use std::time::Duration;

use grasp_tests::{binary, repo_root, run_with_watchdog, tiny_training_config};

#[test]
fn chaos_short_kills_actors_and_the_learner_and_the_run_holds_together() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[
            ("total_iterations", "40"),
            ("checkpoint_every_iterations", "3"),
            ("eval_every_iterations", "5"),
            ("collect_retry_s", "1.0"),
            ("cleanup_interval_ms", "100"),
            ("learner_gone_timeout_s", "120.0"),
        ],
    );
    let bin = binary("learner").parent().unwrap().to_owned();
    let out = run_with_watchdog(
        Command::new("bash")
            .arg(repo_root().join("deploy/chaos.sh"))
            .args(["--short", "--seed", "11", "--config"])
            .arg(&config)
            .arg("--run-dir")
            .arg(dir.path().join("run"))
            .arg("--bin")
            .arg(&bin),
        Duration::from_secs(300),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("chaos.sh stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(out.status.success(), "chaos.sh failed");
    let value = |key: &str| -> u64 {
        let line = stdout.lines().find_map(|l| l.strip_prefix(&format!("{key} ")));
        line.and_then(|v| v.trim().parse().ok()).unwrap_or_else(|| panic!("no `{key} N` line"))
    };
    assert_eq!(stdout.lines().last(), Some("chaos ok"));
    assert_eq!(value("learner_kills"), 1, "the learner was killed once");
    assert!(value("actor_kills") >= 1, "actors were killed");
    assert_eq!(value("iterations"), 40);
    assert!(value("actor_ports") > 2, "restarted actors delivered batches from new ports");
}
