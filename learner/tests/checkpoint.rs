//! Checkpoints round-trip exactly, and a checkpoint from another config, or a
//! truncated, corrupted or mismatched file, is refused with a clear error
//! and never half-loaded.

mod common;

use std::path::{Path, PathBuf};

use grasp_learner::checkpoint::{self, CheckpointLoadError};
use grasp_learner::rollout::RolloutSource;
use grasp_learner::toy::PointReachSource;
use grasp_learner::trainer::Learner;
use grasp_protocol::config::Config;
use grasp_protocol::policy::PolicySnapshot;

/// A learner after three iterations (moments, statistics and versions all non-trivial).
fn trained(config: &Config) -> Learner {
    let mut learner = Learner::new(config);
    let mut source = PointReachSource::new(4, config.observation.preset.dim(), 1);
    source.publish_policy(&learner.snapshot()).unwrap();
    for _ in 0..3 {
        learner.iterate(&mut source).unwrap();
    }
    learner
}

fn saved(dir: &Path, config: &Config) -> (Learner, PathBuf) {
    let learner = trained(config);
    let json = checkpoint::save(&learner, dir, Some(-1.5)).unwrap();
    (learner, json)
}

#[test]
fn round_trip_restores_every_part_of_the_learner() {
    let dir = tempfile::tempdir().unwrap();
    let config = common::report_config();
    let (learner, json) = saved(dir.path(), &config);
    let back = checkpoint::load(&json, &config).unwrap();
    assert_eq!(back.iteration, 3);
    assert_eq!(back.policy_version, learner.policy_version);
    assert_eq!(back.env_steps, learner.env_steps);
    assert_eq!(back.model.policy_flat(), learner.model.policy_flat());
    assert_eq!(back.model.value_flat(), learner.model.value_flat());
    assert_eq!(back.adam.steps, learner.adam.steps);
    let moments = |l: &Learner| {
        let flat = grasp_learner::model::flat;
        (
            l.adam.first_moments.iter().map(flat).collect::<Vec<_>>(),
            l.adam.second_moments.iter().map(flat).collect::<Vec<_>>(),
        )
    };
    let (first, second) = moments(&learner);
    assert!(first[0].iter().any(|m| *m != 0.0) && second[0].iter().any(|v| *v != 0.0));
    assert_eq!(moments(&back), (first, second));
    assert_eq!(back.observation_normalisation, learner.observation_normalisation);
    assert_eq!(back.reward_scaler.statistics, learner.reward_scaler.statistics);
    // The actors' loader reads the same file without libtorch.
    let snapshot = PolicySnapshot::load(&json.with_extension("safetensors")).unwrap();
    assert_eq!(snapshot, learner.snapshot());
    // The metadata is JSON with the documented fields.
    let meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in ["iteration", "policy_version", "env_steps", "observation_statistics", "config", "score"] {
        assert!(meta.get(key).is_some(), "metadata has no {key}");
    }
}

#[test]
fn a_checkpoint_from_another_config_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let config = common::report_config();
    let (_, json) = saved(dir.path(), &config);
    let mut other = config.clone();
    other.ppo.policy_network.hidden_sizes = vec![7];
    let err = checkpoint::load(&json, &other).unwrap_err();
    assert!(matches!(err, CheckpointLoadError::ConfigMismatch { .. }), "{err}");
    assert!(err.to_string().contains("ppo"), "the message names the section: {err}");
    let mut other = config.clone();
    other.episode.time_limit_s += 1.0;
    let err = checkpoint::load(&json, &other).unwrap_err();
    assert!(err.to_string().contains("episode"), "{err}");
}

#[test]
fn truncated_corrupted_and_mismatched_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let config = common::report_config();
    let (_, json) = saved(dir.path(), &config);
    let weights = json.with_extension("safetensors");
    let good_weights = std::fs::read(&weights).unwrap();
    let good_json = std::fs::read(&json).unwrap();

    // Truncated weights.
    std::fs::write(&weights, &good_weights[..good_weights.len() - 10]).unwrap();
    let err = checkpoint::load(&json, &config).unwrap_err();
    assert!(matches!(err, CheckpointLoadError::Weights { .. }), "{err}");
    assert!(err.to_string().contains("truncated"), "{err}");

    // One flipped bit inside the tensor data.
    let mut flipped = good_weights.clone();
    let at = flipped.len() - 20;
    flipped[at] ^= 0x01;
    std::fs::write(&weights, &flipped).unwrap();
    let err = checkpoint::load(&json, &config).unwrap_err();
    assert!(err.to_string().contains("corrupted"), "{err}");

    // Truncated metadata.
    std::fs::write(&weights, &good_weights).unwrap();
    std::fs::write(&json, &good_json[..good_json.len() / 2]).unwrap();
    let err = checkpoint::load(&json, &config).unwrap_err();
    assert!(matches!(err, CheckpointLoadError::Metadata { .. }), "{err}");

    // A valid weights file of another checkpoint beside this record.
    std::fs::write(&json, &good_json).unwrap();
    let other_dir = tempfile::tempdir().unwrap();
    let mut other_config = config.clone();
    other_config.ppo.seed += 1;
    let (_, other_json) = saved(other_dir.path(), &other_config);
    std::fs::copy(other_json.with_extension("safetensors"), &weights).unwrap();
    let err = checkpoint::load(&json, &config).unwrap_err();
    assert!(matches!(err, CheckpointLoadError::Content { .. }), "{err}");

    // A foreign file where the weights should be.
    std::fs::write(&weights, b"not a checkpoint at all").unwrap();
    assert!(checkpoint::load(&json, &config).is_err());

    // With both files restored it loads again: nothing above changed state.
    std::fs::write(&weights, &good_weights).unwrap();
    assert!(checkpoint::load(&json, &config).is_ok());
}
