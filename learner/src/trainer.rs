//! The learner's state and one training iteration:
//! collect → normalise → values (and, for V-trace, the current policy's
//! log-probabilities) → scaled rewards → GAE or V-trace → PPO update →
//! update the observation statistics → publish the new policy.

use std::time::Instant;

use grasp_protocol::config::{Config, OffPolicyCorrection, ACTION_DIM};
use grasp_protocol::policy::{PolicyLayout, PolicySnapshot};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Kind, Tensor};

use crate::init::{init_mlp, InitScheme};
use crate::metrics::{Charts, IterationMetrics, Losses, Timing};
use crate::model::{gaussian_log_prob, ActorCritic};
use crate::normalise::{ObservationNormalisation, RewardScaler};
use crate::ppo::adam::Adam;
use crate::ppo::gae::{gae, GaeInputs};
use crate::ppo::update::{explained_variance, ppo_update, step_size_at, PpoBatch, UpdateError};
use crate::ppo::vtrace::{vtrace, PolicyLogProbs, VtraceClips};
use crate::rollout::{FragmentError, RolloutBatch, RolloutSource, SourceError};

/// A training iteration failed.
#[derive(Debug, thiserror::Error)]
pub enum IterationError {
    /// The source failed.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The source delivered a broken fragment.
    #[error("the rollout source delivered a bad fragment: {0}")]
    Fragment(#[from] FragmentError),
    /// The source delivered nothing.
    #[error("the rollout source delivered an empty batch")]
    Empty,
    /// The PPO update took no step (every minibatch was non-finite).
    #[error("iteration {iteration}: {source}")]
    Update {
        /// The iteration (1-based) whose update failed.
        iteration: u64,
        /// Why.
        #[source]
        source: UpdateError,
    },
}

/// What one batch trains on, before it becomes tensors.
#[derive(Debug, Clone, PartialEq)]
pub struct Targets {
    /// Raw observations `[n, observation_dim]` (they update the statistics after the update).
    pub raw_observations: Vec<f32>,
    /// The same, normalised with the current statistics.
    pub normalised_observations: Vec<f32>,
    /// The value network's inputs `[n, value_input_dim]`: the normalised
    /// observations, each followed by its privileged entries with
    /// `ppo.value_network.privileged_inputs` (else the same as above).
    pub value_inputs: Vec<f32>,
    /// Advantages `[n]`: GAE's, or V-trace's with `ppo.off_policy_correction = "vtrace"`.
    pub advantages: Vec<f64>,
    /// Value targets `[n]`: GAE's returns Â + V_old, or V-trace's v_t.
    pub returns: Vec<f64>,
    /// V(s_t) `[n]` under the current weights, before the update.
    pub old_values: Vec<f64>,
    /// Mean of (current version − sample's version).
    pub policy_lag_mean: f64,
    /// Largest such lag.
    pub policy_lag_max: u64,
    /// Scaled rewards clipped to ±`ppo.reward_normalisation.clip`.
    pub rewards_clipped: u64,
    /// The importance ratios V-trace weighed the samples by (`None` without V-trace).
    pub vtrace: Option<VtraceStats>,
}

/// V-trace's importance ratios π/μ over a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VtraceStats {
    /// The mean of |log π/μ| (nats): 0 on-policy (up to rounding between
    /// the actors' forward pass and libtorch's), larger the older the
    /// samples. (The mean ratio itself tells nothing: its expectation
    /// under μ is 1.)
    pub log_ratio_abs_mean: f64,
    /// The fraction of ratios above ρ̄, which truncation cut to ρ̄.
    pub rho_truncated_fraction: f64,
}

impl VtraceStats {
    /// Of `ratios` (not empty), truncated at `rho_clip`.
    fn of(ratios: &[f64], rho_clip: f64) -> Self {
        let n = ratios.len() as f64;
        Self {
            log_ratio_abs_mean: ratios.iter().map(|r| r.ln().abs()).sum::<f64>() / n,
            rho_truncated_fraction: ratios.iter().filter(|&&r| r > rho_clip).count() as f64 / n,
        }
    }
}

