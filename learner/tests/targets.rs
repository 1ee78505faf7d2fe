//! The learner wires GAE to the right successor values: V(bootstrap
//! observation) at a truncation and at an open fragment end, 0 after a
//! termination, V(next observation) elsewhere. The value network is set to
//! V(s) = max(s, 0) so every value is known by hand.

mod common;

use grasp_learner::model::ActorCritic;
use grasp_learner::rollout::{Bootstrap, Fragment, RolloutBatch};
use grasp_learner::trainer::Learner;

/// A learner with V(s) = relu(s), γ = 0.5, λ = 0.8, no reward scaling, and
/// the given `ppo.bootstrap_truncated`; its targets for [`fragment`].
fn targets(bootstrap_truncated: bool) -> grasp_learner::trainer::Targets {
    let mut config = common::report_config();
    config.ppo.bootstrap_truncated = bootstrap_truncated;
    config.ppo.reward_normalisation.enabled = false;
    config.ppo.discount = 0.5;
    config.ppo.gae_lambda = 0.8;
    let mut learner = Learner::new(&config);
    // Value 1 -> 5 (ReLU) -> 1 with only fc1.weight[0] = 1 and fc2.weight[0] = 1: V(s) = relu(s).
    let mut value = vec![0.0f32; learner.model.value_layout.param_count()];
    value[0] = 1.0;
    value[10] = 1.0;
    learner.model = ActorCritic::from_flat(
        learner.model.policy_layout.clone(),
        learner.model.value_layout.clone(),
        &learner.model.policy_flat(),
        &value,
    );
    // Steps: 0 (continues), 1 (truncated, bootstrap 0.9), 2 (terminated),
    // 3 (fragment end, bootstrap 0.5).
    let fragment = Fragment {
        env_id: 0,
        observations: vec![0.1, 0.2, 0.3, 0.4],
        actions: vec![0.0; 8],
        log_probs: vec![-1.0; 4],
        rewards: vec![1.0, 2.0, 3.0, 4.0],
        terminated: vec![false, false, true, false],
        truncated: vec![false, true, false, false],
        policy_versions: vec![0; 4],
        bootstraps: vec![Bootstrap { step: 1, observation: vec![0.9] }, Bootstrap { step: 3, observation: vec![0.5] }],
    };
    let batch = RolloutBatch { fragments: vec![fragment], episodes: vec![] };
    learner.compute_targets(&batch).unwrap()
}

/// Observations pass through a count-0 normaliser: V(x) = x / sqrt(1 + 1e-8).
fn v(x: f64) -> f64 {
    x / (1.0f64 + 1e-8).sqrt()
}

#[test]
fn gae_bootstraps_at_truncations_and_fragment_ends_and_not_after_terminations() {
    let t = targets(true);
    let (g, l) = (0.5, 0.8);
    let a3 = 4.0 + g * v(0.5) - v(0.4);
    let a2 = 3.0 - v(0.3);
    let a1 = 2.0 + g * v(0.9) - v(0.2);
    let a0 = 1.0 + g * v(0.2) - v(0.1) + g * l * a1;
    let expected = [a0, a1, a2, a3];
    for (i, e) in expected.iter().enumerate() {
        assert!((t.advantages[i] - e).abs() < 1e-6, "step {i}: {} vs {e}", t.advantages[i]);
        assert!((t.old_values[i] - v(0.1 * (i + 1) as f64)).abs() < 1e-6, "V(s_{i}) = {}", t.old_values[i]);
        assert!((t.returns[i] - (t.advantages[i] + t.old_values[i])).abs() < 1e-12);
    }
}

#[test]
fn without_bootstrap_truncated_a_time_limit_ends_the_episode_like_a_termination() {
    let t = targets(false);
    let (g, l) = (0.5, 0.8);
    // Step 1 (truncated) is now worth r − V(s) alone; the open fragment end still bootstraps.
    let a3 = 4.0 + g * v(0.5) - v(0.4);
    let a2 = 3.0 - v(0.3);
    let a1 = 2.0 - v(0.2);
    let a0 = 1.0 + g * v(0.2) - v(0.1) + g * l * a1;
    for (i, e) in [a0, a1, a2, a3].iter().enumerate() {
        assert!((t.advantages[i] - e).abs() < 1e-6, "step {i}: {} vs {e}", t.advantages[i]);
    }
}
