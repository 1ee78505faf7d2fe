//! A test and demo data source: a 1-D point that must reach a target,
//! simulated in-process and driven by the same pure-Rust forward pass
//! (`protocol::policy`) the actors use. It is NOT the grasping task; it exists
//! to test the learner end to end until the actors' IPC source arrives.
//!
//! The task (constants below): each episode starts with the target at a
//! random signed distance in ±[0.3, 1.0]; the observation's first entry is
//! `target − position` (other entries, if the config's observation is
//! wider, are 0); action entry 0, clipped to ±1, moves the point by
//! `0.1 · a₀` (entry 1 is ignored). Every step costs 0.05; coming within
//! 0.05 of the target pays +1 and terminates; after 40 steps the episode is
//! truncated (not terminal: the learner bootstraps).

use grasp_protocol::config::PRIVILEGED_DIM;
use grasp_protocol::policy::PolicySnapshot;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::rollout::{needs_bootstrap, Bootstrap, Fragment, RolloutBatch, RolloutSource, SourceError};

/// Position change per unit of action entry 0.
pub const STEP_SCALE: f32 = 0.1;
/// Within this distance the target is reached (success, terminal).
pub const SUCCESS_DISTANCE: f32 = 0.05;
/// Steps after which an episode is truncated.
pub const TIME_LIMIT_STEPS: u64 = 40;
/// Reward of every step.
pub const STEP_REWARD: f32 = -0.05;
/// Extra reward on reaching the target.
pub const SUCCESS_REWARD: f32 = 1.0;
/// Range of the starting |target − position|.
pub const START_DISTANCE: [f32; 2] = [0.3, 1.0];

#[derive(Debug, Clone)]
struct PointEnv {
    id: u32,
    offset: f32,
    steps: u64,
    episode_return: f64,
}

impl PointEnv {
    fn reset(&mut self, rng: &mut impl Rng) {
        let d: f32 = rng.random_range(START_DISTANCE[0]..START_DISTANCE[1]);
        self.offset = if rng.random_bool(0.5) { d } else { -d };
        self.steps = 0;
        self.episode_return = 0.0;
    }

    fn observe(&self, observation_dim: usize) -> Vec<f32> {
        let mut o = vec![0.0; observation_dim];
        o[0] = self.offset;
        o
    }

    /// Applies one action; returns (reward, terminated, truncated).
    fn step(&mut self, action: &[f32]) -> (f32, bool, bool) {
        self.offset -= STEP_SCALE * action[0].clamp(-1.0, 1.0);
        self.steps += 1;
        let success = self.offset.abs() < SUCCESS_DISTANCE;
        let reward = STEP_REWARD + if success { SUCCESS_REWARD } else { 0.0 };
        self.episode_return += f64::from(reward);
        (reward, success, !success && self.steps >= TIME_LIMIT_STEPS)
    }
}

/// Several point environments stepped in turn; state persists across
/// [`collect`](RolloutSource::collect) calls, so fragments continue episodes.
#[derive(Debug)]
pub struct PointReachSource {
    envs: Vec<PointEnv>,
    observation_dim: usize,
    policy: Option<PolicySnapshot>,
    rng: ChaCha8Rng,
}

impl PointReachSource {
    /// `env_count` environments, observations of `observation_dim` entries.
    pub fn new(env_count: usize, observation_dim: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let envs = (0..env_count as u32)
            .map(|id| {
                let mut e = PointEnv { id, offset: 0.0, steps: 0, episode_return: 0.0 };
                e.reset(&mut rng);
                e
            })
            .collect();
        Self { envs, observation_dim, policy: None, rng }
    }
}

impl RolloutSource for PointReachSource {
    fn name(&self) -> &str {
        "demo-point-reach"
    }

    fn publish_policy(&mut self, policy: &PolicySnapshot) -> Result<(), SourceError> {
        if policy.layout().observation_dim != self.observation_dim {
            return Err(SourceError {
                source_name: self.name().into(),
                message: format!(
                    "the policy reads {} observation entries but this source makes {}",
                    policy.layout().observation_dim,
                    self.observation_dim
                ),
            });
        }
        self.policy = Some(policy.clone());
        Ok(())
    }

    fn collect(&mut self, min_steps: usize) -> Result<RolloutBatch, SourceError> {
        let policy = self.policy.as_ref().ok_or_else(|| SourceError {
            source_name: "demo-point-reach".into(),
            message: "no policy published yet; call publish_policy first".into(),
        })?;
        let per_env = min_steps.div_ceil(self.envs.len());
        let action_dim = policy.layout().action_dim;
        let mut batch = RolloutBatch::default();
        let mut noise = vec![0.0f32; action_dim];
        for env in &mut self.envs {
            // Each environment is one stream, carried on from fragment to fragment.
            let mut f = Fragment { actor_id: env.id, continues_previous: true, ..Fragment::default() };
            for t in 0..per_env {
                let obs = env.observe(self.observation_dim);
                let dist = policy
                    .action_distribution(&obs)
                    .map_err(|e| SourceError { source_name: "demo-point-reach".into(), message: e.to_string() })?;
                noise.iter_mut().for_each(|n| *n = self.rng.sample(StandardNormal));
                let action = dist.sample_with_noise(&noise);
                let log_prob = dist.log_prob(&action);
                let (reward, terminated, truncated) = env.step(&action);
                f.observations.extend_from_slice(&obs);
                // The point world hides nothing from its policy: a critic
                // with privileged inputs gets zeros.
                f.privileged.extend_from_slice(&[0.0; PRIVILEGED_DIM]);
                f.actions.extend_from_slice(&action);
                f.log_probs.push(log_prob);
                f.rewards.push(reward);
                f.terminated.push(terminated);
                f.truncated.push(truncated);
                f.policy_versions.push(policy.policy_version());
                if needs_bootstrap(terminated, truncated, t + 1 == per_env) {
                    f.bootstraps.push(Bootstrap { step: t, observation: env.observe(self.observation_dim) });
                }
                if terminated || truncated {
                    batch.episodes.record(env.episode_return, env.steps, terminated);
                    env.reset(&mut self.rng);
                }
            }
            batch.fragments.push(f);
        }
        Ok(batch)
    }
}

/// Success rate of `policy`'s mean action (no noise) over `episodes` fresh
/// episodes drawn with `seed`.
pub fn evaluate_mean_action(policy: &PolicySnapshot, episodes: usize, seed: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dim = policy.layout().observation_dim;
    let mut successes = 0;
    for _ in 0..episodes {
        let mut env = PointEnv { id: 0, offset: 0.0, steps: 0, episode_return: 0.0 };
        env.reset(&mut rng);
        loop {
            let dist = policy.action_distribution(&env.observe(dim)).expect("the layout matches the source");
            let (_, terminated, truncated) = env.step(&dist.mean);
            if terminated {
                successes += 1;
            }
            if terminated || truncated {
                break;
            }
        }
    }
    successes as f64 / episodes.max(1) as f64
}
