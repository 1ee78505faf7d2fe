//! The learner wires GAE to the right successor values: V(bootstrap
//! observation) at a truncation and at an open fragment end, 0 after a
//! termination, V(next observation) elsewhere. The value network is set to
//! V(s) = max(s, 0) so every value is known by hand.

mod common;

use grasp_learner::model::ActorCritic;
use grasp_learner::rollout::{Bootstrap, Fragment, RolloutBatch};
use grasp_learner::trainer::Learner;
use grasp_protocol::transport::EpisodeStats;

/// A learner with V(s) = relu(s), γ = 0.5, λ = 0.8, the given
/// `ppo.bootstrap_truncated` and reward scaling.
fn relu_learner(bootstrap_truncated: bool, scale_rewards: bool) -> Learner {
    let mut config = common::report_config();
    config.ppo.bootstrap_truncated = bootstrap_truncated;
    config.ppo.reward_normalisation.enabled = scale_rewards;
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
    learner
}

/// How a step of [`fragment`] ends.
#[derive(Clone, Copy, PartialEq)]
enum End {
    Continues,
    Terminated,
    Truncated,
}

/// A fragment of `actor` made by weights `version`, with one-entry
/// observations: each step is (observation, reward, end); bootstraps are
/// (step, observation).
fn fragment(
    actor: u32,
    continues_previous: bool,
    version: u64,
    steps: &[(f32, f32, End)],
    bootstraps: &[(usize, f32)],
) -> Fragment {
    let n = steps.len();
    Fragment {
        actor_id: actor,
        continues_previous,
        observations: steps.iter().map(|s| s.0).collect(),
        privileged: Vec::new(),
        actions: vec![0.0; 2 * n],
        log_probs: vec![-1.0; n],
        rewards: steps.iter().map(|s| s.1).collect(),
        terminated: steps.iter().map(|s| s.2 == End::Terminated).collect(),
        truncated: steps.iter().map(|s| s.2 == End::Truncated).collect(),
        policy_versions: vec![version; n],
        bootstraps: bootstraps.iter().map(|&(step, o)| Bootstrap { step, observation: vec![o] }).collect(),
    }
}

