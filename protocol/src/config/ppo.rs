//! `[ppo]`: the PPO learner's hyper-parameters and networks.
//!
//! Every switch of a PPO detail is its own key (as in CleanRL's
//! `ppo_continuous_action.py`); each field's doc gives the usual choice
//! from the "37 implementation details of PPO" study.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::observation::{ACTION_DIM, PRIVILEGED_DIM};
use super::validate::{in_range, int_in_range, join, positive, Validate};
use crate::policy::{
    Activation, MlpLayout, ObservationNormaliser, PolicyLayout, RunningStatistics, StdParameterisation,
};

/// The learner's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// Seed of the learner's random numbers (initial weights, minibatch shuffles).
    pub seed: u64,
    /// libtorch's intra-op threads (`tch::set_num_threads`); 1 leaves the
    /// other cores to the actors.
    pub torch_threads: u64,
    /// Iterations of one training run (also the horizon of step-size annealing).
    pub total_iterations: u64,
    /// Transitions collected per iteration (the report: 256).
    pub samples_per_iteration: u64,
    /// Passes over each iteration's samples (the report: 10).
    pub epochs_per_iteration: u64,
    /// Transitions per shuffled minibatch (the report: 64).
    pub minibatch_size: u64,
    /// Discount γ (the report: 0.995).
    pub discount: f64,
    /// GAE's λ (the report: 0.97).
    pub gae_lambda: f64,
    /// The surrogate's clip ε: ratios are clipped to [1 − ε, 1 + ε] (the report: 0.2).
    pub clip_epsilon: f64,
    /// Adam's step size (the report: 1e-4).
    pub step_size: f64,
    /// Anneal the step size linearly from `step_size` to 0 over
    /// `total_iterations` (usual: true in CleanRL, off in the report).
    pub anneal_step_size: bool,
    /// Adam's β1 (usual: 0.9).
    pub adam_beta1: f64,
    /// Adam's β2 (usual: 0.999).
    pub adam_beta2: f64,
    /// Adam's ε (usual: 1e-5, not PyTorch's 1e-8).
    pub adam_epsilon: f64,
    /// Normalise advantages per minibatch to mean 0, std 1 (usual: true).
    pub normalise_advantages: bool,
    /// At a truncation (the time limit), bootstrap from V(s′) as the episode
    /// would go on (true, correct for a time limit the policy cannot see), or
    /// treat it as the episode's end, worth 0 after it (false: what CleanRL's
    /// `ppo_continuous_action.py` and most PPO code of the report's time do).
    pub bootstrap_truncated: bool,
    /// How the value targets and advantages treat samples made by older
    /// weights (`training.max_policy_lag` > 0): `none` = plain GAE, as if
    /// every sample were on-policy; `vtrace` = IMPALA's V-trace (Espeholt et
    /// al. 2018, eq. 1; Sample Factory's APPO offers it for PPO), which weighs
    /// each step by the truncated ratio π_current(a|s) / π_behaviour(a|s).
    /// PPO's clipped ratio is against the behaviour log-probability either way.
    pub off_policy_correction: OffPolicyCorrection,
    /// V-trace's ρ̄: the ratio in each step's temporal difference is
    /// min(ρ̄, π/μ) (used when `off_policy_correction = "vtrace"`; IMPALA's
    /// and Sample Factory's default: 1). Dimensionless.
    pub vtrace_rho_clip: f64,
    /// V-trace's c̄: the trace carried to earlier steps is λ·min(c̄, π/μ)
    /// (used with `vtrace`; usual: 1, and IMPALA's analysis takes ρ̄ ≥ c̄).
    /// Dimensionless.
    pub vtrace_c_clip: f64,
    /// Clip the value loss around the old values, PPO2 style:
    /// `max((V − R)², (V_old + clip(V − V_old, ±value_clip_epsilon) − R)²)`.
    /// CleanRL's `ppo_continuous_action.py` has it on by default
    /// (`clip_vloss=True`); the implementation studies found it does not help
    /// (Engstrom et al. 2020) or even hurts (Andrychowicz et al. 2021), and
    /// grasp's presets leave it off.
    pub clip_value_loss: bool,
    /// The value clip's range (used when `clip_value_loss`; CleanRL uses
    /// `clip_epsilon`), in the units of the (scaled) returns.
    pub value_clip_epsilon: f64,
    /// Clip the global gradient norm of both networks (usual: true).
    pub clip_gradient_norm: bool,
    /// The gradient-norm limit (used when `clip_gradient_norm`; usual: 0.5).
    pub max_gradient_norm: f64,
    /// Weight of the entropy bonus in the loss (usual for continuous control: 0).
    pub entropy_coefficient: f64,
    /// Weight c of the value loss in the loss, which adds `c × mean((V − R)²)`
    /// (the MSE, no ½ factor). CleanRL adds `vf_coef × ½ MSE` with
    /// `vf_coef = 0.5`, i.e. c = 0.25 here; the presets' 0.5 weights it as
    /// CleanRL's `vf_coef = 1` would. With separate networks and Adam the
    /// weight acts mainly through the shared gradient-norm clip.
    pub value_loss_coefficient: f64,
    /// The policy network.
    pub policy_network: PolicyNetworkConfig,
    /// The value network.
    pub value_network: ValueNetworkConfig,
    /// How the weights start.
    pub initialisation: InitialisationConfig,
    /// Observation normalisation (running mean and variance).
    pub observation_normalisation: NormalisationConfig,
    /// Reward scaling by the running std of the discounted return.
    pub reward_normalisation: NormalisationConfig,
    /// Run artefacts: checkpoints and plots.
    pub run: RunConfig,
}

