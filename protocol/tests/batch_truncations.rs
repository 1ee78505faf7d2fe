//! Time-limit cut-offs through real shared memory: each truncated step's
//! next observation reaches the learner in the batch header, in order, and
//! a batch refuses more cut-offs than its header carries.

use std::path::Path;
use std::time::Duration;

use grasp_protocol::config::{Config, PRIVILEGED_DIM};
use grasp_protocol::transport::{
    ActorPort, EpisodeSummary, LearnerPort, NormaliserStats, RunId, StepEnd, Wake, WriteBatchError,
    MAX_TRUNCATIONS_PER_BATCH,
};

fn config() -> Config {
    Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml")).unwrap()
}

fn episode() -> EpisodeSummary {
    EpisodeSummary { episode_return: -6.0, length_steps: 120, success: false }
}

#[test]
fn truncated_next_observations_arrive_in_order_and_a_batch_holds_at_most_its_table() {
    let config = config();
    let run = RunId::new(&format!("trunc{}", std::process::id())).unwrap();
    let mut learner = LearnerPort::connect(&config, &run).unwrap();
    let mut actor = ActorPort::connect(&config, &run, 0).unwrap();
    learner.publish_weights(1, 0xabc, &NormaliserStats::default(), &[0.5; 8]).unwrap();
    let version = actor.latest_weights().unwrap().expect("weights arrived").policy_version();

    // Every 16th step is cut off by the time limit: 16 cut-offs in 256 steps.
    let mut batch = actor.begin_batch(version).unwrap();
    let mut k = 0;
    while !batch.is_full() {
        let i = batch.len();
        let observation = [i as f32 * 0.01];
        if i % 16 == 15 {
            let next = [100.0 + k as f32];
            k += 1;
            batch
                .push(
                    &observation,
                    [0.0; PRIVILEGED_DIM],
                    [0.0, 0.0],
                    -1.0,
                    -1.0,
                    StepEnd::Truncated { next_observation: &next, episode: episode() },
                )
                .unwrap();
        } else {
            batch.push(&observation, [0.0; PRIVILEGED_DIM], [0.0, 0.0], -1.0, -1.0, StepEnd::Continues).unwrap();
        }
    }
    assert_eq!(k, MAX_TRUNCATIONS_PER_BATCH);
    batch.publish(&[0.5]).unwrap();

    assert_eq!(learner.wait(Duration::from_secs(10)).unwrap(), Wake::Events);
    let received = learner.receive().unwrap().expect("a valid batch");
    let header = received.header();
    assert_eq!(header.truncations as usize, MAX_TRUNCATIONS_PER_BATCH);
    assert_eq!(header.episodes.episodes as usize, MAX_TRUNCATIONS_PER_BATCH);
    let truncated: Vec<usize> =
        received.transitions().iter().enumerate().filter(|(_, t)| t.truncated == 1).map(|(i, _)| i).collect();
    assert_eq!(truncated, (0..16).map(|k| 16 * k + 15).collect::<Vec<_>>());
    for (k, next) in header.truncated_next_observations.iter().enumerate() {
        assert_eq!(next[0], 100.0 + k as f32, "entry {k}");
        assert!(next[1..].iter().all(|v| *v == 0.0), "entry {k} is zero beyond the preset's dimension");
    }
    drop(received);

    // One cut-off more than the table holds is refused, and the batch can
    // still be sent with what it has.
    let mut batch = actor.begin_batch(version).unwrap();
    let cut = StepEnd::Truncated { next_observation: &[1.0], episode: episode() };
    for _ in 0..MAX_TRUNCATIONS_PER_BATCH {
        batch.push(&[0.0], [0.0; PRIVILEGED_DIM], [0.0, 0.0], -1.0, -1.0, cut).unwrap();
    }
    let err = batch.push(&[0.0], [0.0; PRIVILEGED_DIM], [0.0, 0.0], -1.0, -1.0, cut).unwrap_err();
    assert!(matches!(err, WriteBatchError::TooManyTruncations { max: MAX_TRUNCATIONS_PER_BATCH }), "{err}");
    assert!(err.to_string().contains("episode.time_limit_s"), "{err}");
    assert_eq!(batch.len(), MAX_TRUNCATIONS_PER_BATCH);
    batch.publish(&[0.0]).unwrap();
    assert_eq!(learner.wait(Duration::from_secs(10)).unwrap(), Wake::Events);
    let received = learner.receive().unwrap().expect("the shorter batch is valid");
    assert_eq!(received.header().transitions as usize, MAX_TRUNCATIONS_PER_BATCH);
    assert_eq!(learner.stats().rejected.total(), 0);
}
