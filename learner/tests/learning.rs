//! PPO learns the in-process point-reaching task (grasp_learner::toy): from a
//! near-zero initial mean action, within a fixed number of iterations and a
//! fixed seed, the mean action reaches the target in at least 90% of 200
//! fresh evaluation episodes (a random policy reaches it in far fewer; the
//! test checks that too, so it cannot pass by accident).

mod common;

use grasp_learner::rollout::RolloutSource;
use grasp_learner::toy::{evaluate_mean_action, PointReachSource};
use grasp_learner::trainer::{set_torch_threads, Learner};

/// Iterations the learner gets.
const ITERATIONS: u64 = 120;
/// Required success rate of the mean action.
const REQUIRED_SUCCESS: f64 = 0.9;

#[test]
fn ppo_learns_to_reach_the_target_within_a_fixed_budget() {
    let mut config = common::report_config();
    // The report's PPO settings, with a step size and batch that fit a test's time budget.
    config.ppo.step_size = 1e-3;
    config.ppo.samples_per_iteration = 512;
    config.ppo.total_iterations = ITERATIONS;
    set_torch_threads(&config);
    let mut learner = Learner::new(&config);
    let before = evaluate_mean_action(&learner.snapshot(), 200, 99);
    assert!(before < 0.5, "the untrained policy already succeeds in {before} of episodes: the task is too easy");
    let mut source = PointReachSource::new(8, config.observation.preset.dim(), 5);
    source.publish_policy(&learner.snapshot()).unwrap();
    let mut last = None;
    for _ in 0..ITERATIONS {
        last = Some(learner.iterate(&mut source).unwrap());
    }
    let after = evaluate_mean_action(&learner.snapshot(), 200, 99);
    let last = last.unwrap();
    eprintln!("mean-action success: {before} before, {after} after {ITERATIONS} iterations; last: {last:?}");
    assert!(
        after >= REQUIRED_SUCCESS,
        "after {ITERATIONS} iterations the mean action succeeds in {after} of episodes (needed {REQUIRED_SUCCESS}); \
         last iteration: {last:?}"
    );
    assert!(last.losses.approx_kl.is_finite() && last.losses.explained_variance.is_some());
}
