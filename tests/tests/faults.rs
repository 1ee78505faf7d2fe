//! Faults in a distributed training run, with real processes (`learner
//! train`, `actor run`): `kill -9` of the learner (the actors wait without
//! spinning and rejoin the resumed learner), SIGTERM to the learner (a final
//! checkpoint, stop to the actors, no shared memory left) and to an actor
//! (a clean exit), and the shared memory of a run whose every process was
//! `kill -9`ed (it does not block the same run started again). Each test
//! has its own folder and run id; watchdogs, no timing assertions. The
//! measured numbers (CPU of waiting actors, iterations lost) are printed.

use std::path::{Path, PathBuf};
use std::time::Duration;

use grasp_protocol::run_dir::RunDir;
use grasp_tests::{
    assert_no_shared_memory, cpu_seconds, iterations_done, recorded_iterations, run_shm_files, start_actor,
    start_learner, tiny_training_config, unique_run_id, verify_run, LoggedProcess,
};
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);

/// The last JSON line a process printed on stdout (an actor's report).
fn report(p: &LoggedProcess) -> Value {
    let stdout = p.stdout();
    let last = stdout.lines().rev().find_map(|l| serde_json::from_str::<Value>(l).ok());
    last.unwrap_or_else(|| panic!("no JSON report on stdout: {stdout}"))
}

/// The iteration the learner resumed from, from its log.
fn resumed_from(learner: &LoggedProcess) -> u64 {
    let stderr = learner.stderr();
    let line =
        stderr.lines().filter_map(|l| serde_json::from_str::<Value>(l).ok()).find(|v| v["message"] == "resuming");
    let line = line.unwrap_or_else(|| panic!("the learner logged no \"resuming\" line:\n{stderr}"));
    line["iteration"].as_u64().expect("the resuming line names the iteration")
}

/// A learner and its actors of a new run, with logs in the test's folder.
struct Run {
    id: String,
    dir: PathBuf,
    learner: LoggedProcess,
    actors: Vec<LoggedProcess>,
}

/// Starts run `name` (a learner, `actors` actors) in `dir` and returns once
/// the learner has done `iterations` iterations.
fn start_run(dir: &Path, config: &Path, name: &str, actors: u32, iterations: u64) -> Run {
    let id = unique_run_id(name);
    let run_dir = dir.join("run");
    let mut learner = start_learner("learner-1", dir, config, &id, &run_dir, &[]);
    let actors = (0..actors).map(|i| start_actor(&format!("actor-{i}"), dir, config, &id, i)).collect();
    learner.wait_for_stdout(LIMIT, &format!("iteration {iterations}"), |out| iterations_done(out) >= iterations);
    Run { id, dir: run_dir, learner, actors }
}

fn assert_stopped(actor: &mut LoggedProcess, name: &str) {
    assert_eq!(actor.wait(LIMIT), Some(0), "{name}: {}", actor.stderr());
    assert_eq!(report(actor)["end"], "stopped", "{name}: {}", actor.stdout());
}

#[test]
fn after_kill_9_of_the_learner_the_actors_wait_without_spinning_and_rejoin_the_resumed_learner() {
    let dir = tempfile::tempdir().unwrap();
    let every = 3u64;
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "16"),
            ("ppo.run.checkpoint_every_iterations", "3"),
            ("training.collect_retry_s", "2.0"),
            ("transport.cleanup_interval_ms", "100"),
            ("training.learner_gone_timeout_s", "120.0"),
        ],
    );
    let Run { id: run, dir: run_dir, mut learner, mut actors } = start_run(dir.path(), &config, "learner-kill", 2, 5);
    learner.kill9();
    let recorded = recorded_iterations(&run_dir);

    // The actors notice, stop collecting and wait: neither exit nor spin.
    std::thread::sleep(Duration::from_secs(1));
    let before: Vec<f64> = actors.iter().map(|a| cpu_seconds(a.pid())).collect();
    let window = 3.0;
    std::thread::sleep(Duration::from_secs_f64(window));
    for (i, a) in actors.iter_mut().enumerate() {
        assert!(a.alive(), "actor {i} must wait for the learner, not exit: {}", a.stderr());
        let share = (cpu_seconds(a.pid()) - before[i]) / window;
        eprintln!("waiting_actor_cpu_fraction actor-{i} {share:.4}");
        assert!(share < 0.5, "actor {i} used {share:.2} of a core while the learner was dead: it spins or collects");
    }

    let mut resumed = start_learner("learner-2", dir.path(), &config, &run, &run_dir, &["--resume"]);
    assert_eq!(resumed.wait(LIMIT), Some(0), "{}", resumed.stderr());
    let from = resumed_from(&resumed);
    let lost = recorded - from;
    eprintln!(
        "learner_restart_lost_iterations {lost} (recorded {recorded}, resumed from {from}, checkpoint every {every})"
    );
    assert!(lost <= every, "resuming lost {lost} iterations; at most one checkpoint interval ({every}) may be lost");
    for (i, a) in actors.iter_mut().enumerate() {
        assert_stopped(a, &format!("actor {i}"));
        assert!(a.stderr().contains("a restarted learner's weights arrived"), "actor {i} rejoined the new learner");
    }
    let check = verify_run(&config, &run_dir);
    assert_eq!(check["iterations"], "16", "{check:?}");
    assert_eq!(check["finished"], "true", "{check:?}");
    assert_no_shared_memory(&config, &run);
}

