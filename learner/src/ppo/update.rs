//! One PPO update: epochs of shuffled minibatches over one iteration's samples
//! (PPO paper, Algorithm 1), each minibatch a short visible block per detail.

use grasp_protocol::config::PpoConfig;
use rand::seq::SliceRandom;
use rand::Rng;
use tch::{Kind, Tensor};

use super::adam::{clip_grad_norm, global_grad_norm, zero_grad, Adam};
use super::loss::{clipped_surrogate_loss, value_loss};
use crate::model::{gaussian_entropy, gaussian_log_prob, ActorCritic, Forward};

/// One iteration's training data, flattened over fragments. What
/// `advantages` and `returns` hold depends on `ppo.off_policy_correction`
/// ([`crate::trainer::Learner::compute_targets`] fills them); with μ the
/// weights that acted and V the learner's value network before this update:
/// - `"none"`: GAE(γ, λ) ([`super::gae`]) on every sample as if on-policy:
///   Â_t = Σ_k (γλ)^k δ_{t+k} up to the episode's or the fragment's end,
///   and R_t = Â_t + V(s_t);
/// - `"vtrace"`: V-trace ([`super::vtrace`]) with ρ_t = min(ρ̄, π/μ): the
///   advantage ρ_t (r_t + γ v'_t − V(s_t)) and the value target v_t, π being
///   the learner's current weights before this update; v_t is in general not
///   the advantage plus V(s_t) (on-policy the two agree only at λ = 1).
#[derive(Debug)]
pub struct PpoBatch {
    /// Observations normalised with the learner's current statistics
    /// `[n, observation_dim]` (at lag 0 the actors' inputs exactly).
    pub observations: Tensor,
    /// The value network's inputs `[n, value_input_dim]` where they are not
    /// `observations` themselves: each observation row followed by its
    /// privileged entries with `ppo.value_network.privileged_inputs` (an
    /// asymmetric critic); `None` without (V reads `observations`, and no
    /// second copy is shuffled).
    pub value_inputs: Option<Tensor>,
    /// The sampled (unclipped) actions `[n, action_dim]`.
    pub actions: Tensor,
    /// log μ(a|s), the behaviour log-probability the actor stored when it
    /// sampled `[n]`: the ratio's denominator under either correction.
    pub old_log_probs: Tensor,
    /// Policy-gradient advantages `[n]` (not yet normalised): GAE's Â_t, or
    /// V-trace's ρ_t (r_t + γ v'_t − V(s_t)).
    pub advantages: Tensor,
    /// Value-network regression targets `[n]`: GAE's R_t = Â_t + V(s_t), or
    /// V-trace's v_t.
    pub returns: Tensor,
    /// V(s) `[n]` under the learner's weights before this update (the
    /// weights that collected the batch at lag 0), for value clipping.
    pub old_values: Tensor,
}

impl PpoBatch {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.old_log_probs.size()[0] as usize
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Diagnostics of one update, averaged over every minibatch of every epoch
/// that took an optimiser step (not just the last one; skipped minibatches
/// are left out of the averages and counted in `skipped_minibatches`).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateStats {
    /// The clipped surrogate loss.
    pub policy_loss: f64,
    /// The value loss `mean((V − R)²)` (or its clipped variant) before the
    /// `value_loss_coefficient`, in scaled-return units squared; CleanRL logs
    /// half of this (its `v_loss` is ½ MSE).
    pub value_loss: f64,
    /// Mean entropy of the policy (nats).
    pub entropy: f64,
    /// Approximate KL(π_old ‖ π_θ), the k3 estimator mean((r − 1) − ln r).
    pub approx_kl: f64,
    /// Fraction of samples whose ratio left [1 − ε, 1 + ε].
    pub clip_fraction: f64,
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    /// Minibatch steps taken.
    pub minibatches: u64,
    /// Minibatches skipped because their loss or global gradient norm was
    /// NaN or infinite: no optimiser step, gradients zeroed.
    pub skipped_minibatches: u64,
}

