//! V-trace (Espeholt et al. 2018, "IMPALA", eq. 1 and section 4.2), the
//! off-policy correction of value targets and advantages for samples made by
//! older weights; Sample Factory's APPO uses it the same way for PPO.
//!
//! Inputs are GAE's ([`GaeInputs`]: the same successor values, terminations
//! and cuts, so the one bootstrap rule, [`crate::rollout::needs_bootstrap`],
//! decides both), plus per step the log-probability of the sampled action
//! under the behaviour policy μ (the weights that acted, as the actor stored
//! it) and under the target policy π (the learner's current weights). For
//! step t of a fragment, with x'_t the state step t led to:
//! - ρ_t = min(ρ̄, π(a_t|x_t) / μ(a_t|x_t)) and c_t = λ · min(c̄, π/μ), where λ
//!   is `ppo.gae_lambda` (IMPALA's λ-variant of the traces, remark 2);
//! - δ_t = r_t + γ · (1 − terminated_t) · V(x'_t) − V(x_t), GAE's δ;
//! - v_t − V(x_t) = ρ_t δ_t + γ c_t · (1 − cut_t) · (v_{t+1} − V(x_{t+1})),
//!   backwards in time: the closed form v_s = V(x_s) + Σ_t γ^{t−s} (Π_{s≤i<t} c_i) ρ_t δ_t
//!   summed up to the episode's or the fragment's end;
//! - the successor's target v'_t is v_{t+1} inside an episode, V(x'_t) at a
//!   truncation or the fragment's end (bootstrapped, nothing beyond it to
//!   correct with), and 0 after a termination;
//! - the value target is v_t; the policy-gradient advantage is
//!   ρ_t (r_t + γ v'_t − V(x_t)).
//!
//! On-policy (π = μ, ρ̄ = c̄ = 1) ρ_t = 1 and c_t = λ, so v_t is GAE(λ)'s
//! return exactly; the advantage is then δ_t + γ (v_{t+1} − V(x_{t+1})), one
//! step of TD followed by GAE(λ) of the successor, which equals GAE(λ)'s
//! advantage only at λ = 1 (the tests show both).

use super::gae::GaeInputs;

/// The log-probabilities of one fragment's sampled actions, `[T]` each, in nats.
#[derive(Debug, Clone, Copy)]
pub struct PolicyLogProbs<'a> {
    /// log π(a_t|x_t) under the learner's current (target) weights, before the update.
    pub target: &'a [f64],
    /// log μ(a_t|x_t) under the weights that acted, as the actor stored it.
    pub behaviour: &'a [f64],
}

/// The clip levels of V-trace's truncated importance ratios (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VtraceClips {
    /// ρ̄ (`ppo.vtrace_rho_clip`): the ratio weighing each step's δ.
    pub rho: f64,
    /// c̄ (`ppo.vtrace_c_clip`): the ratio in the trace carried to earlier steps.
    pub c: f64,
}

/// Value targets and advantages of one fragment.
#[derive(Debug, Clone, PartialEq)]
pub struct VtraceOutputs {
    /// ρ_t (r_t + γ v'_t − V(x_t)), the policy-gradient advantage.
    pub advantages: Vec<f64>,
    /// v_t, the value network's regression target.
    pub value_targets: Vec<f64>,
    /// π(a_t|x_t) / μ(a_t|x_t) before truncation: 1 on-policy; its spread is
    /// what the correction corrects (`losses.vtrace_*` in the metrics).
    pub ratios: Vec<f64>,
}

