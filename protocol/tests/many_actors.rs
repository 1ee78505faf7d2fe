//! Many actors on one learner, through real shared memory: a request sent
//! to every actor in turn reaches each of them, and a replay's batches say
//! so in their header.

use std::path::Path;
use std::time::Duration;

use grasp_protocol::config::{Config, PRIVILEGED_DIM};
use grasp_protocol::transport::{ActorPort, Control, LearnerPort, NormaliserStats, RunId, StepEnd, Wake};

fn config(edit: impl FnOnce(&mut Config)) -> Config {
    let mut c = Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml")).unwrap();
    edit(&mut c);
    c
}

#[test]
fn a_request_sent_to_every_actor_in_turn_reaches_each_even_with_a_control_queue_of_one() {
    // Regression: each actor's control queue held `control_queue` (8)
    // messages and every actor receives every message, so in a burst of one
    // request per actor the first ones were dropped before their actors
    // read them: at 32 actors an iteration waited training.collect_retry_s.
    let actors = 24;
    let config = config(|c| {
        c.transport.max_actors = actors;
        c.transport.control_queue = 1;
    });
    let run = RunId::new(&format!("fanout{}", std::process::id())).unwrap();
    let mut learner = LearnerPort::connect(&config, &run).unwrap();
    let mut ports: Vec<ActorPort> = (0..actors as u32).map(|a| ActorPort::connect(&config, &run, a).unwrap()).collect();
    for a in 0..actors as u32 {
        learner.send_collect(a, 1, u64::from(a) + 1).unwrap();
    }
    for (a, port) in ports.iter_mut().enumerate() {
        let mut got = Vec::new();
        while let Some(control) = port.poll_control().unwrap() {
            got.push(control);
        }
        let own: Vec<_> = got
            .iter()
            .filter_map(|c| match c {
                Control::Collect { policy_version, batches } => Some((*policy_version, *batches)),
                _ => None,
            })
            .collect();
        assert_eq!(own, vec![(1, a as u64 + 1)], "actor {a} got {got:?}");
    }
}

#[test]
fn a_replay_ports_batches_carry_the_replayed_flag_and_a_physics_ports_do_not() {
    let config = config(|_| {});
    let run = RunId::new(&format!("replayflag{}", std::process::id())).unwrap();
    let mut learner = LearnerPort::connect(&config, &run).unwrap();
    let mut physics = ActorPort::connect(&config, &run, 0).unwrap();
    let mut replay = ActorPort::connect(&config, &run, 1).unwrap();
    replay.mark_replayed();
    learner.publish_weights(1, 0xabc, &NormaliserStats::default(), &[0.5; 8]).unwrap();
    for port in [&mut physics, &mut replay] {
        let version = port.latest_weights().unwrap().expect("weights arrived").policy_version();
        let mut batch = port.begin_batch(version).unwrap();
        while !batch.is_full() {
            batch.push(&[0.1], [0.0; PRIVILEGED_DIM], [0.0, 0.0], -1.0, -1.0, StepEnd::Continues).unwrap();
        }
        batch.publish(&[0.2]).unwrap();
    }
    let mut flags = Vec::new();
    while flags.len() < 2 {
        assert_eq!(learner.wait(Duration::from_secs(10)).unwrap(), Wake::Events);
        while let Some(b) = learner.receive().unwrap() {
            flags.push((b.header().actor_id, b.header().replayed));
        }
    }
    flags.sort();
    assert_eq!(flags, vec![(0, 0), (1, 1)]);
    assert_eq!(learner.stats().rejected.total(), 0);
}
