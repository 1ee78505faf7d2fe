//! Evaluation: run N episodes of a policy and summarise them.

use serde::Serialize;

use crate::env::{Environment, EpisodeEnd};
use crate::policy::Policy;
use crate::trace::TraceWriter;

/// The summary `actor eval` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: u32,
    /// Episodes that ended in success.
    pub successes: u32,
    /// successes / episodes.
    pub success_rate: f64,
    /// Mean undiscounted return per episode.
    pub mean_return: f64,
    /// Mean number of control steps per episode.
    pub mean_length: f64,
    /// How many episodes ended each way.
    pub ends: EndCounts,
}

/// Episodes by how they ended.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct EndCounts {
    /// Horizontal and stable on the end effector.
    pub success: u32,
    /// The cuboid fell.
    pub fell: u32,
    /// The time limit was reached.
    pub time_limit: u32,
    /// The physics produced a non-finite state.
    pub physics_blow_up: u32,
    /// The policy produced a non-finite action.
    pub invalid_action: u32,
}

/// The seed of episode `index` of a run seeded with `run_seed`: distinct,
/// well mixed, and the same on every machine (SplitMix64).
pub fn episode_seed(run_seed: u64, index: u64) -> u64 {
    let mut z = run_seed.wrapping_add(index.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs `episodes` episodes of `policy`, writing every step to `trace` if given.
pub fn evaluate(
    env: &mut Environment,
    policy: &mut dyn Policy,
    episodes: u32,
    run_seed: u64,
    trace: Option<&mut TraceWriter>,
) -> std::io::Result<EvalReport> {
    evaluate_range(env, policy, 0, episodes, run_seed, trace)
}

/// Runs episodes `first..first + episodes` of a run seeded with `run_seed`
/// (episode i starts from [`episode_seed`]`(run_seed, i)`), so several
/// actors can split one evaluation and together run exactly the episodes
/// one actor would.
pub fn evaluate_range(
    env: &mut Environment,
    policy: &mut dyn Policy,
    first: u64,
    episodes: u32,
    run_seed: u64,
    mut trace: Option<&mut TraceWriter>,
) -> std::io::Result<EvalReport> {
    let mut ends = EndCounts::default();
    let (mut total_return, mut total_length) = (0.0, 0u64);
    for episode in 0..episodes {
        let seed = episode_seed(run_seed, first + u64::from(episode));
        env.reset(seed);
        policy.reset(seed);
        let mut episode_return = 0.0;
        loop {
            let action = policy.act(env.observation());
            let outcome = env.step(action);
            episode_return += outcome.reward;
            if let Some(t) = trace.as_deref_mut() {
                t.write_step(episode, env, &outcome)?;
            }
            if let Some(end) = outcome.end {
                match end {
                    EpisodeEnd::Success => ends.success += 1,
                    EpisodeEnd::Fell => ends.fell += 1,
                    EpisodeEnd::TimeLimit => ends.time_limit += 1,
                    EpisodeEnd::PhysicsBlowUp { .. } => ends.physics_blow_up += 1,
                    EpisodeEnd::InvalidAction => ends.invalid_action += 1,
                }
                break;
            }
        }
        total_return += episode_return;
        total_length += u64::from(env.steps());
    }
    let n = f64::from(episodes.max(1));
    Ok(EvalReport {
        episodes,
        successes: ends.success,
        success_rate: f64::from(ends.success) / n,
        mean_return: total_return / n,
        mean_length: total_length as f64 / n,
        ends,
    })
}
