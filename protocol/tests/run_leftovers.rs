//! A run whose ports are all dropped leaves nothing behind: not in
//! `/dev/shm` (iceoryx2 keeps the run's 16-byte node counter,
//! `<prefix>…_node.<version>.global_mgmt`, unless the last node removes it)
//! and not in `/tmp/iceoryx2`.

use std::path::Path;
use std::time::Duration;

use grasp_protocol::config::{Config, PRIVILEGED_DIM};
use grasp_protocol::transport::namespace::run_prefix;
use grasp_protocol::transport::node::open_node;
use grasp_protocol::transport::services::{Contract, RunServices};
use grasp_protocol::transport::{ActorPort, LearnerPort, NormaliserStats, RunId, StepEnd, Wake};

fn config() -> Config {
    Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml")).unwrap()
}

/// The files under `folder` (recursively) whose names start with `prefix`.
fn files_with_prefix(folder: &Path, prefix: &str) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(folder) else { return found };
    for entry in entries.filter_map(Result::ok) {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(prefix) {
            found.push(entry.path().display().to_string());
        }
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            found.extend(files_with_prefix(&entry.path(), prefix));
        }
    }
    found
}

/// This run's files in `/dev/shm` and `/tmp/iceoryx2`.
fn leftovers(config: &Config, run: &RunId) -> Vec<String> {
    let prefix = run_prefix(&config.transport, run);
    let mut found = files_with_prefix(Path::new("/dev/shm"), &prefix);
    found.extend(files_with_prefix(Path::new("/tmp/iceoryx2"), &prefix));
    found
}

/// Regression: the ports left the run's node counter in `/dev/shm` (one
/// file per run; only the actor and learner binaries removed it, at their
/// end), so every test and benchmark run added one.
#[test]
fn regression_the_runs_last_port_to_drop_leaves_nothing_behind() {
    let config = config();
    let run = RunId::new(&format!("leftovers{}", std::process::id())).unwrap();
    let mut learner = LearnerPort::connect(&config, &run).unwrap();
    let mut actor = ActorPort::connect(&config, &run, 0).unwrap();
    learner.publish_weights(1, 0xabc, &NormaliserStats::default(), &[0.5; 8]).unwrap();
    let version = actor.latest_weights().unwrap().expect("weights arrived").policy_version();
    let mut batch = actor.begin_batch(version).unwrap();
    batch.push(&[0.1], [0.0; PRIVILEGED_DIM], [0.0, 0.0], -1.0, -1.0, StepEnd::Continues).unwrap();
    batch.publish(&[0.1]).unwrap();
    assert_eq!(learner.wait(Duration::from_secs(10)).unwrap(), Wake::Events);
    drop(learner.receive().unwrap().expect("a valid batch"));
    let while_running = leftovers(&config, &run);
    assert!(
        while_running.iter().any(|f| f.ends_with(".global_mgmt")),
        "the run's node counter exists while it runs (else this test sees nothing): {while_running:?}"
    );

    // The actor is not the last: the learner's node still needs the counter.
    drop(actor);
    let with_the_learner = leftovers(&config, &run);
    assert!(with_the_learner.iter().any(|f| f.ends_with(".global_mgmt")), "{with_the_learner:?}");

    drop(learner);
    let left = leftovers(&config, &run);
    assert!(left.is_empty(), "the run's last port was dropped, yet its files stay: {left:?}");
}

/// A process that opens a node and services without a port (a test's
/// forger, a monitor) leaves nothing behind either, also when it gives up
/// half-way.
#[test]
fn a_bare_node_with_services_leaves_nothing_behind() {
    let config = config();
    let run = RunId::new(&format!("barenode{}", std::process::id())).unwrap();
    let node = open_node(&config.transport, &run, "monitor").unwrap();
    let services = RunServices::open(&node, &Contract::new(&config)).unwrap();
    assert!(!leftovers(&config, &run).is_empty(), "the node and services have files while open");
    drop(services);
    drop(node);
    let left = leftovers(&config, &run);
    assert!(left.is_empty(), "{left:?}");
}