/// Everything the learner trains and keeps.
#[derive(Debug)]
pub struct Learner {
    /// The whole config (checkpoints record it).
    pub config: Config,
    /// Policy and value networks.
    pub model: ActorCritic,
    /// The optimiser's state.
    pub adam: Adam,
    /// Observation statistics (shipped with the weights).
    pub observation_normalisation: ObservationNormalisation,
    /// Reward scaling.
    pub reward_scaler: RewardScaler,
    /// Iterations completed.
    pub iteration: u64,
    /// Version of the current weights: +1 per update.
    pub policy_version: u64,
    /// Environment steps trained on.
    pub env_steps: u64,
}

/// Sets libtorch's thread count from `ppo.torch_threads`.
pub fn set_torch_threads(config: &Config) {
    tch::set_num_threads(config.ppo.torch_threads as i32);
}

impl Learner {
    /// Fresh networks, initialised from `ppo.seed`.
    pub fn new(config: &Config) -> Self {
        let ppo = &config.ppo;
        let observation_dim = config.observation.preset.dim();
        let policy_layout = ppo.policy_layout(observation_dim);
        let value_layout = ppo.value_layout(observation_dim);
        let mut rng = ChaCha8Rng::seed_from_u64(ppo.seed);
        let scheme = |output_gain| {
            if ppo.initialisation.orthogonal {
                InitScheme::Orthogonal { hidden_gain: ppo.initialisation.hidden_gain, output_gain }
            } else {
                InitScheme::TorchDefault
            }
        };
        let mut policy = vec![0.0f32; policy_layout.param_count()];
        let mlp = policy_layout.mlp();
        let mlp_len = mlp.param_count();
        init_mlp(&mlp, scheme(ppo.initialisation.policy_output_gain), &mut rng, &mut policy[..mlp_len]);
        let initial_log_std = ppo.policy_network.initial_log_std.map(|l| l as f32);
        let start = match policy_layout.log_std_offset() {
            // The state-independent log-std vector starts at initial_log_std.
            Some(offset) => offset,
            // A network head starts near it: its log-std bias is initial_log_std.
            None => mlp.layers().last().expect("an MLP has a layer").bias_offset + ACTION_DIM,
        };
        policy[start..start + ACTION_DIM].copy_from_slice(&initial_log_std);
        let mut value = vec![0.0f32; value_layout.param_count()];
        init_mlp(&value_layout, scheme(ppo.initialisation.value_output_gain), &mut rng, &mut value);
        let model = ActorCritic::from_flat(policy_layout, value_layout, &policy, &value);
        let adam = Adam::new(&model.parameters(), ppo.adam_beta1, ppo.adam_beta2, ppo.adam_epsilon);
        Self {
            config: config.clone(),
            observation_normalisation: ObservationNormalisation::new(ppo, observation_dim),
            reward_scaler: RewardScaler::new(ppo),
            model,
            adam,
            iteration: 0,
            policy_version: 0,
            env_steps: 0,
        }
    }

    /// The policy layout.
    pub fn policy_layout(&self) -> &PolicyLayout {
        &self.model.policy_layout
    }

    /// The current policy as the actors get it: flat weights, observation
    /// normaliser and version.
    pub fn snapshot(&self) -> PolicySnapshot {
        PolicySnapshot::from_parts(
            self.model.policy_layout.clone(),
            self.model.policy_flat(),
            self.observation_normalisation.normaliser.clone(),
            self.policy_version,
        )
        .expect("the learner's own weights fit its layout")
    }

