//! The asymmetric critic (`ppo.value_network.privileged_inputs`): the value
//! network sees the privileged entries after the normalised observation,
//! a bootstrap state takes its step's entries, and the policy the actors
//! run is the same network as without it (layout, fingerprint, input size).

mod common;

use grasp_learner::model::ActorCritic;
use grasp_learner::rollout::{Fragment, RolloutBatch};
use grasp_learner::trainer::Learner;
use grasp_protocol::config::{Config, PRIVILEGED_DIM};
use grasp_protocol::transport::EpisodeStats;

fn config(privileged: bool) -> Config {
    let mut config = common::report_config();
    config.ppo.value_network.privileged_inputs = privileged;
    config.ppo.reward_normalisation.enabled = false;
    config.ppo.discount = 0.5;
    config.ppo.gae_lambda = 0.8;
    config
}

#[test]
fn the_policy_is_the_same_network_with_or_without_a_privileged_critic() {
    let (plain, asymmetric) = (Learner::new(&config(false)), Learner::new(&config(true)));
    let dim = common::report_config().observation.preset.dim();
    assert_eq!(plain.model.policy_layout, asymmetric.model.policy_layout);
    assert_eq!(plain.model.policy_layout.fingerprint(), asymmetric.model.policy_layout.fingerprint());
    assert_eq!(asymmetric.model.policy_layout.observation_dim, dim, "the policy reads the observation only");
    assert_eq!(plain.model.policy_flat(), asymmetric.model.policy_flat(), "the same initial policy from the same seed");
    assert_eq!(plain.model.value_layout.input_dim, dim);
    assert_eq!(asymmetric.model.value_layout.input_dim, dim + PRIVILEGED_DIM);
}

/// V(s) = relu(hold_progress): the value network's only non-zero weights
/// read the last privileged entry (input column `1 + 3` of 5).
fn hold_learner() -> Learner {
    let mut learner = Learner::new(&config(true));
    let layout = learner.model.value_layout.clone();
    assert_eq!((layout.input_dim, layout.hidden_sizes.as_slice()), (1 + PRIVILEGED_DIM, &[5usize][..]));
    let mut value = vec![0.0f32; layout.param_count()];
    value[4] = 1.0; // fc1.weight[0][4]
    value[5 * 5 + 5] = 1.0; // fc2.weight[0], after fc1's 25 weights and 5 biases
    learner.model =
        ActorCritic::from_flat(learner.model.policy_layout.clone(), layout, &learner.model.policy_flat(), &value);
    learner
}

/// Steps: 0 (continues), 1 (truncated, bootstrap observation 0.9), 2
/// (terminated), 3 (fragment end, bootstrap observation 0.5); hold
/// progress 0.1 … 0.4, the other privileged entries 7, 8, 9 (which the
/// value network must not read in the hold's place).
fn fragment() -> Fragment {
    let privileged = (1..=4).flat_map(|k| [7.0, 8.0, 9.0, 0.1 * k as f32]).collect();
    Fragment { privileged, ..common::every_kind_of_step() }
}

#[test]
fn the_critic_reads_the_privileged_entries_and_a_bootstrap_takes_its_steps() {
    let mut learner = hold_learner();
    let batch = RolloutBatch { fragments: vec![fragment()], episodes: EpisodeStats::default() };
    let t = learner.compute_targets(&batch).unwrap();
    let hold = |k: usize| 0.1 * k as f32;
    // Each row: the normalised observation, then the step's privileged entries.
    assert_eq!(t.value_inputs.len(), 4 * (1 + PRIVILEGED_DIM));
    for (step, row) in t.value_inputs.chunks_exact(1 + PRIVILEGED_DIM).enumerate() {
        assert_eq!(row[0], t.normalised_observations[step]);
        assert_eq!(&row[1..], &[7.0, 8.0, 9.0, hold(step + 1)], "step {step}");
    }
    // V(s_t) = hold_t; V at the truncation's and the open end's bootstrap
    // states = their steps' hold (not the bootstrap observations' 0.9, 0.5).
    let (g, l) = (0.5, 0.8);
    let h = |k: usize| f64::from(hold(k));
    let a3 = 4.0 + g * h(4) - h(4);
    let a2 = 3.0 - h(3);
    let a1 = 2.0 + g * h(2) - h(2);
    let a0 = 1.0 + g * h(2) - h(1) + g * l * a1;
    for (i, e) in [a0, a1, a2, a3].iter().enumerate() {
        assert!((t.old_values[i] - h(i + 1)).abs() < 1e-6, "V(s_{i}) = {}", t.old_values[i]);
        assert!((t.advantages[i] - e).abs() < 1e-6, "step {i}: {} vs {e}", t.advantages[i]);
    }
}

#[test]
fn a_privileged_critic_refuses_fragments_without_privileged_entries() {
    let mut learner = hold_learner();
    let bare = Fragment { privileged: Vec::new(), ..fragment() };
    let batch = RolloutBatch { fragments: vec![bare], episodes: EpisodeStats::default() };
    let err = learner.compute_targets(&batch).unwrap_err().to_string();
    assert!(err.contains("privileged"), "{err}");
}

#[test]
fn a_privileged_critic_trains() {
    let mut learner = hold_learner();
    let batch = RolloutBatch { fragments: vec![fragment(); 8], episodes: EpisodeStats::default() };
    let before = learner.model.value_flat();
    learner.train_on(&batch, &mut || {}).unwrap();
    assert_ne!(before, learner.model.value_flat(), "the update moved the value network");
}
