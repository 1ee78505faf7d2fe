//! `deploy/chaos.sh --short`: a small training run in which random actors,
//! and the learner once, are `kill -9`ed at random moments and restarted
//! (the learner with `--resume`). The script checks that the run ended
//! normally and holds together (`learner verify-run`: no gap or repeat of
//! iterations, no batch used twice or in part, checkpoints that load), that
//! the learner's restart lost at most one checkpoint interval, that the
//! actors waited for the dead learner and rejoined the resumed one, and that
//! no shared memory is left; the test asserts each of those again on the
//! `key value` lines it prints. Its own folder and run id; a watchdog.

use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

use grasp_tests::{binary, repo_root, run_with_watchdog, tiny_training_config};

#[test]
fn chaos_short_kills_actors_and_the_learner_and_the_run_holds_together() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "40"),
            ("ppo.run.checkpoint_every_iterations", "3"),
            ("training.eval_every_iterations", "5"),
            ("training.collect_retry_s", "1.0"),
            ("transport.cleanup_interval_ms", "100"),
            ("training.learner_gone_timeout_s", "120.0"),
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
    assert_eq!(stdout.lines().last(), Some("chaos ok"));

    // Every check the script made, again on the `key value` lines it printed.
    let lines: BTreeMap<&str, &str> = stdout.lines().filter_map(|l| l.split_once(' ')).collect();
    let text = |key: &str| *lines.get(key).unwrap_or_else(|| panic!("chaos.sh printed no `{key} ...` line"));
    let number =
        |key: &str| -> f64 { text(key).parse().unwrap_or_else(|_| panic!("`{key} {}` is not a number", text(key))) };
    let actors = number("actors");
    assert_eq!(actors, 2.0);
    assert_eq!(number("learner_exit_status"), 0.0, "the learner ended normally");
    assert_eq!(number("actors_stopped_by_learner"), actors, "the learner stopped every actor");
    // verify-run's lines: the run holds together, and its results.
    assert_eq!(number("iterations"), 40.0);
    assert_eq!(text("finished"), "true");
    assert_eq!(text("stop_reason"), "max_iterations", "--short with no reachable target");
    assert!(number("actor_ports") > actors, "restarted actors delivered batches from new ports");
    assert_eq!(number("learner_kills"), 1.0, "the learner was killed once");
    assert!(number("actor_kills") >= 1.0, "actors were killed");
    assert_eq!(number("resumes"), number("learner_kills"), "one resume per learner kill");
    assert_eq!(number("checkpoint_every_iterations"), 3.0);
    assert!(
        number("iterations_redone_max") <= number("checkpoint_every_iterations"),
        "the learner's restart lost at most one checkpoint interval"
    );
    assert_eq!(number("actors_alive_while_learner_dead"), actors, "the actors waited for the dead learner");
    assert!(number("waiting_actor_cpu_percent_max") < 50.0, "waiting actors do not spin");
    assert!(number("actors_rejoined_resumed_learner") >= 1.0, "an actor rejoined the resumed learner");
    // Actors were killed and restarted while the learner ran: at least one
    // restarted process got weights, and how soon is a measured time.
    assert!(number("rejoin_count") >= 1.0, "a restarted actor got the newest weights");
    assert!(number("rejoin_ms_mean") > 0.0 && number("rejoin_ms_max").is_finite(), "rejoin times are measured");
    assert_eq!(number("shm_files_left"), 0.0, "nothing of the run is left in /dev/shm");
}