    /// One iteration: collects `ppo.samples_per_iteration` steps from
    /// `source`, updates, and publishes the new policy to it.
    pub fn iterate(&mut self, source: &mut dyn RolloutSource) -> Result<IterationMetrics, IterationError> {
        let start = Instant::now();
        let batch = source.collect(self.config.ppo.samples_per_iteration as usize)?;
        let collect_s = start.elapsed().as_secs_f64();
        let update_start = Instant::now();
        let (charts_partial, losses) = self.train_on(&batch, &mut || source.keep_alive())?;
        let update_s = update_start.elapsed().as_secs_f64();
        let publish_start = Instant::now();
        source.publish_policy(&self.snapshot())?;
        let publish_s = publish_start.elapsed().as_secs_f64();
        let iteration_s = start.elapsed().as_secs_f64();
        let samples = batch.len() as u64;
        // Means of the episodes' sums, where there were any.
        let e = &batch.episodes;
        let mean = |sum: f64| (e.episodes > 0).then(|| sum / f64::from(e.episodes));
        Ok(IterationMetrics {
            iteration: self.iteration,
            policy_version: self.policy_version,
            env_steps: self.env_steps,
            samples,
            charts: Charts {
                episodes: u64::from(e.episodes),
                episode_return_mean: mean(e.return_sum),
                episode_length_mean: mean(e.length_sum_steps as f64),
                success_rate: mean(f64::from(e.successes)),
                ..charts_partial
            },
            losses,
            time: Timing {
                collect_s,
                update_s,
                publish_s,
                iteration_s,
                samples_per_s: samples as f64 / iteration_s.max(1e-12),
            },
        })
    }

