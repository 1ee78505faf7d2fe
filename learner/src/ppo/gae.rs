//! Generalised advantage estimation (Schulman et al. 2016, eq. 11-16; the
//! report's eq. 3), with terminal and truncated steps told apart.
//!
//! For step t with reward r_t and value V(s_t):
//! - δ_t = r_t + γ · (1 − terminated_t) · V(s'_t) − V(s_t), where s'_t is the
//!   state the step led to: at a *termination* the future is worth 0; at a
//!   *truncation* (time limit) or at the end of a fragment the episode goes on
//!   beyond what we saw, so we bootstrap from V(s'_t), never from 0 (the gap
//!   CleanRL leaves open);
//! - A_t = δ_t + γλ · (1 − cut_t) · A_{t+1}, where cut_t is true when step
//!   t+1 is not the same episode's next step (t terminated, was truncated, or
//!   is the fragment's last step);
//! - the value target is R_t = A_t + V(s_t).

/// One fragment's inputs, all of one length T, in time order.
#[derive(Debug, Clone, Copy)]
pub struct GaeInputs<'a> {
    /// r_t (already scaled, if reward normalisation is on).
    pub rewards: &'a [f64],
    /// V(s_t).
    pub values: &'a [f64],
    /// V(s'_t), the value of the state step t led to (the next observation
    /// inside an episode, the bootstrap observation at a truncation or at the
    /// fragment's end). Ignored where `terminated`.
    pub next_values: &'a [f64],
    /// The step ended the episode for real (the future is worth 0).
    pub terminated: &'a [bool],
    /// Step t+1 does not continue this episode (terminated, truncated, or
    /// last step of the fragment): the advantage recursion stops here.
    pub cut: &'a [bool],
}

/// Advantages and value targets of one fragment.
#[derive(Debug, Clone, PartialEq)]
pub struct GaeOutputs {
    /// Â_t.
    pub advantages: Vec<f64>,
    /// R_t = Â_t + V(s_t), the value network's regression target.
    pub returns: Vec<f64>,
}

/// GAE(γ, λ) over one fragment, computed backwards in time.
pub fn gae(inputs: GaeInputs<'_>, gamma: f64, lambda: f64) -> GaeOutputs {
    let n = inputs.rewards.len();
    assert!(
        [inputs.values.len(), inputs.next_values.len(), inputs.terminated.len(), inputs.cut.len()]
            .iter()
            .all(|&l| l == n),
        "GAE inputs of unequal length"
    );
    let mut advantages = vec![0.0; n];
    let mut next_advantage = 0.0;
    for t in (0..n).rev() {
        let future = if inputs.terminated[t] { 0.0 } else { gamma * inputs.next_values[t] };
        let delta = inputs.rewards[t] + future - inputs.values[t];
        let carried = if inputs.cut[t] { 0.0 } else { gamma * lambda * next_advantage };
        advantages[t] = delta + carried;
        next_advantage = advantages[t];
    }
    let returns = advantages.iter().zip(inputs.values).map(|(a, v)| a + v).collect();
    GaeOutputs { advantages, returns }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Five steps: an episode that terminates at t = 1, a second that is
    /// truncated at t = 3, and a third still running when the fragment ends
    /// at t = 4. γ = 0.9, λ = 0.5 (γλ = 0.45). Hand computation:
    /// - t=4 (fragment end, bootstrap V' = 10): δ = 1 + 0.9·10 − 2 = 8; A = 8.
    /// - t=3 (truncated, bootstrap V' = 4): δ = 0 + 0.9·4 − 3 = 0.6; cut, A = 0.6.
    /// - t=2: δ = 2 + 0.9·3 − 1 = 3.7; A = 3.7 + 0.45·0.6 = 3.97.
    /// - t=1 (terminated; its V' = 100 must be ignored): δ = 5 + 0 − 2 = 3; A = 3.
    /// - t=0: δ = −1 + 0.9·2 − 0.5 = 0.3; A = 0.3 + 0.45·3 = 1.65.
    #[test]
    fn matches_hand_computed_values_with_episode_ends_and_truncations() {
        let rewards = [-1.0, 5.0, 2.0, 0.0, 1.0];
        let values = [0.5, 2.0, 1.0, 3.0, 2.0];
        let next_values = [2.0, 100.0, 3.0, 4.0, 10.0];
        let terminated = [false, true, false, false, false];
        let cut = [false, true, false, true, true];
        let out = gae(
            GaeInputs {
                rewards: &rewards,
                values: &values,
                next_values: &next_values,
                terminated: &terminated,
                cut: &cut,
            },
            0.9,
            0.5,
        );
        let expected = [1.65, 3.0, 3.97, 0.6, 8.0];
        for t in 0..5 {
            assert!((out.advantages[t] - expected[t]).abs() < 1e-12, "t={t}: {} vs {}", out.advantages[t], expected[t]);
            assert!((out.returns[t] - (expected[t] + values[t])).abs() < 1e-12);
        }
    }

    /// λ = 1 and a terminal end: the advantage is the discounted return minus V (the report's eq. 2).
    #[test]
    fn lambda_one_gives_the_monte_carlo_return() {
        let rewards = [1.0, 1.0, 1.0];
        let values = [0.3, 0.2, 0.1];
        let next_values = [0.2, 0.1, 7.0];
        let out = gae(
            GaeInputs {
                rewards: &rewards,
                values: &values,
                next_values: &next_values,
                terminated: &[false, false, true],
                cut: &[false, false, true],
            },
            0.5,
            1.0,
        );
        assert!((out.returns[0] - 1.75).abs() < 1e-12);
        assert!((out.returns[1] - 1.5).abs() < 1e-12);
        assert!((out.returns[2] - 1.0).abs() < 1e-12);
    }
}
