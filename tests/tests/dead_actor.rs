//! A dead actor keeps its share: after `kill -9` of one of two actors, the
//! learner spreads every later collection and evaluation over the actor
//! still alive (iceoryx2 sees the dead process within
//! `transport.cleanup_interval_ms`), so no iteration waits
//! `training.collect_retry_s` for batches the dead actor will never send.
//! Regression: `actors_seen` kept a dead actor in the round robin for good,
//! and every later iteration waited the full retry time for its share.
//! Real processes, the test's own folder and run id, a watchdog.

use std::time::Duration;

use grasp_protocol::run_dir::RunDir;
use grasp_tests::{iterations_done, start_actor, start_learner, tiny_training_config, unique_run_id, verify_run};
use serde_json::Value;

/// Generous for 12 tiny iterations, far below what the retry waits would take (9 × 60 s).
const LIMIT: Duration = Duration::from_secs(240);

#[test]
fn after_kill_9_of_one_actor_the_next_iterations_take_no_retry_wait() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "12"),
            // One batch per actor per iteration, so the dead actor always owes one.
            ("ppo.samples_per_iteration", "512"),
            ("training.collect_retry_s", "60.0"),
            ("transport.cleanup_interval_ms", "100"),
            ("training.eval_every_iterations", "3"),
        ],
    );
    let run = unique_run_id("dead-actor");
    let run_dir = dir.path().join("run");
    let mut learner = start_learner("learner", dir.path(), &config, &run, &run_dir, &[]);
    let mut survivor = start_actor("actor-0", dir.path(), &config, &run, 0);
    let mut victim = start_actor("actor-1", dir.path(), &config, &run, 1);
    learner.wait_for_stdout(LIMIT, "iteration 3", |out| iterations_done(out) >= 3);
    victim.kill9();
    let killed_after = iterations_done(&learner.stdout());
    assert_eq!(learner.wait(LIMIT), Some(0), "{}", learner.stderr());
    assert_eq!(survivor.wait(LIMIT), Some(0), "{}", survivor.stderr());

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(RunDir::new(&run_dir).summary()).unwrap()).unwrap();
    eprintln!("killed after iteration {killed_after}; transport counters {}", summary["transport"]);
    assert_eq!(summary["iterations"], 12);
    assert_eq!(summary["transport"]["collect_retries"], 0, "no iteration waited for the dead actor's batches");
    assert_eq!(summary["transport"]["eval_retries"], 0, "no evaluation waited for the dead actor's part");
    // Every iteration after the kill trained on the survivor's batches alone.
    let batches = std::fs::read_to_string(RunDir::new(&run_dir).batches()).unwrap();
    for line in batches.lines() {
        let record: Value = serde_json::from_str(line).unwrap();
        if record["iteration"].as_u64().unwrap() > killed_after + 1 {
            let actors: Vec<u64> =
                record["batches"].as_array().unwrap().iter().map(|b| b["actor_id"].as_u64().unwrap()).collect();
            assert!(actors.iter().all(|&a| a == 0), "iteration {}: batches of actors {actors:?}", record["iteration"]);
        }
    }
    let check = verify_run(&config, &run_dir);
    assert_eq!(check["iterations"], "12", "{check:?}");
}
