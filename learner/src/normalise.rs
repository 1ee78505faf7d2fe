//! The learner's normalisers: observations (shipped to the actors with the
//! weights) and rewards (learner only).

use std::collections::HashMap;

use grasp_protocol::config::PpoConfig;
use grasp_protocol::policy::{ObservationNormaliser, RunningStatistics};

use crate::rollout::Fragment;

/// Observation normalisation by running mean and variance, or none.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationNormalisation {
    /// The normaliser, `None` when `ppo.observation_normalisation.enabled` is false.
    pub normaliser: Option<ObservationNormaliser>,
}

impl ObservationNormalisation {
    /// Fresh statistics (count 0) for `observation_dim`-entry observations.
    pub fn new(config: &PpoConfig, observation_dim: usize) -> Self {
        Self { normaliser: config.observation_normaliser(RunningStatistics::new(observation_dim)) }
    }

    /// Normalises row-major raw observations in place (nothing when off).
    pub fn normalise_rows(&self, rows: &mut [f32]) {
        if let Some(n) = &self.normaliser {
            n.normalise_rows_in_place(rows);
        }
    }

    /// Adds raw observations to the statistics (nothing when off).
    pub fn update(&mut self, raw_rows: &[f32]) {
        if let Some(n) = &mut self.normaliser {
            n.statistics.update_from_rows(raw_rows);
        }
    }
}

/// Reward scaling by the running standard deviation of the discounted return
/// (the report's reward normalisation; gymnasium's `NormalizeReward`):
/// per actor stream, G ← γ·G + r (G ← 0 after an episode ends); the running
/// variance of G is updated every step, and the reward is divided by
/// √(Var(G) + ε), then clipped to ±clip. The mean is not subtracted.
/// G starts again from 0 where a fragment does not carry on its actor's
/// previous one ([`Fragment::continues_previous`]: a restarted actor
/// process, a lost or dropped batch), since the steps in between are unknown.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardScaler {
    /// Off: rewards pass unchanged.
    pub enabled: bool,
    /// γ of the discounted return.
    pub discount: f64,
    /// Scaled rewards are clipped to ±this.
    pub clip: f64,
    /// Added to the variance.
    pub epsilon: f64,
    /// Running statistics of G over all environments.
    pub statistics: RunningStatistics,
    /// G per actor stream (not checkpointed: restarts at 0 on resume).
    pub returns: HashMap<u32, f64>,
}

impl RewardScaler {
    /// A scaler with no data yet.
    pub fn new(config: &PpoConfig) -> Self {
        let c = &config.reward_normalisation;
        Self {
            enabled: c.enabled,
            discount: config.discount,
            clip: c.clip,
            epsilon: c.epsilon,
            statistics: RunningStatistics::new(1),
            returns: HashMap::new(),
        }
    }

    /// The scaled rewards of `fragment`, updating the running statistics,
    /// and how many of them were clipped to ±`clip`.
    pub fn scale_fragment(&mut self, fragment: &Fragment) -> ScaledRewards {
        if !self.enabled {
            return ScaledRewards { rewards: fragment.rewards.iter().map(|&r| f64::from(r)).collect(), clipped: 0 };
        }
        let g = self.returns.entry(fragment.actor_id).or_insert(0.0);
        if !fragment.continues_previous {
            *g = 0.0;
        }
        let mut out = Vec::with_capacity(fragment.len());
        let mut clipped = 0;
        for t in 0..fragment.len() {
            let r = f64::from(fragment.rewards[t]);
            *g = self.discount * *g + r;
            self.statistics.update_scalar(*g);
            let scaled = r / (self.statistics.var[0] + self.epsilon).sqrt();
            if scaled.abs() > self.clip {
                clipped += 1;
            }
            out.push(scaled.clamp(-self.clip, self.clip));
            if fragment.terminated[t] || fragment.truncated[t] {
                *g = 0.0;
            }
        }
        ScaledRewards { rewards: out, clipped }
    }
}

/// A fragment's rewards as the update sees them.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledRewards {
    /// r_t / √(Var(G) + ε), clipped to ±clip (unchanged when scaling is off).
    pub rewards: Vec<f64>,
    /// How many were clipped (their scaled size was above `clip`).
    pub clipped: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rollout::Fragment;

    fn fragment(actor_id: u32, rewards: &[f32], terminated: &[bool]) -> Fragment {
        let n = rewards.len();
        Fragment {
            actor_id,
            continues_previous: true,
            observations: vec![0.0; n],
            privileged: Vec::new(),
            actions: vec![0.0; 2 * n],
            log_probs: vec![0.0; n],
            rewards: rewards.to_vec(),
            terminated: terminated.to_vec(),
            truncated: vec![false; n],
            policy_versions: vec![0; n],
            bootstraps: Vec::new(),
        }
    }

    /// A scaler with γ = 0.5, clip 100 and no data.
    fn scaler_with_discount_half() -> RewardScaler {
        RewardScaler {
            enabled: true,
            discount: 0.5,
            clip: 100.0,
            epsilon: 1e-8,
            statistics: RunningStatistics::new(1),
            returns: HashMap::new(),
        }
    }

    /// γ = 0.5, rewards 2, 4 | (episode ends) 8: discounted returns G = 2, 5, then 8
    /// after the reset. Each reward is divided by the std of the G seen so far.
    #[test]
    fn rewards_are_divided_by_the_running_std_of_the_discounted_return() {
        let mut scaler = scaler_with_discount_half();
        let scaled = scaler.scale_fragment(&fragment(7, &[2.0, 4.0, 8.0], &[false, true, false]));
        let out = &scaled.rewards;
        let var = |g: &[f64]| {
            let m = g.iter().sum::<f64>() / g.len() as f64;
            g.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / g.len() as f64
        };
        let expected = [
            2.0 / (var(&[2.0]) + 1e-8).sqrt(),
            4.0 / (var(&[2.0, 5.0]) + 1e-8).sqrt(),
            8.0 / (var(&[2.0, 5.0, 8.0]) + 1e-8).sqrt(),
        ];
        // The first step's variance is 0: 2 / sqrt(1e-8) is clipped to 100,
        // and counted; the others are not clipped.
        assert_eq!(out[0], 100.0);
        assert_eq!(scaled.clipped, 1);
        for t in 1..3 {
            assert!((out[t] - expected[t]).abs() < 1e-9, "t={t}: {} vs {}", out[t], expected[t]);
        }
        // The return is not carried across the episode end, but is across fragments.
        assert_eq!(scaler.returns[&7], 8.0);
        scaler.scale_fragment(&fragment(7, &[1.0], &[false]));
        assert_eq!(scaler.returns[&7], 5.0);
    }

    /// Regression: the running return, keyed by actor id, carried on across
    /// a restarted actor process and across dropped or lost batches, mixing
    /// the old stream's return into the new one's. A fragment that does not
    /// carry on its actor's previous one starts G at 0.
    #[test]
    fn the_running_return_restarts_when_a_fragment_does_not_carry_on_its_actors_stream() {
        let mut scaler = scaler_with_discount_half();
        scaler.scale_fragment(&fragment(3, &[2.0, 4.0], &[false, false]));
        assert_eq!(scaler.returns[&3], 5.0);
        let restarted = Fragment { continues_previous: false, ..fragment(3, &[1.0], &[false]) };
        scaler.scale_fragment(&restarted);
        assert_eq!(scaler.returns[&3], 1.0, "G = 1 from a fresh start, not 0.5 · 5 + 1");
    }
}