/// A PPO update took no step at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UpdateError {
    /// Every minibatch of every epoch had a non-finite loss or gradient norm.
    #[error(
        "the PPO update skipped all {minibatches} minibatches of its {epochs} epochs: each had a NaN or \
         infinite loss or gradient norm (the first: loss {first_loss}, gradient norm {first_grad_norm}), so \
         no step was taken and the weights are unchanged. The batch (advantages, returns, log-probabilities, \
         observations) or the weights themselves hold non-finite values, or the weights have diverged so far \
         that the forward pass overflows: try a smaller `ppo.step_size` (now {step_size}) or gradient-norm \
         clipping (`ppo.clip_gradient_norm`)"
    )]
    AllMinibatchesSkipped {
        /// Minibatches tried (all skipped).
        minibatches: u64,
        /// Epochs run.
        epochs: u64,
        /// The first skipped minibatch's total loss.
        first_loss: f64,
        /// The first skipped minibatch's global gradient norm.
        first_grad_norm: f64,
        /// The step size of this update.
        step_size: f64,
    },
}

/// Runs `epochs_per_iteration` epochs of shuffled minibatches on `batch`,
/// stepping `adam` with step size `step_size`.
///
/// Each epoch shuffles the sample indices in place with `rng` (so epoch e's
/// order is the e-th shuffle of the previous one) and cuts them into
/// consecutive minibatches of `minibatch_size` (the last may be shorter).
/// `between_epochs` is called after every epoch: a distributed learner
/// serves its transport there during a long update; pass `&mut || {}` for
/// nothing.
///
/// A minibatch whose loss or global gradient norm is NaN or infinite takes
/// no Adam step (its gradients are zeroed, Adam's moments and step count stay
/// as they were); it is counted in [`UpdateStats::skipped_minibatches`] and
/// logged as a warning with its epoch and minibatch. If every minibatch is
/// skipped the update fails with [`UpdateError::AllMinibatchesSkipped`]
/// (the weights are then unchanged).
pub fn ppo_update(
    model: &ActorCritic,
    adam: &mut Adam,
    batch: &PpoBatch,
    config: &PpoConfig,
    step_size: f64,
    rng: &mut impl Rng,
    between_epochs: &mut dyn FnMut(),
) -> Result<UpdateStats, UpdateError> {
    let n = batch.len();
    let minibatch = (config.minibatch_size as usize).min(n).max(1);
    let minibatches_per_epoch = n.div_ceil(minibatch);
    let params = model.parameters();
    let mut sums = UpdateStats::default();
    let mut first_skipped: Option<(f64, f64)> = None;
    let mut indices: Vec<i64> = (0..n as i64).collect();
    for epoch in 0..config.epochs_per_iteration {
        // Shuffled minibatches: a new permutation every epoch.
        indices.shuffle(rng);
        // Gather the epoch's permutation once; minibatches are then slices of it.
        let permutation = Tensor::from_slice(&indices);
        let shuffled = |t: &Tensor| t.index_select(0, &permutation);
        let (e_obs, e_actions, e_old_log_probs) =
            (shuffled(&batch.observations), shuffled(&batch.actions), shuffled(&batch.old_log_probs));
        let e_value_inputs = batch.value_inputs.as_ref().map(shuffled);
        let (e_returns, e_old_values, e_advantages) =
            (shuffled(&batch.returns), shuffled(&batch.old_values), shuffled(&batch.advantages));
        for (number, start) in (0..n).step_by(minibatch).enumerate() {
            let len = minibatch.min(n - start);
            let slice = |t: &Tensor| t.narrow(0, start as i64, len as i64);
            let (obs, actions, old_log_probs) = (slice(&e_obs), slice(&e_actions), slice(&e_old_log_probs));
            let value_inputs = e_value_inputs.as_ref().map_or_else(|| obs.shallow_clone(), slice);
            let (returns, old_values) = (slice(&e_returns), slice(&e_old_values));
            let mut advantages = slice(&e_advantages);

            // The probability ratio r = π_θ(a|s) / π_old(a|s), through logs.
            let Forward { mean, log_std, value: values } = model.forward(&obs, &value_inputs);
            let new_log_probs = gaussian_log_prob(&mean, &log_std, &actions);
            let log_ratio = &new_log_probs - &old_log_probs;
            let ratio = log_ratio.exp();

            // Diagnostics: approximate KL (k3) and clip fraction.
            let (approx_kl, clip_fraction) = tch::no_grad(|| {
                let kl = ((&ratio - 1.0) - &log_ratio).mean(Kind::Float);
                let clipped = (&ratio - 1.0).abs().gt(config.clip_epsilon).to_kind(Kind::Float).mean(Kind::Float);
                (kl, clipped)
            });

            // Advantage normalisation, per minibatch.
            if config.normalise_advantages && len > 1 {
                advantages = (&advantages - advantages.mean(Kind::Float)) / (advantages.std(true) + 1e-8);
            }

            // The clipped surrogate.
            let policy_loss = clipped_surrogate_loss(&ratio, &advantages, config.clip_epsilon);

            // The value loss, MSE (no ½ factor), optionally clipped around the old values.
            let value_clip = config.clip_value_loss.then_some(config.value_clip_epsilon);
            let v_loss = value_loss(&values, &returns, &old_values, value_clip);

            // The entropy bonus.
            let entropy = gaussian_entropy(&log_std).mean(Kind::Float);

            let loss = &policy_loss - config.entropy_coefficient * &entropy + config.value_loss_coefficient * &v_loss;

            zero_grad(&params);
            loss.backward();
            let grad_norm = global_grad_norm(&params);

            // One read-out of this minibatch's diagnostics.
            let logged = Tensor::stack(
                &[policy_loss.detach(), v_loss.detach(), entropy.detach(), approx_kl, clip_fraction, loss.detach()],
                0,
            );
            let logged = Vec::<f32>::try_from(&logged).unwrap_or_else(|_| vec![f32::NAN; 6]);
            let total_loss = f64::from(logged[5]);

            // A NaN or infinite loss or gradient takes no step: Adam would
            // carry it into its moments and every weight.
            if !(total_loss.is_finite() && grad_norm.is_finite()) {
                zero_grad(&params);
                tracing::warn!(
                    epoch = epoch + 1,
                    epochs = config.epochs_per_iteration,
                    minibatch = number + 1,
                    minibatches = minibatches_per_epoch,
                    loss = total_loss,
                    grad_norm,
                    "skipping a minibatch with a non-finite loss or gradient norm: no optimiser step"
                );
                first_skipped.get_or_insert((total_loss, grad_norm));
                sums.skipped_minibatches += 1;
                continue;
            }

            // Global gradient-norm clipping over both networks.
            if config.clip_gradient_norm {
                clip_grad_norm(&params, grad_norm, config.max_gradient_norm);
            }
            adam.step(&params, step_size);

            sums.policy_loss += f64::from(logged[0]);
            sums.value_loss += f64::from(logged[1]);
            sums.entropy += f64::from(logged[2]);
            sums.approx_kl += f64::from(logged[3]);
            sums.clip_fraction += f64::from(logged[4]);
            sums.grad_norm += grad_norm;
            sums.minibatches += 1;
        }
        between_epochs();
    }
    if let (0, Some((first_loss, first_grad_norm))) = (sums.minibatches, first_skipped) {
        return Err(UpdateError::AllMinibatchesSkipped {
            minibatches: sums.skipped_minibatches,
            epochs: config.epochs_per_iteration,
            first_loss,
            first_grad_norm,
            step_size,
        });
    }
    let k = sums.minibatches.max(1) as f64;
    Ok(UpdateStats {
        policy_loss: sums.policy_loss / k,
        value_loss: sums.value_loss / k,
        entropy: sums.entropy / k,
        approx_kl: sums.approx_kl / k,
        clip_fraction: sums.clip_fraction / k,
        grad_norm: sums.grad_norm / k,
        minibatches: sums.minibatches,
        skipped_minibatches: sums.skipped_minibatches,
    })
}

/// The step size of `iteration` (1-based): `step_size`, or with annealing
/// `step_size · (1 − (iteration − 1) / total_iterations)`.
pub fn step_size_at(config: &PpoConfig, iteration: u64) -> f64 {
    if config.anneal_step_size {
        let frac = 1.0 - (iteration.saturating_sub(1) as f64) / config.total_iterations as f64;
        config.step_size * frac.max(0.0)
    } else {
        config.step_size
    }
}

/// Explained variance 1 − Var(R − V) / Var(R) of the value predictions
/// (1 = perfect, 0 = no better than a constant, NaN when Var(R) = 0).
pub fn explained_variance(values: &[f64], returns: &[f64]) -> f64 {
    let var = |x: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = x.collect();
        let n = v.len().max(1) as f64;
        let m = v.iter().sum::<f64>() / n;
        v.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / n
    };
    let var_r = var(&mut returns.iter().copied());
    if var_r == 0.0 {
        return f64::NAN;
    }
    1.0 - var(&mut returns.iter().zip(values).map(|(r, v)| r - v)) / var_r
}