/// `ppo.off_policy_correction`: how advantages and value targets correct for policy lag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OffPolicyCorrection {
    /// GAE(γ, λ) on every sample, whatever weights made it.
    None,
    /// V-trace targets and advantages, with `vtrace_rho_clip` and `vtrace_c_clip`.
    Vtrace,
}

/// How the Gaussian policy's standard deviation is produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StdParameterisationName {
    /// A learned log-std vector, independent of the observation.
    StateIndependent,
    /// The network's output layer also gives the log-std.
    NetworkHead,
}

/// `[ppo.policy_network]`: observation → hidden layers → mean action (and std).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyNetworkConfig {
    /// Hidden layer sizes (the report: `[5]`).
    pub hidden_sizes: Vec<u64>,
    /// Nonlinearity after each hidden layer (the report: `relu`).
    pub activation: Activation,
    /// Where the standard deviation comes from.
    pub std_parameterisation: StdParameterisationName,
    /// Initial log standard deviation of each action entry, (v_y, ω): the
    /// report's standard-deviation vector at the start (natural log of the
    /// action's units; usual: 0, std 1).
    pub initial_log_std: [f64; ACTION_DIM],
    /// `[min, max]` clamp of a `network_head` log-std (unused for `state_independent`).
    pub log_std_range: [f64; 2],
}

/// `[ppo.value_network]`: observation (and, if asked, the privileged
/// entries) → hidden layers → V.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValueNetworkConfig {
    /// Hidden layer sizes (the report: `[5]`).
    pub hidden_sizes: Vec<u64>,
    /// Nonlinearity after each hidden layer (the report: `relu`).
    pub activation: Activation,
    /// An asymmetric critic: the value network also sees the
    /// [`PRIVILEGED_FIELDS`](super::PRIVILEGED_FIELDS) (friction, mass, the hold timer), appended
    /// raw after the normalised observation. The policy (and so what the
    /// actors run) is unchanged by it. The report: false.
    pub privileged_inputs: bool,
}

/// `[ppo.initialisation]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialisationConfig {
    /// Orthogonal weights with the gains below and zero biases (usual: true);
    /// false = PyTorch's `nn.Linear` default, U(±1/√fan_in) for weights and biases.
    pub orthogonal: bool,
    /// Gain of hidden layers (usual: √2).
    pub hidden_gain: f64,
    /// Gain of the policy's output layer (usual: 0.01, a near-zero start mean).
    pub policy_output_gain: f64,
    /// Gain of the value's output layer (usual: 1).
    pub value_output_gain: f64,
}

/// `[ppo.observation_normalisation]` and `[ppo.reward_normalisation]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalisationConfig {
    /// On or off.
    pub enabled: bool,
    /// Normalised values are clipped to ±this (usual: 10).
    pub clip: f64,
    /// Added to the variance before its square root (usual: 1e-8).
    pub epsilon: f64,
}

/// `[ppo.run]`: what a training run writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// A checkpoint every this many iterations (and after the last one).
    pub checkpoint_every_iterations: u64,
    /// How many of the newest checkpoints are kept (the best is kept as well).
    pub keep_last_checkpoints: u64,
    /// The PNG plots are redrawn every this many iterations (and at the end).
    pub plot_every_iterations: u64,
}

impl PpoConfig {
    /// The policy's layout for observations of `observation_dim` entries
    /// (`config.observation.preset.dim()`) and actions of [`ACTION_DIM`].
    pub fn policy_layout(&self, observation_dim: usize) -> PolicyLayout {
        let net = &self.policy_network;
        PolicyLayout {
            observation_dim,
            hidden_sizes: net.hidden_sizes.iter().map(|&h| h as usize).collect(),
            activation: net.activation,
            action_dim: ACTION_DIM,
            std: match net.std_parameterisation {
                StdParameterisationName::StateIndependent => StdParameterisation::StateIndependent,
                StdParameterisationName::NetworkHead => StdParameterisation::NetworkHead {
                    log_std_min: net.log_std_range[0],
                    log_std_max: net.log_std_range[1],
                },
            },
        }
    }