#[test]
fn sigterm_to_the_learner_writes_a_final_checkpoint_stops_the_actors_and_leaves_no_shared_memory() {
    let dir = tempfile::tempdir().unwrap();
    // No periodic checkpoint before the end: the one found is the final one.
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "12"),
            ("ppo.run.checkpoint_every_iterations", "1000"),
            ("training.eval_every_iterations", "0"),
        ],
    );
    let Run { id: run, dir: run_dir, mut learner, mut actors } = start_run(dir.path(), &config, "learner-term", 1, 3);
    let mut actor = actors.remove(0);
    learner.terminate();
    assert_eq!(learner.wait(LIMIT), Some(130), "SIGTERM: exit status 130\n{}", learner.stderr());
    let n = recorded_iterations(&run_dir);
    let final_checkpoint = run_dir.join(format!("checkpoints/iteration-{n:08}.json"));
    assert!(final_checkpoint.exists(), "the final checkpoint at iteration {n} was written");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(RunDir::new(&run_dir).summary()).unwrap()).unwrap();
    assert_eq!(summary["stop_reason"], "interrupted");
    assert_stopped(&mut actor, "actor 0");
    assert_no_shared_memory(&config, &run);

    // The run continues from the final checkpoint, losing nothing.
    let mut resumed = start_learner("learner-2", dir.path(), &config, &run, &run_dir, &["--resume"]);
    let mut actor = start_actor("actor-0b", dir.path(), &config, &run, 0);
    assert_eq!(resumed.wait(LIMIT), Some(0), "{}", resumed.stderr());
    assert_eq!(resumed_from(&resumed), n, "resumed from the final checkpoint");
    assert_stopped(&mut actor, "actor 0 (second)");
    assert_eq!(verify_run(&config, &run_dir)["iterations"], "12");
    assert_no_shared_memory(&config, &run);
}

#[test]
fn an_actor_ends_cleanly_on_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[]);
    let run = unique_run_id("actor-term");
    let mut actor = start_actor("actor-0", dir.path(), &config, &run, 0);
    let start = std::time::Instant::now();
    while !actor.stderr().contains("waiting for the learner's weights") {
        assert!(actor.alive() && start.elapsed() < LIMIT, "the actor did not start: {}", actor.stderr());
        std::thread::sleep(Duration::from_millis(50));
    }
    actor.terminate();
    assert_eq!(actor.wait(LIMIT), Some(0), "{}", actor.stderr());
    assert_eq!(report(&actor)["end"], "terminated");
    assert_no_shared_memory(&config, &run);
}

#[test]
fn stale_shared_memory_of_a_run_whose_every_process_was_killed_does_not_block_it_again() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[("ppo.total_iterations", "10"), ("ppo.run.checkpoint_every_iterations", "2")],
    );
    let Run { id: run, dir: run_dir, mut learner, mut actors } = start_run(dir.path(), &config, "stale", 1, 3);
    actors[0].kill9();
    learner.kill9();
    let stale = run_shm_files(&config, &run);
    eprintln!("stale_shm_files {}", stale.len());
    assert!(!stale.is_empty(), "kill -9 of every process leaves the run's shared memory behind");

    // The same run id again, nothing cleaned by hand.
    let mut learner = start_learner("learner-2", dir.path(), &config, &run, &run_dir, &["--resume"]);
    let mut actor = start_actor("actor-0b", dir.path(), &config, &run, 0);
    assert_eq!(learner.wait(LIMIT), Some(0), "{}", learner.stderr());
    assert_stopped(&mut actor, "actor 0");
    assert_eq!(verify_run(&config, &run_dir)["iterations"], "10");
    assert_no_shared_memory(&config, &run);
}

/// Regression: an actor with an endless quota (the asynchronous lag policy)
/// never ran the dead-node cleanup while collecting, so a `kill -9`ed
/// learner's subscriber stayed "connected": the actor went on filling the
/// dead learner's queue and then sat in the publish, waiting for room,
/// for `transport.batch_send_timeout_ms` (here 10 minutes) per batch. Now
/// it notices within `cleanup_interval_ms`, stops collecting and waits.
#[test]
fn regression_an_asynchronous_actor_stops_collecting_when_the_learner_is_killed() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "1000"),
            // The lag policy: asynchronous, within transport.reject_older_than_versions = 2.
            ("training.max_policy_lag", "1"),
            ("transport.cleanup_interval_ms", "100"),
            ("transport.batch_send_timeout_ms", "600000"),
        ],
    );
    let Run { mut learner, mut actors, .. } = start_run(dir.path(), &config, "async-kill", 1, 3);
    let mut actor = actors.remove(0);
    learner.kill9();
    let start = std::time::Instant::now();
    while !actor.stderr().contains("the learner is gone") {
        assert!(actor.alive(), "the actor waits for a new learner: {}", actor.stderr());
        assert!(start.elapsed() < Duration::from_secs(60), "watchdog: the actor never noticed the dead learner");
        std::thread::sleep(Duration::from_millis(50));
    }
    let before = cpu_seconds(actor.pid());
    std::thread::sleep(Duration::from_secs(2));
    let share = (cpu_seconds(actor.pid()) - before) / 2.0;
    eprintln!("waiting_actor_cpu_fraction async {share:.4}");
    assert!(share < 0.5, "the actor used {share:.2} of a core after the learner died: it still collects");
    actor.terminate();
    assert_eq!(actor.wait(LIMIT), Some(0), "{}", actor.stderr());
}
