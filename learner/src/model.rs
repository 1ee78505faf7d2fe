//! The tch model: policy and value networks whose parameters ARE the flat
//! vectors of `protocol`'s layouts.
//!
//! Both networks live in one leaf tensor (`requires_grad`): the policy's flat
//! vector followed by the value network's. Every layer's weight and bias are
//! views into it (one `split_with_sizes` per forward pass) at the offsets
//! [`MlpLayout::layers`] gives. So exporting the policy for the actors is a
//! copy of its slice, the optimiser and the gradient norm work on one tensor
//! (few libtorch calls per minibatch), and the pure-Rust forward pass in
//! `protocol` reads exactly what this model trained.

use grasp_protocol::policy::{Activation, MlpLayout, PolicyLayout, StdParameterisation};
use tch::{Kind, Tensor};

/// The policy's and the value network's flat parameters, with their layouts.
#[derive(Debug)]
pub struct ActorCritic {
    /// Where each policy weight sits (shared with the actors).
    pub policy_layout: PolicyLayout,
    /// Where each value weight sits (learner only).
    pub value_layout: MlpLayout,
    /// `[policy_layout.param_count() + value_layout.param_count()]` f32,
    /// requires grad: the policy's flat vector, then the value network's.
    pub params: Tensor,
}

/// The forward pass of both networks on one batch.
#[derive(Debug)]
pub struct Forward {
    /// Mean action `[n, action_dim]`.
    pub mean: Tensor,
    /// Log-std `[n, action_dim]`.
    pub log_std: Tensor,
    /// V `[n]`.
    pub value: Tensor,
}

/// `MLP(x)` for a batch `x` of `[n, input_dim]`, weights read from `params`
/// (the MLP's flat vector, possibly followed by more entries).
pub fn mlp_forward(params: &Tensor, layout: &MlpLayout, x: &Tensor) -> Tensor {
    mlp_forward_parts(&split_layers(params, layout), layout, x)
}

/// `params` cut into `[w1, b1, w2, b2, …, rest]` (one split op, so autograd
/// has one node for all the views instead of one per tensor); `rest` is
/// present only when `params` is longer than the MLP.
pub fn split_layers(params: &Tensor, layout: &MlpLayout) -> Vec<Tensor> {
    let mut sizes: Vec<i64> = layout.layers().iter().flat_map(|l| [l.weight_len() as i64, l.output as i64]).collect();
    let rest = params.size()[0] - sizes.iter().sum::<i64>();
    if rest > 0 {
        sizes.push(rest);
    }
    params.split_with_sizes(sizes.as_slice(), 0)
}

/// `MLP(x)` with the layer tensors from [`split_layers`].
pub fn mlp_forward_parts(parts: &[Tensor], layout: &MlpLayout, x: &Tensor) -> Tensor {
    let layers = layout.layers();
    let last = layers.len() - 1;
    let mut h = x.shallow_clone();
    for (i, l) in layers.iter().enumerate() {
        let w = parts[2 * i].view([l.output as i64, l.input as i64]);
        h = h.linear(&w, Some(&parts[2 * i + 1]));
        if i != last {
            h = match layout.activation {
                Activation::Relu => h.relu(),
                Activation::Tanh => h.tanh(),
            };
        }
    }
    h
}

impl ActorCritic {
    /// A model with the given flat weights (copied into a new leaf tensor).
    pub fn from_flat(policy_layout: PolicyLayout, value_layout: MlpLayout, policy: &[f32], value: &[f32]) -> Self {
        assert_eq!(policy.len(), policy_layout.param_count(), "policy weights do not fit the policy layout");
        assert_eq!(value.len(), value_layout.param_count(), "value weights do not fit the value layout");
        Self {
            params: Tensor::from_slice(&[policy, value].concat()).set_requires_grad(true),
            policy_layout,
            value_layout,
        }
    }

    /// Number of policy entries at the front of [`params`](Self::params).
    pub fn policy_len(&self) -> usize {
        self.policy_layout.param_count()
    }

