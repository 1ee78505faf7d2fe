//! The learner knows which actors are alive now
//! ([`LearnerPort::live_actor_ids`]): two actor processes connect, one is
//! `kill -9`ed and leaves the set as soon as its process is gone, before
//! anyone cleaned its resources (its batch publisher still counts as
//! connected then), and a restarted one is back.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::transport::cleanup::node_census;
use grasp_protocol::transport::namespace::iceoryx2_config;
use grasp_protocol::transport::{LearnerPort, NormaliserStats, RunId};
use grasp_tests::{ipc_peer, run_shm_files, unique_run_id, write_test_config, JsonPeer};

const LIMIT: Duration = Duration::from_secs(60);

/// Serves joining actors (the learner must act for a late subscriber to
/// get the weights) until `ids` are alive and subscribed. Watchdog: `LIMIT`.
fn serve_until_live(learner: &mut LearnerPort, ids: &BTreeSet<u32>) {
    let start = Instant::now();
    while learner.live_actor_ids() != *ids || learner.weights_subscribers() < ids.len() {
        assert!(start.elapsed() < LIMIT, "watchdog: live actors {:?}, expected {ids:?}", learner.live_actor_ids());
        learner.wait(Duration::from_millis(10)).unwrap();
    }
    learner.serve_late_joiners();
}

fn actor(config: &std::path::Path, run: &str, id: &str) -> JsonPeer {
    ipc_peer(&format!("actor {id}"), config, run, &["actor", "--id", id, "--batches", "0"])
}

#[test]
fn a_killed_actor_leaves_the_live_set_before_it_is_cleaned_and_a_restarted_one_comes_back() {
    let dir = tempfile::tempdir().unwrap();
    // Nobody removes dead processes' resources during the test (the
    // first cleanup runs at once, the next in 10 minutes): the set must not
    // depend on the cleanup.
    let config_path = write_test_config(dir.path(), &[("transport.cleanup_interval_ms", "600000")]);
    let config = Config::load(&config_path).unwrap();
    let run = unique_run_id("live");
    let run_id = RunId::new(&run).unwrap();
    let mut learner = LearnerPort::connect(&config, &run_id).unwrap();
    assert!(learner.live_actor_ids().is_empty());
    learner.publish_weights(1, 0x5eed, &NormaliserStats::default(), &[0.5; 8]).unwrap();

    let mut steady = actor(&config_path, &run, "0");
    let mut doomed = actor(&config_path, &run, "1");
    let both = BTreeSet::from([0, 1]);
    serve_until_live(&mut learner, &both);
    for peer in [&mut steady, &mut doomed] {
        peer.next_event("weights", LIMIT);
    }
    let calls = 1000;
    let start = Instant::now();
    for _ in 0..calls {
        assert_eq!(learner.live_actor_ids(), both);
    }
    eprintln!("live_actor_ids with 3 nodes: {:.1} us per call", start.elapsed().as_secs_f64() * 1e6 / calls as f64);

    doomed.kill9();
    let start = Instant::now();
    while learner.live_actor_ids() != BTreeSet::from([0]) {
        assert!(start.elapsed() < LIMIT, "watchdog: the killed actor stays live: {:?}", learner.live_actor_ids());
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("the killed actor left the live set after {:?}", start.elapsed());
    let census = node_census(&iceoryx2_config(&config.transport, &run_id));
    assert!(census.dead.contains(&"actor-1".to_owned()), "not cleaned yet, only dead: {census:?}");
    assert_eq!(learner.connected_actors(), 2, "its publisher counts until cleaned; the live set does not wait");

    // A restarted actor 1 (its node's creation cleans the dead one) is live again.
    let mut restarted = actor(&config_path, &run, "1");
    serve_until_live(&mut learner, &both);
    restarted.next_event("weights", LIMIT);

    learner.send_stop().unwrap();
    for peer in [&mut steady, &mut restarted] {
        peer.next_event("stopped", LIMIT);
        assert_eq!(peer.wait(LIMIT), Some(0), "{}", peer.stderr());
    }
    assert!(learner.live_actor_ids().is_empty(), "{:?}", learner.live_actor_ids());
    drop(learner);
    let left = run_shm_files(&config_path, &run);
    assert!(left.is_empty(), "every process of the run ended, yet its files stay in /dev/shm: {left:?}");
}