    /// Normalised observations, V_old, scaled rewards and GAE (or V-trace)
    /// for `batch` (advances the reward scaler's running statistics).
    pub fn compute_targets(&mut self, batch: &RolloutBatch) -> Result<Targets, IterationError> {
        let observation_dim = self.model.policy_layout.observation_dim;
        let action_dim = self.model.policy_layout.action_dim;
        if batch.is_empty() {
            return Err(IterationError::Empty);
        }
        let privileged_dim = self.config.ppo.value_input_dim(observation_dim) - observation_dim;
        for f in &batch.fragments {
            f.check(observation_dim, action_dim, privileged_dim)?;
        }
        let ppo = self.config.ppo.clone();
        let n = batch.len();

        // Flatten; normalise observations with the statistics shipped with the
        // current weights version (they take in this batch only after the
        // update). At lag 0 every sample was collected by that version, so
        // these are exactly the inputs the actors' policy saw. A sample of an
        // older version (`training.max_policy_lag` > 0) was normalised by that
        // version's statistics when it acted: its stored log μ stays the
        // behaviour policy's own, while π, V and V-trace's target policy below
        // are the current network on the current statistics, so the ratio
        // compares the two policies on the same raw observation.
        let mut raw = Vec::with_capacity(n * observation_dim);
        let mut boot_raw = Vec::new();
        for f in &batch.fragments {
            raw.extend_from_slice(&f.observations);
            for b in &f.bootstraps {
                boot_raw.extend_from_slice(&b.observation);
            }
        }
        let mut normalised = raw.clone();
        self.observation_normalisation.normalise_rows(&mut normalised);
        let mut boot_normalised = boot_raw;
        self.observation_normalisation.normalise_rows(&mut boot_normalised);
        let n_boot = boot_normalised.len() / observation_dim.max(1);

        // The value network's inputs: the normalised observation, then with
        // `ppo.value_network.privileged_inputs` the state's privileged
        // entries, raw (an asymmetric critic; the policy never sees them). A
        // bootstrap state takes its step's entries.
        let (mut step_privileged, mut boot_privileged) = (Vec::new(), Vec::new());
        if privileged_dim > 0 {
            for f in &batch.fragments {
                step_privileged.extend_from_slice(&f.privileged);
                for b in &f.bootstraps {
                    boot_privileged.extend_from_slice(&f.privileged[b.step * privileged_dim..][..privileged_dim]);
                }
            }
        }
        let value_inputs = append_columns(&normalised, observation_dim, &step_privileged, privileged_dim);
        let boot_value_inputs = append_columns(&boot_normalised, observation_dim, &boot_privileged, privileged_dim);

        // V(s_t) for every step and V(s') for every bootstrap state, one pass.
        let all_inputs = Tensor::from_slice(&[value_inputs.as_slice(), boot_value_inputs.as_slice()].concat())
            .view([(n + n_boot) as i64, (observation_dim + privileged_dim) as i64]);
        let all_values: Vec<f32> = tch::no_grad(|| crate::model::flat(&self.model.value_forward(&all_inputs)));
        let (values, boot_values) = all_values.split_at(n);

        // V-trace's target policy: log π(a_t|s_t) of the sampled actions under
        // the current weights, before the update (one pass over the batch, as
        // for the values). The behaviour log μ(a_t|s_t) is what the actor stored.
        let target_log_probs: Option<Vec<f32>> =
            (ppo.off_policy_correction == OffPolicyCorrection::Vtrace).then(|| {
                let actions: Vec<f32> = batch.fragments.iter().flat_map(|f| f.actions.iter().copied()).collect();
                let actions = Tensor::from_slice(&actions).view([n as i64, action_dim as i64]);
                let observations = Tensor::from_slice(&normalised).view([n as i64, observation_dim as i64]);
                tch::no_grad(|| {
                    let (mean, log_std) = self.model.policy_forward(&observations);
                    crate::model::flat(&gaussian_log_prob(&mean, &log_std, &actions))
                })
            });

        // Scaled rewards and GAE (or V-trace) per fragment.
        let mut advantages = Vec::with_capacity(n);
        let mut returns = Vec::with_capacity(n);
        let mut old_values = Vec::with_capacity(n);
        let (mut offset, mut boot_offset) = (0usize, 0usize);
        let mut lag_sum = 0u64;
        let mut lag_max = 0u64;
        let mut rewards_clipped = 0u64;
        let mut ratios = Vec::new();
        for f in &batch.fragments {
            let t_len = f.len();
            let v: Vec<f64> = values[offset..offset + t_len].iter().map(|&x| f64::from(x)).collect();
            let scaled = self.reward_scaler.scale_fragment(f);
            rewards_clipped += scaled.clipped;
            let rewards = scaled.rewards;
            let mut next_values = vec![0.0f64; t_len];
            let cut: Vec<bool> = (0..t_len).map(|t| !f.continues_after(t)).collect();
            // V(s') is the bootstrap's where the fragment gives one (the steps
            // `needs_bootstrap` names, checked above), the next step's inside
            // an episode, and unused (0) after a termination.
            let mut boots = f.bootstraps.iter().peekable();
            for t in 0..t_len {
                if boots.peek().is_some_and(|b| b.step == t) {
                    boots.next();
                    next_values[t] = f64::from(boot_values[boot_offset]);
                    boot_offset += 1;
                } else if f.continues_after(t) {
                    next_values[t] = v[t + 1];
                }
                let lag = self.policy_version.saturating_sub(f.policy_versions[t]);
                lag_sum += lag;
                lag_max = lag_max.max(lag);
            }
            // ppo.bootstrap_truncated = false: a truncation ends the episode's worth, as a termination does.
            let ends: Vec<bool> = if ppo.bootstrap_truncated {
                f.terminated.clone()
            } else {
                f.terminated.iter().zip(&f.truncated).map(|(&term, &trunc)| term || trunc).collect()
            };
            let inputs =
                GaeInputs { rewards: &rewards, values: &v, next_values: &next_values, terminated: &ends, cut: &cut };
            match &target_log_probs {
                // Every sample as if on-policy: GAE(γ, λ).
                None => {
                    let out = gae(inputs, ppo.discount, ppo.gae_lambda);
                    advantages.extend(out.advantages);
                    returns.extend(out.returns);
                }
                // V-trace: the same inputs, each step weighted by the truncated π/μ.
                Some(target) => {
                    let target: Vec<f64> = target[offset..offset + t_len].iter().map(|&x| f64::from(x)).collect();
                    let behaviour: Vec<f64> = f.log_probs.iter().map(|&x| f64::from(x)).collect();
                    let out = vtrace(
                        inputs,
                        PolicyLogProbs { target: &target, behaviour: &behaviour },
                        ppo.discount,
                        ppo.gae_lambda,
                        VtraceClips { rho: ppo.vtrace_rho_clip, c: ppo.vtrace_c_clip },
                    );
                    advantages.extend(out.advantages);
                    returns.extend(out.value_targets);
                    ratios.extend(out.ratios);
                }
            }
            old_values.extend(v);
            offset += t_len;
        }
        Ok(Targets {
            raw_observations: raw,
            normalised_observations: normalised,
            value_inputs,
            advantages,
            returns,
            old_values,
            policy_lag_mean: lag_sum as f64 / n as f64,
            policy_lag_max: lag_max,
            rewards_clipped,
            vtrace: (!ratios.is_empty()).then(|| VtraceStats::of(&ratios, ppo.vtrace_rho_clip)),
        })
    }

