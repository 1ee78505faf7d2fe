//! The tch model: policy and value networks whose parameters ARE the flat
//! vectors of `protocol`'s layouts.
//!
//! Each network is one leaf tensor (`requires_grad`); every layer's weight
//! and bias are views (`narrow` + `view`) into it at the offsets
//! [`MlpLayout::layers`] gives. So exporting the policy for the actors is a
//! copy of one tensor, the optimiser updates two tensors, and the
//! pure-Rust forward pass in `protocol` reads exactly what this model trained.

use grasp_protocol::policy::{Activation, MlpLayout, PolicyLayout, StdParameterisation};
use tch::{Kind, Tensor};

/// The policy's flat parameters and the value network's, with their layouts.
#[derive(Debug)]
pub struct ActorCritic {
    /// Where each policy weight sits (shared with the actors).
    pub policy_layout: PolicyLayout,
    /// Where each value weight sits (learner only).
    pub value_layout: MlpLayout,
    /// `[policy_layout.param_count()]` f32, requires grad.
    pub policy_params: Tensor,
    /// `[value_layout.param_count()]` f32, requires grad.
    pub value_params: Tensor,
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
    /// A model with the given flat weights (copied into new leaf tensors).
    pub fn from_flat(policy_layout: PolicyLayout, value_layout: MlpLayout, policy: &[f32], value: &[f32]) -> Self {
        assert_eq!(policy.len(), policy_layout.param_count(), "policy weights do not fit the policy layout");
        assert_eq!(value.len(), value_layout.param_count(), "value weights do not fit the value layout");
        Self {
            policy_params: Tensor::from_slice(policy).set_requires_grad(true),
            value_params: Tensor::from_slice(value).set_requires_grad(true),
            policy_layout,
            value_layout,
        }
    }

    /// The Gaussian's mean `[n, action_dim]` and log-std `[n, action_dim]`
    /// for normalised observations `[n, observation_dim]`.
    pub fn policy_forward(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let a = self.policy_layout.action_dim as i64;
        let mlp = self.policy_layout.mlp();
        let parts = split_layers(&self.policy_params, &mlp);
        let out = mlp_forward_parts(&parts, &mlp, obs);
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

    /// V for normalised observations `[n, observation_dim]`, shape `[n]`.
    pub fn value_forward(&self, obs: &Tensor) -> Tensor {
        mlp_forward(&self.value_params, &self.value_layout, obs).squeeze_dim(1)
    }

    /// The policy's flat weights, as shipped to the actors.
    pub fn policy_flat(&self) -> Vec<f32> {
        flat(&self.policy_params)
    }

    /// The value network's flat weights.
    pub fn value_flat(&self) -> Vec<f32> {
        flat(&self.value_params)
    }

    /// The parameters the optimiser updates, policy first.
    pub fn parameters(&self) -> [&Tensor; 2] {
        [&self.policy_params, &self.value_params]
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
