//! `actor replay`: a recording made by `actor run --record` in a real run,
//! replayed by 32 actor processes against one learner. Every actor's
//! batches are used, none is lost, stale or refused, the learner counts
//! them as replayed, evaluations are answered from the recorded outcomes,
//! and `verify-run` finds the run whole. A recording that is not one, or
//! of another preset, is refused before the actor joins, for that cause.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use grasp_tests::{
    assert_no_shared_memory, binary, run_with_watchdog, start_learner, tiny_training_config, unique_run_id, verify_run,
    LoggedProcess,
};

const ACTORS: u32 = 32;
const ITERATIONS: u64 = 3;

/// The tiny config sized so that an iteration takes one 64-step batch from each of 32 actors.
fn config(dir: &Path) -> PathBuf {
    tiny_training_config(
        dir,
        &[
            ("transport.max_actors", &ACTORS.to_string()),
            ("transport.transitions_per_batch", "64"),
            ("ppo.samples_per_iteration", &(u64::from(ACTORS) * 64).to_string()),
            ("ppo.total_iterations", &ITERATIONS.to_string()),
            ("training.render_timeout_s", "0.5"),
        ],
    )
}

/// One iteration of a real run with one physics actor recording into `recording`.
fn record(dir: &Path, config: &Path, recording: &Path) {
    let run = unique_run_id("record");
    let run_dir = dir.join("record-run");
    let mut learner = start_learner("record-learner", dir, config, &run, &run_dir, &["--iterations", "1"]);
    let mut actor = LoggedProcess::spawn(
        "record-actor",
        dir,
        Command::new(binary("actor"))
            .args(["--log-format", "json", "run", "--run-id", &run, "--actor-id", "0", "--config"])
            .arg(config)
            .arg("--record")
            .arg(recording),
    );
    assert_eq!(learner.wait(Duration::from_secs(300)), Some(0), "the recording run's learner");
    assert_eq!(actor.wait(Duration::from_secs(60)), Some(0), "the recording actor");
    assert_no_shared_memory(config, &run);
}

fn replay_actor(dir: &Path, config: &Path, run: &str, id: u32, recording: &Path) -> LoggedProcess {
    LoggedProcess::spawn(
        &format!("replay-{id}"),
        dir,
        Command::new(binary("actor"))
            .args(["--log-format", "json", "replay", "--run-id", run, "--actor-id", &id.to_string(), "--config"])
            .arg(config)
            .arg("--recording")
            .arg(recording)
            .env("RUST_LOG", "info"),
    )
}

#[test]
fn thirty_two_replay_actors_feed_one_learner_and_every_batch_is_used_once() {
    let dir = tempfile::tempdir().unwrap();
    let config = config(dir.path());
    let recording = dir.path().join("run.rec");
    record(dir.path(), &config, &recording);

    let run = unique_run_id("replay32");
    let mut actors: Vec<LoggedProcess> =
        (0..ACTORS).map(|id| replay_actor(dir.path(), &config, &run, id, &recording)).collect();
    // Every actor is in the run before the learner's first request, so
    // that request has one batch for each.
    for a in &mut actors {
        a.wait_for_stderr(Duration::from_secs(120), "joined", |e| e.contains("waiting for the learner's weights"));
    }
    let run_dir = dir.path().join("run");
    let mut learner = start_learner("learner", dir.path(), &config, &run, &run_dir, &[]);
    assert_eq!(learner.wait(Duration::from_secs(300)), Some(0), "learner stderr:\n{}", learner.stderr());
    let mut published = 0u64;
    for a in &mut actors {
        assert_eq!(a.wait(Duration::from_secs(60)), Some(0), "a replay actor ends on the learner's stop");
        let report: serde_json::Value = serde_json::from_str(a.stdout().trim()).expect("the actor's JSON report");
        assert_eq!(report["end"], "stopped");
        assert_eq!(report["batches"], ITERATIONS, "one batch per iteration from each actor: {report}");
        published += report["batches"].as_u64().unwrap();
    }

    let check = verify_run(&config, &run_dir);
    let n = |key: &str| check[key].parse::<u64>().unwrap_or_else(|_| panic!("{key} = {}", check[key]));
    assert_eq!(n("iterations"), ITERATIONS);
    assert_eq!(n("actor_ids"), u64::from(ACTORS), "every actor's batches were used");
    assert_eq!(n("batches"), ITERATIONS * u64::from(ACTORS));
    assert_eq!(n("batches"), published, "every published batch was used");
    assert_eq!(n("replayed_batches"), n("batches"), "the learner counted them as replayed");
    for key in ["batches_stale", "batches_lost", "batches_rejected", "collect_retries"] {
        assert_eq!(n(key), 0, "{key}");
    }
    assert!(n("evaluations") >= 1, "an evaluation during the run was answered");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["final_eval"]["episodes"], 6, "the final evaluation was answered from the recording");
    assert_eq!(summary["transport"]["batches_replayed"], ITERATIONS * u64::from(ACTORS));
    assert_no_shared_memory(&config, &run);

    // The same recording (the full preset) under report.toml's preset is refused for that cause.
    let out = refused_replay(&grasp_tests::config_path("report.toml"), &recording);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("replay it with the config it was recorded with"), "{stderr}");
}

/// `actor replay` of `recording` under `config`, expected to stop before joining.
fn refused_replay(config: &Path, recording: &Path) -> std::process::Output {
    run_with_watchdog(
        Command::new(binary("actor"))
            .args(["replay", "--run-id", &unique_run_id("refuse"), "--actor-id", "0", "--config"])
            .arg(config)
            .arg("--recording")
            .arg(recording),
        Duration::from_secs(60),
    )
}

#[test]
fn a_file_that_is_no_recording_is_refused_before_joining_for_that_cause() {
    let dir = tempfile::tempdir().unwrap();
    let config = config(dir.path());
    let not_one = dir.path().join("not.rec");
    std::fs::write(&not_one, b"{\"a\": 1}\n").unwrap();
    let out = refused_replay(&config, &not_one);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("is not a grasp recording") && stderr.contains("actor run --record"), "{stderr}");
}