    /// The observation normaliser the policy runs with, given the learner's
    /// `statistics` (as shipped with the weights): `None` when
    /// `observation_normalisation.enabled` is false, else the statistics with
    /// this config's clip and epsilon. For the actor rebuilding a
    /// [`PolicySnapshot`](crate::policy::PolicySnapshot) from a weights message.
    pub fn observation_normaliser(&self, statistics: RunningStatistics) -> Option<ObservationNormaliser> {
        let n = &self.observation_normalisation;
        n.enabled.then_some(ObservationNormaliser { statistics, clip: n.clip, epsilon: n.epsilon })
    }

    /// The value network's inputs per sample: the observation's
    /// `observation_dim` entries, then [`PRIVILEGED_DIM`] more with
    /// `value_network.privileged_inputs`.
    pub fn value_input_dim(&self, observation_dim: usize) -> usize {
        observation_dim + if self.value_network.privileged_inputs { PRIVILEGED_DIM } else { 0 }
    }

    /// The value network's layout for observations of `observation_dim` entries.
    pub fn value_layout(&self, observation_dim: usize) -> MlpLayout {
        MlpLayout {
            input_dim: self.value_input_dim(observation_dim),
            hidden_sizes: self.value_network.hidden_sizes.iter().map(|&h| h as usize).collect(),
            activation: self.value_network.activation,
            output_dim: 1,
        }
    }
}

fn hidden_sizes(p: &str, key: &str, sizes: &[u64]) -> Result<(), InvalidValue> {
    if sizes.len() > 8 || sizes.iter().any(|&h| !(1..=4096).contains(&h)) {
        return Err(InvalidValue::new(join(p, key), sizes, "must be at most 8 layer sizes, each in [1, 4096]"));
    }
    Ok(())
}