/// The targets of [`relu_learner`] for [`every_kind_of_step`].
fn targets(bootstrap_truncated: bool) -> grasp_learner::trainer::Targets {
    let mut learner = relu_learner(bootstrap_truncated, false);
    let batch = RolloutBatch { fragments: vec![common::every_kind_of_step()], episodes: EpisodeStats::default() };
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

/// Three fragments of two actors in one batch: each fragment's GAE uses its
/// own values and bootstraps (the flattened offsets must not slip from one
/// fragment to the next), no advantage carries across a fragment boundary,
/// and the reward scaler's running return is kept per actor stream, carried
/// into the actor's next fragment only.
#[test]
fn several_fragments_of_several_actors_get_their_own_values_bootstraps_and_reward_streams() {
    let (g, l) = (0.5, 0.8);
    // Actor 0: two steps, open end (bootstrap 0.6); actor 1: truncated at
    // step 0 (bootstrap 0.7), open end (bootstrap 0.8); actor 0 again,
    // carrying on its stream: one step, open end (bootstrap 0.65).
    use End::{Continues as C, Truncated as T};
    let a = fragment(0, false, 3, &[(0.1, 1.0, C), (0.2, 2.0, C)], &[(1, 0.6)]);
    let b = fragment(1, false, 2, &[(0.3, 3.0, T), (0.4, 4.0, C), (0.5, 5.0, C)], &[(0, 0.7), (2, 0.8)]);
    let c = fragment(0, true, 3, &[(0.6, 6.0, C)], &[(0, 0.65)]);
    let batch = RolloutBatch { fragments: vec![a, b, c], episodes: EpisodeStats::default() };
    let mut learner = relu_learner(true, false);
    learner.policy_version = 3;
    let t = learner.compute_targets(&batch).unwrap();
    let a1 = 2.0 + g * v(0.6) - v(0.2);
    let a0 = 1.0 + g * v(0.2) - v(0.1) + g * l * a1;
    let b2 = 5.0 + g * v(0.8) - v(0.5);
    let b1 = 4.0 + g * v(0.5) - v(0.4) + g * l * b2;
    let b0 = 3.0 + g * v(0.7) - v(0.3);
    let c0 = 6.0 + g * v(0.65) - v(0.6);
    for (i, e) in [a0, a1, b0, b1, b2, c0].iter().enumerate() {
        assert!((t.advantages[i] - e).abs() < 1e-6, "step {i}: {} vs {e}", t.advantages[i]);
    }
    assert_eq!(t.policy_lag_max, 1, "actor 1's samples are one version old");
    assert!((t.policy_lag_mean - 3.0 / 6.0).abs() < 1e-12);

    // With reward scaling, the discounted return G runs per actor: actor 0's
    // carries from its first fragment into its third, actor 1's restarts
    // after its truncation.
    let mut scaled = relu_learner(true, true);
    scaled.compute_targets(&batch).unwrap();
    let actor0 = g * (g * 1.0 + 2.0) + 6.0;
    let actor1 = g * 4.0 + 5.0;
    assert!((scaled.reward_scaler.returns[&0] - actor0).abs() < 1e-12, "{:?}", scaled.reward_scaler.returns);
    assert!((scaled.reward_scaler.returns[&1] - actor1).abs() < 1e-12, "{:?}", scaled.reward_scaler.returns);
}

/// log π(a_t|s_t) of `fragment`'s actions under `learner`'s current policy,
/// on observations normalised as the learner normalises them.
fn own_log_probs(learner: &Learner, fragment: &Fragment) -> Vec<f32> {
    let n = fragment.len() as i64;
    let mut observations = fragment.observations.clone();
    learner.observation_normalisation.normalise_rows(&mut observations);
    let observations = tch::Tensor::from_slice(&observations).view([n, -1]);
    let actions = tch::Tensor::from_slice(&fragment.actions).view([n, -1]);
    let (mean, log_std) = learner.model.policy_forward(&observations);
    grasp_learner::model::flat(&grasp_learner::model::gaussian_log_prob(&mean, &log_std, &actions))
}

/// With `ppo.off_policy_correction = "vtrace"` the learner weighs each step
/// by π/μ, π its own current policy on the batch's actions and μ the stored
/// behaviour log-probability: samples of its own policy get GAE's value
/// targets; samples whose μ was twice as likely (π/μ = 0.5, below ρ̄ = c̄ = 1)
/// get, at each step where the trace is cut (steps 1-3 here), V + 0.5·δ as
/// the target and 0.5·δ as the advantage.
#[test]
fn vtrace_weighs_each_step_by_the_learners_own_policy_over_the_stored_behaviour_policy() {
    let gae_targets = targets(true);
    let vtrace_learner = || {
        let mut learner = relu_learner(true, false);
        learner.config.ppo.off_policy_correction = grasp_protocol::config::OffPolicyCorrection::Vtrace;
        learner
    };
    let mut on_policy = common::every_kind_of_step();
    on_policy.log_probs = own_log_probs(&vtrace_learner(), &on_policy);
    let batch = RolloutBatch { fragments: vec![on_policy.clone()], episodes: EpisodeStats::default() };
    let t = vtrace_learner().compute_targets(&batch).unwrap();
    for i in 0..4 {
        assert!(
            (t.returns[i] - gae_targets.returns[i]).abs() < 1e-5,
            "step {i}: {} vs {}",
            t.returns[i],
            gae_targets.returns[i]
        );
    }

    let mut stale = on_policy;
    stale.log_probs.iter_mut().for_each(|l| *l += 2.0f32.ln());
    let batch = RolloutBatch { fragments: vec![stale], episodes: EpisodeStats::default() };
    let t = vtrace_learner().compute_targets(&batch).unwrap();
    for i in 1..4 {
        let delta = gae_targets.advantages[i];
        let expected = gae_targets.old_values[i] + 0.5 * delta;
        assert!((t.returns[i] - expected).abs() < 1e-5, "step {i}: {} vs {expected}", t.returns[i]);
        assert!((t.advantages[i] - 0.5 * delta).abs() < 1e-5, "step {i}: {} vs {}", t.advantages[i], 0.5 * delta);
    }
}
