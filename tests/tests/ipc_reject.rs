//! What the learner receives is checked: corrupted and foreign batches are
//! rejected with their reason and counted, the learner goes on, and the
//! valid batches around them are accepted. A process with another
//! observation preset is refused when it connects, with an error that
//! names both protocols.

use std::time::Duration;

use grasp_tests::{ipc_peer, run_shm_files, unique_run_id, write_test_config};

const LIMIT: Duration = Duration::from_secs(60);

#[test]
fn corrupted_and_foreign_batches_are_rejected_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_test_config(dir.path(), &[]);
    let run = unique_run_id("reject");
    let kinds =
        "valid,fingerprint,nan,infinite,action,dim,count,short,flags,episodes,future,actor_id,valid,duplicate,host,port0";
    let mut learner = ipc_peer("learner", &config, &run, &["learner", "--accepted", "2", "--rejected", "14"]);
    learner.next_event("ready", LIMIT);
    let mut forger = ipc_peer("forger", &config, &run, &["forger", "--id", "0", "--kinds", kinds]);

    let summary = learner.next_event("summary", LIMIT);
    assert_eq!(summary["accepted"], 2, "{summary}");
    let rejected = &summary["rejected"];
    let expected = [
        ("fingerprint", 1),
        ("not_finite", 2),
        ("action_range", 1),
        ("malformed", 2),
        ("size", 2),
        ("episode_stats", 1),
        ("future_policy", 1),
        ("actor_id", 1),
        ("duplicate", 1),
        ("stale_policy", 0),
        ("origin", 2),
    ];
    for (kind, n) in expected {
        assert_eq!(rejected[kind], n, "rejected {kind}: {summary}");
    }
    assert_eq!(summary["rejected_total"], 14, "{summary}");
    // Each rejection was logged with its reason.
    assert_eq!(learner.wait(LIMIT), Some(0), "{}", learner.stderr());
    let log = learner.stderr();
    assert_eq!(log.matches("rejected a batch").count(), 14, "{log}");
    assert!(log.contains("another build or observation preset"), "{log}");
    forger.say("exit");
    assert_eq!(forger.wait(LIMIT), Some(0), "{}", forger.stderr());
    let left = run_shm_files(&config, &run);
    assert!(left.is_empty(), "the run's processes ended cleanly, yet its files stay in /dev/shm: {left:?}");
}

#[test]
fn a_process_with_another_preset_is_refused_on_connect() {
    let dir = tempfile::tempdir().unwrap();
    let report = write_test_config(dir.path(), &[]);
    let full_dir = dir.path().join("full");
    std::fs::create_dir(&full_dir).unwrap();
    let full = write_test_config(&full_dir, &[("observation.preset", "\"full\"")]);
    let run = unique_run_id("foreign");
    let mut learner = ipc_peer("learner", &report, &run, &["learner"]);
    learner.next_event("ready", LIMIT);

    let mut actor = ipc_peer("actor with preset full", &full, &run, &["actor", "--id", "0", "--batches", "1"]);
    assert_eq!(actor.wait(LIMIT), Some(2), "the foreign actor must fail to connect");
    let err = actor.stderr();
    assert!(err.contains("refused"), "{err}");
    assert!(err.contains("another protocol"), "{err}");
    assert!(err.contains("grasp.observation_preset=full"), "names this process's preset: {err}");
    assert!(err.contains("grasp.observation_preset=report"), "names the run's preset: {err}");

    learner.say("stop");
    let summary = learner.next_event("summary", LIMIT);
    assert_eq!(summary["accepted"], 0, "{summary}");
    assert_eq!(learner.wait(LIMIT), Some(0), "{}", learner.stderr());
    let left = run_shm_files(&report, &run);
    assert!(left.is_empty(), "the run's processes ended cleanly, yet its files stay in /dev/shm: {left:?}");
}