impl Validate for PpoConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        int_in_range(p, "torch_threads", self.torch_threads, 1, 256)?;
        int_in_range(p, "total_iterations", self.total_iterations, 1, 100_000_000)?;
        int_in_range(p, "samples_per_iteration", self.samples_per_iteration, 2, 10_000_000)?;
        int_in_range(p, "epochs_per_iteration", self.epochs_per_iteration, 1, 1000)?;
        int_in_range(p, "minibatch_size", self.minibatch_size, 2, self.samples_per_iteration)?;
        in_range(p, "discount", self.discount, 0.0, 1.0)?;
        in_range(p, "gae_lambda", self.gae_lambda, 0.0, 1.0)?;
        in_range(p, "clip_epsilon", self.clip_epsilon, 1e-3, 1.0)?;
        in_range(p, "step_size", self.step_size, 1e-8, 1.0)?;
        in_range(p, "adam_beta1", self.adam_beta1, 0.0, 0.999_999)?;
        in_range(p, "adam_beta2", self.adam_beta2, 0.0, 0.999_999_9)?;
        in_range(p, "adam_epsilon", self.adam_epsilon, 1e-12, 1.0)?;
        positive(p, "value_clip_epsilon", self.value_clip_epsilon)?;
        in_range(p, "vtrace_rho_clip", self.vtrace_rho_clip, 1e-3, 1e3)?;
        in_range(p, "vtrace_c_clip", self.vtrace_c_clip, 1e-3, 1e3)?;
        positive(p, "max_gradient_norm", self.max_gradient_norm)?;
        in_range(p, "entropy_coefficient", self.entropy_coefficient, 0.0, 1.0)?;
        in_range(p, "value_loss_coefficient", self.value_loss_coefficient, 1e-6, 100.0)?;

        let pn = join(p, "policy_network");
        hidden_sizes(&pn, "hidden_sizes", &self.policy_network.hidden_sizes)?;
        let initial = self.policy_network.initial_log_std;
        if !initial.iter().all(|l| l.is_finite() && (-10.0..=5.0).contains(l)) {
            return Err(InvalidValue::new(join(&pn, "initial_log_std"), initial, "each entry must be in [-10, 5]"));
        }
        let [lo, hi] = self.policy_network.log_std_range;
        if !(lo.is_finite() && hi.is_finite() && lo < hi && (-20.0..=5.0).contains(&lo) && (-20.0..=5.0).contains(&hi))
        {
            return Err(InvalidValue::new(
                join(&pn, "log_std_range"),
                [lo, hi],
                "must be [min, max] with -20 <= min < max <= 5",
            ));
        }
        if self.policy_network.std_parameterisation == StdParameterisationName::NetworkHead
            && !initial.iter().all(|l| (lo..=hi).contains(l))
        {
            return Err(InvalidValue::new(
                join(&pn, "initial_log_std"),
                self.policy_network.initial_log_std,
                "must lie inside log_std_range for a network_head std",
            ));
        }
        hidden_sizes(&join(p, "value_network"), "hidden_sizes", &self.value_network.hidden_sizes)?;

        let init = join(p, "initialisation");
        in_range(&init, "hidden_gain", self.initialisation.hidden_gain, 1e-6, 10.0)?;
        in_range(&init, "policy_output_gain", self.initialisation.policy_output_gain, 1e-6, 10.0)?;
        in_range(&init, "value_output_gain", self.initialisation.value_output_gain, 1e-6, 10.0)?;

        for (name, n) in [
            ("observation_normalisation", &self.observation_normalisation),
            ("reward_normalisation", &self.reward_normalisation),
        ] {
            let q = join(p, name);
            in_range(&q, "clip", n.clip, 1e-3, 1e6)?;
            in_range(&q, "epsilon", n.epsilon, 1e-12, 1.0)?;
        }

        let run = join(p, "run");
        int_in_range(&run, "checkpoint_every_iterations", self.run.checkpoint_every_iterations, 1, 1_000_000)?;
        int_in_range(&run, "keep_last_checkpoints", self.run.keep_last_checkpoints, 1, 10_000)?;
        int_in_range(&run, "plot_every_iterations", self.run.plot_every_iterations, 1, 1_000_000)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use crate::config::{Config, ConfigLoadError};

    fn report_text() -> String {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
        std::fs::read_to_string(path).expect("report.toml is readable")
    }

    fn load(text: &str) -> Result<Config, ConfigLoadError> {
        Config::from_toml_str(text, Path::new("test.toml"))
    }

    #[test]
    fn report_ppo_section_has_the_reports_values() {
        let c = load(&report_text()).unwrap();
        let p = &c.ppo;
        assert_eq!((p.samples_per_iteration, p.epochs_per_iteration, p.minibatch_size), (256, 10, 64));
        assert_eq!((p.discount, p.gae_lambda, p.clip_epsilon, p.step_size), (0.995, 0.97, 0.2, 1e-4));
        assert!(p.reward_normalisation.enabled);
        let layout = p.policy_layout(c.observation.preset.dim());
        assert_eq!((layout.observation_dim, layout.hidden_sizes.clone(), layout.action_dim), (1, vec![5], 2));
        assert_eq!(p.value_layout(1).param_count(), 5 + 5 + 5 + 1);
    }

    #[test]
    fn bad_ppo_values_name_their_key() {
        let text = report_text();
        let cases = [
            ("minibatch_size = 64", "minibatch_size = 512", "ppo.minibatch_size"),
            ("gae_lambda = 0.97", "gae_lambda = 1.5", "ppo.gae_lambda"),
            ("vtrace_rho_clip = 1.0", "vtrace_rho_clip = 0.0", "ppo.vtrace_rho_clip"),
            ("vtrace_c_clip = 1.0", "vtrace_c_clip = -1.0", "ppo.vtrace_c_clip"),
            ("initial_log_std = [0.0, 0.0]", "initial_log_std = [0.0, 9.0]", "ppo.policy_network.initial_log_std"),
            // The policy network comes first in the file.
            ("hidden_sizes = [5]", "hidden_sizes = [0]", "ppo.policy_network.hidden_sizes"),
        ];
        for (from, to, key) in cases {
            assert!(text.contains(from), "report.toml has `{from}`");
            let err = load(&text.replacen(from, to, 1)).unwrap_err();
            assert!(err.to_string().contains(key), "{to}: {err}");
        }
        // Missing and unknown keys are parse errors naming the key.
        let err = load(&text.replacen("clip_epsilon = 0.2\n", "", 1)).unwrap_err();
        assert!(err.to_string().contains("clip_epsilon"), "{err}");
        let err = load(&text.replacen("off_policy_correction = \"none\"\n", "", 1)).unwrap_err();
        assert!(err.to_string().contains("off_policy_correction"), "{err}");
        let err = load(&text.replacen("off_policy_correction = \"none\"", "off_policy_correction = \"retrace\"", 1))
            .unwrap_err();
        assert!(err.to_string().contains("off_policy_correction"), "{err}");
        let err =
            load(&text.replacen("clip_epsilon = 0.2\n", "clip_epsilon = 0.2\nclip_epsilonn = 0.2\n", 1)).unwrap_err();
        assert!(err.to_string().contains("clip_epsilonn"), "{err}");
    }
}