    /// The learner's side of an iteration on an already collected batch:
    /// everything but collection and publication. `between_epochs` runs
    /// after every PPO epoch (a distributed learner serves its transport
    /// there during a long update; pass `&mut || {}` when nothing needs it).
    pub fn train_on(
        &mut self,
        batch: &RolloutBatch,
        between_epochs: &mut dyn FnMut(),
    ) -> Result<(Charts, Losses), IterationError> {
        let targets = self.compute_targets(batch)?;
        let observation_dim = self.model.policy_layout.observation_dim;
        let action_dim = self.model.policy_layout.action_dim;
        let ppo = self.config.ppo.clone();
        let n = targets.advantages.len();
        let Targets {
            raw_observations: raw, normalised_observations: normalised, advantages, returns, old_values, ..
        } = &targets;
        let value_inputs = &targets.value_inputs;
        let value_input_dim = ppo.value_input_dim(observation_dim);
        let ev = explained_variance(old_values, returns);

        let to_tensor = |v: &[f64]| Tensor::from_slice(v).to_kind(Kind::Float);
        let actions: Vec<f32> = batch.fragments.iter().flat_map(|f| f.actions.iter().copied()).collect();
        let log_probs: Vec<f32> = batch.fragments.iter().flat_map(|f| f.log_probs.iter().copied()).collect();
        let ppo_batch = PpoBatch {
            observations: Tensor::from_slice(normalised).view([n as i64, observation_dim as i64]),
            value_inputs: (value_input_dim > observation_dim)
                .then(|| Tensor::from_slice(value_inputs).view([n as i64, value_input_dim as i64])),
            actions: Tensor::from_slice(&actions).view([n as i64, action_dim as i64]),
            old_log_probs: Tensor::from_slice(&log_probs),
            advantages: to_tensor(advantages),
            returns: to_tensor(returns),
            old_values: to_tensor(old_values),
        };

        // The update, with this iteration's step size and its own shuffle stream.
        let iteration = self.iteration + 1;
        let step_size = step_size_at(&ppo, iteration);
        let mut rng = ChaCha8Rng::seed_from_u64(ppo.seed);
        rng.set_stream(iteration);
        let stats = ppo_update(&self.model, &mut self.adam, &ppo_batch, &ppo, step_size, &mut rng, between_epochs)
            .map_err(|source| IterationError::Update { iteration, source })?;

        // Now the observation statistics take in this batch; they ship with
        // the new weights.
        self.observation_normalisation.update(raw);
        self.iteration = iteration;
        self.policy_version += 1;
        self.env_steps += n as u64;
        let charts = Charts {
            episodes: 0,
            episode_return_mean: None,
            episode_length_mean: None,
            success_rate: None,
            step_size,
            policy_lag_mean: targets.policy_lag_mean,
            policy_lag_max: targets.policy_lag_max,
            rewards_clipped: targets.rewards_clipped,
        };
        let losses = Losses {
            vtrace_log_ratio_abs_mean: targets.vtrace.map(|v| v.log_ratio_abs_mean),
            vtrace_rho_truncated_fraction: targets.vtrace.map(|v| v.rho_truncated_fraction),
            ..Losses::new(&stats, ev)
        };
        Ok((charts, losses))
    }
}

/// `rows` (`[m, dim]`, row-major) with each row followed by its `extra_dim`
/// entries of `extra` (`[m, extra_dim]`); `rows` itself when `extra_dim` is 0.
fn append_columns(rows: &[f32], dim: usize, extra: &[f32], extra_dim: usize) -> Vec<f32> {
    if extra_dim == 0 {
        return rows.to_vec();
    }
    let mut out = Vec::with_capacity(rows.len() + extra.len());
    for (row, more) in rows.chunks_exact(dim.max(1)).zip(extra.chunks_exact(extra_dim)) {
        out.extend_from_slice(row);
        out.extend_from_slice(more);
    }
    out
}