/// V-trace over one fragment, computed backwards in time; `gamma` is γ,
/// `lambda` is `ppo.gae_lambda`.
pub fn vtrace(
    inputs: GaeInputs<'_>,
    log_probs: PolicyLogProbs<'_>,
    gamma: f64,
    lambda: f64,
    clips: VtraceClips,
) -> VtraceOutputs {
    let n = inputs.rewards.len();
    assert!(
        [
            inputs.values.len(),
            inputs.next_values.len(),
            inputs.terminated.len(),
            inputs.cut.len(),
            log_probs.target.len(),
            log_probs.behaviour.len()
        ]
        .iter()
        .all(|&l| l == n),
        "V-trace inputs of unequal length"
    );
    let mut advantages = vec![0.0; n];
    let mut value_targets = vec![0.0; n];
    let mut ratios = vec![0.0; n];
    // v_{t+1} − V(x_{t+1}) of the step after t.
    let mut next_correction = 0.0;
    for t in (0..n).rev() {
        // The truncated importance ratios.
        let ratio = (log_probs.target[t] - log_probs.behaviour[t]).exp();
        ratios[t] = ratio;
        let rho = ratio.min(clips.rho);
        let c = lambda * ratio.min(clips.c);

        // GAE's temporal difference, with its bootstrap and termination.
        let future = if inputs.terminated[t] { 0.0 } else { gamma * inputs.next_values[t] };
        let delta = inputs.rewards[t] + future - inputs.values[t];

        // The trace stops where the episode or the fragment does.
        let carried = if inputs.cut[t] { 0.0 } else { next_correction };
        let correction = rho * delta + gamma * c * carried;
        value_targets[t] = inputs.values[t] + correction;

        // v'_t: v_{t+1} inside the episode, the bootstrap V(x'_t) at a cut, 0 after a termination.
        let next_target = if inputs.terminated[t] { 0.0 } else { inputs.next_values[t] + carried };
        advantages[t] = rho * (inputs.rewards[t] + gamma * next_target - inputs.values[t]);
        next_correction = correction;
    }
    VtraceOutputs { advantages, value_targets, ratios }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ppo::gae::gae;

    /// Log-probabilities of `ratios` = π/μ, with an arbitrary μ.
    fn log_probs_of(ratios: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let behaviour: Vec<f64> = (0..ratios.len()).map(|t| -1.0 - 0.3 * t as f64).collect();
        let target = behaviour.iter().zip(ratios).map(|(b, r)| b + r.ln()).collect();
        (target, behaviour)
    }

    fn assert_close(found: &[f64], expected: &[f64], tolerance: f64, what: &str) {
        assert_eq!(found.len(), expected.len(), "{what}");
        for (t, (f, e)) in found.iter().zip(expected).enumerate() {
            assert!((f - e).abs() < tolerance, "{what} at t={t}: {f} vs {e}");
        }
    }

    /// Seven steps: an episode that terminates at t = 1, one truncated at
    /// t = 4 (bootstrap V' = 3.5), and one still running at the fragment's
    /// end t = 6 (bootstrap V' = −0.7). next_values hold V(x_{t+1}) inside
    /// episodes and 100 after the termination (to be ignored).
    const REWARDS: [f64; 7] = [1.0, -2.0, 0.5, 3.0, -1.0, 2.0, 0.25];
    const VALUES: [f64; 7] = [0.3, 1.2, -0.4, 2.0, 0.8, 1.5, -0.2];
    const NEXT_VALUES: [f64; 7] = [1.2, 100.0, 2.0, 0.8, 3.5, -0.2, -0.7];
    const TERMINATED: [bool; 7] = [false, true, false, false, false, false, false];
    const CUT: [bool; 7] = [false, true, false, false, true, false, true];

    fn inputs() -> GaeInputs<'static> {
        GaeInputs { rewards: &REWARDS, values: &VALUES, next_values: &NEXT_VALUES, terminated: &TERMINATED, cut: &CUT }
    }

    #[test]
    fn on_policy_targets_equal_gae_returns_and_at_lambda_one_gae_advantages() {
        let (gamma, clips) = (0.9, VtraceClips { rho: 1.0, c: 1.0 });
        // π = μ: the same log-probabilities, so every ratio is exactly 1.
        let behaviour: Vec<f64> = (0..7).map(|t| -0.5 * t as f64).collect();
        let on_policy = PolicyLogProbs { target: &behaviour, behaviour: &behaviour };
        for lambda in [0.0, 0.5, 0.95, 1.0] {
            let g = gae(inputs(), gamma, lambda);
            let v = vtrace(inputs(), on_policy, gamma, lambda, clips);
            assert_close(&v.value_targets, &g.returns, 1e-9, &format!("value targets, λ = {lambda}"));
            // The advantage is δ_t + γ (v'_t − V(x'_t)): GAE's δ_t plus γ times
            // the successor's GAE advantage inside an episode, δ_t at a cut.
            let expected: Vec<f64> = (0..7)
                .map(|t| {
                    let future = if TERMINATED[t] { 0.0 } else { gamma * NEXT_VALUES[t] };
                    let delta = REWARDS[t] + future - VALUES[t];
                    delta + if CUT[t] { 0.0 } else { gamma * g.advantages[t + 1] }
                })
                .collect();
            assert_close(&v.advantages, &expected, 1e-9, &format!("advantages, λ = {lambda}"));
            if lambda == 1.0 {
                assert_close(&v.advantages, &g.advantages, 1e-9, "advantages at λ = 1 are GAE(1)'s");
            }
        }
    }

    /// Three steps of one episode, the last the fragment's end (bootstrap
    /// V(x'_2) = 3). γ = 0.9, λ = 0.5, ρ̄ = 1.2, c̄ = 0.8; π/μ = 2, 0.5, 1.5:
    /// - ρ = (min(1.2, 2), min(1.2, 0.5), min(1.2, 1.5)) = (1.2, 0.5, 1.2);
    ///   c = 0.5 · (min(0.8, 2), min(0.8, 0.5), min(0.8, 1.5)) = (0.4, 0.25, 0.4).
    /// - r = (1, −1, 2), V = (1, 2, 0.5): δ_0 = 1 + 0.9·2 − 1 = 1.8,
    ///   δ_1 = −1 + 0.9·0.5 − 2 = −2.55, δ_2 = 2 + 0.9·3 − 0.5 = 4.2.
    /// - t=2: v_2 − V = 1.2·4.2 = 5.04, v_2 = 5.54; A_2 = 1.2·(2 + 0.9·3 − 0.5) = 5.04.
    /// - t=1: v_1 − V = 0.5·(−2.55) + 0.9·0.25·5.04 = −1.275 + 1.134 = −0.141,
    ///   v_1 = 1.859; A_1 = 0.5·(−1 + 0.9·5.54 − 2) = 0.5·1.986 = 0.993.
    /// - t=0: v_0 − V = 1.2·1.8 + 0.9·0.4·(−0.141) = 2.16 − 0.05076 = 2.10924,
    ///   v_0 = 3.10924; A_0 = 1.2·(1 + 0.9·1.859 − 1) = 1.2·1.6731 = 2.00772.
    /// - Check of v_0 by eq. 1's sum: 1 + 1.2·1.8 + 0.9·0.4·0.5·(−2.55)
    ///   + 0.81·0.4·0.25·1.2·4.2 = 1 + 2.16 − 0.459 + 0.40824 = 3.10924.
    #[test]
    fn ratios_above_and_below_the_clips_give_the_hand_computed_targets() {
        let (target, behaviour) = log_probs_of(&[2.0, 0.5, 1.5]);
        let out = vtrace(
            GaeInputs {
                rewards: &[1.0, -1.0, 2.0],
                values: &[1.0, 2.0, 0.5],
                next_values: &[2.0, 0.5, 3.0],
                terminated: &[false, false, false],
                cut: &[false, false, true],
            },
            PolicyLogProbs { target: &target, behaviour: &behaviour },
            0.9,
            0.5,
            VtraceClips { rho: 1.2, c: 0.8 },
        );
        assert_close(&out.value_targets, &[3.10924, 1.859, 5.54], 1e-12, "value targets");
        assert_close(&out.advantages, &[2.00772, 0.993, 5.04], 1e-12, "advantages");
    }

    /// Four steps, the episode terminating at t = 1 (its V' = 100 ignored),
    /// a new one from t = 2 to the fragment's end (bootstrap 1). γ = 0.5,
    /// λ = 1, ρ̄ = c̄ = 1, π/μ = (0.5, 0.8, 2, 2) so ρ = c = (0.5, 0.8, 1, 1):
    /// - t=1: δ = 4 − 1 = 3 (no future); v_1 = 1 + 0.8·3 = 3.4; A_1 = 0.8·3 = 2.4.
    /// - t=0: δ = 1 + 0.5·1 − 0 = 1.5; v_0 = 0 + 0.5·1.5 + 0.5·0.5·2.4 = 1.35;
    ///   A_0 = 0.5·(1 + 0.5·3.4 − 0) = 1.35.
    ///
    /// Whatever happens after the termination leaves steps 0 and 1 as they are.
    #[test]
    fn a_termination_in_the_middle_cuts_the_trace() {
        let (target, behaviour) = log_probs_of(&[0.5, 0.8, 2.0, 2.0]);
        let run = |later_rewards: [f64; 2]| {
            vtrace(
                GaeInputs {
                    rewards: &[1.0, 4.0, later_rewards[0], later_rewards[1]],
                    values: &[0.0, 1.0, 2.0, 3.0],
                    next_values: &[1.0, 100.0, 3.0, 1.0],
                    terminated: &[false, true, false, false],
                    cut: &[false, true, false, true],
                },
                PolicyLogProbs { target: &target, behaviour: &behaviour },
                0.5,
                1.0,
                VtraceClips { rho: 1.0, c: 1.0 },
            )
        };
        let out = run([5.0, -5.0]);
        assert_close(&out.value_targets[..2], &[1.35, 3.4], 1e-12, "value targets before the termination");
        assert_close(&out.advantages[..2], &[1.35, 2.4], 1e-12, "advantages before the termination");
        let other = run([-50.0, 70.0]);
        assert_eq!(out.value_targets[..2], other.value_targets[..2]);
        assert_eq!(out.advantages[..2], other.advantages[..2]);
        assert_ne!(out.value_targets[2], other.value_targets[2]);
    }

    /// One step, the fragment's last, not terminated: its successor is the
    /// stored bootstrap value V(x'_0) = 4 (γ = 0.5, π/μ = 3 clipped to ρ̄ = 2):
    /// v_0 = 1 + 2·(2 + 0.5·4 − 1) = 7, A_0 = 2·(2 + 0.5·4 − 1) = 6. A larger
    /// stored value raises both by ρ·γ per unit.
    #[test]
    fn the_fragments_last_step_bootstraps_from_the_stored_next_value() {
        let (target, behaviour) = log_probs_of(&[3.0]);
        let run = |bootstrap: f64| {
            vtrace(
                GaeInputs {
                    rewards: &[2.0],
                    values: &[1.0],
                    next_values: &[bootstrap],
                    terminated: &[false],
                    cut: &[true],
                },
                PolicyLogProbs { target: &target, behaviour: &behaviour },
                0.5,
                0.9,
                VtraceClips { rho: 2.0, c: 1.0 },
            )
        };
        let out = run(4.0);
        assert_close(&out.value_targets, &[7.0], 1e-12, "value target");
        assert_close(&out.advantages, &[6.0], 1e-12, "advantage");
        let higher = run(5.0);
        assert_close(&higher.value_targets, &[8.0], 1e-12, "value target, bootstrap + 1");
        assert_close(&higher.advantages, &[7.0], 1e-12, "advantage, bootstrap + 1");
    }
}