    /// `params` cut into the policy's layer tensors (then its log-std vector,
    /// if state-independent) and the value network's layer tensors.
    fn split(&self) -> (Vec<Tensor>, Vec<Tensor>) {
        let sizes = |layout: &MlpLayout| -> Vec<i64> {
            layout.layers().iter().flat_map(|l| [l.weight_len() as i64, l.output as i64]).collect()
        };
        let mut all = sizes(&self.policy_layout.mlp());
        if self.policy_layout.log_std_offset().is_some() {
            all.push(self.policy_layout.action_dim as i64);
        }
        let policy_parts = all.len();
        all.extend(sizes(&self.value_layout));
        let mut parts = self.params.split_with_sizes(all.as_slice(), 0);
        let value = parts.split_off(policy_parts);
        (parts, value)
    }

    fn policy_head(&self, parts: &[Tensor], obs: &Tensor) -> (Tensor, Tensor) {
        let a = self.policy_layout.action_dim as i64;
        let mlp = self.policy_layout.mlp();
        let out = mlp_forward_parts(parts, &mlp, obs);
        match self.policy_layout.std {
            StdParameterisation::StateIndependent => {
                // The log-std vector is what follows the MLP's weights.
                let log_std = parts[2 * mlp.layers().len()].expand_as(&out);
                (out, log_std)
            }
            StdParameterisation::NetworkHead { log_std_min, log_std_max } => {
                let mean = out.narrow(1, 0, a);
                let log_std = out.narrow(1, a, a).clamp(log_std_min, log_std_max);
                (mean, log_std)
            }
        }
    }

    /// The Gaussian's mean `[n, action_dim]` and log-std `[n, action_dim]`
    /// for normalised observations `[n, observation_dim]`.
    pub fn policy_forward(&self, obs: &Tensor) -> (Tensor, Tensor) {
        self.policy_head(&self.split().0, obs)
    }

    /// V for the value network's inputs `[n, value_input_dim]` (normalised
    /// observations, then any privileged entries), shape `[n]`.
    pub fn value_forward(&self, value_inputs: &Tensor) -> Tensor {
        mlp_forward_parts(&self.split().1, &self.value_layout, value_inputs).squeeze_dim(1)
    }

    /// Both networks on one batch (one split of the parameters): the policy
    /// on normalised observations `obs`, V on `value_inputs` (the same,
    /// with privileged entries appended for an asymmetric critic).
    pub fn forward(&self, obs: &Tensor, value_inputs: &Tensor) -> Forward {
        let (policy, value) = self.split();
        let (mean, log_std) = self.policy_head(&policy, obs);
        Forward { mean, log_std, value: mlp_forward_parts(&value, &self.value_layout, value_inputs).squeeze_dim(1) }
    }

    /// The policy's flat weights, as shipped to the actors.
    pub fn policy_flat(&self) -> Vec<f32> {
        flat(&self.params.narrow(0, 0, self.policy_len() as i64))
    }

    /// The value network's flat weights.
    pub fn value_flat(&self) -> Vec<f32> {
        flat(&self.params.narrow(0, self.policy_len() as i64, self.value_layout.param_count() as i64))
    }

    /// The parameters the optimiser updates.
    pub fn parameters(&self) -> [&Tensor; 1] {
        [&self.params]
    }
}

/// A 1-D f32 tensor's values.
pub fn flat(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.detach().to_kind(Kind::Float).contiguous()).expect("a 1-D f32 tensor")
}

/// Log-density of `actions` under the diagonal Gaussian (mean, log_std), summed
/// over action entries: `[n]`.
pub fn gaussian_log_prob(mean: &Tensor, log_std: &Tensor, actions: &Tensor) -> Tensor {
    let z = (actions - mean) / log_std.exp();
    (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln()).sum_dim_intlist(1, false, Kind::Float)
}

/// Entropy of the diagonal Gaussian, summed over action entries: `[n]`.
pub fn gaussian_entropy(log_std: &Tensor) -> Tensor {
    (log_std + 0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln()).sum_dim_intlist(1, false, Kind::Float)
}
