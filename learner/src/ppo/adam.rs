//! Adam (Kingma and Ba 2015) as `torch.optim.Adam` computes it, written out so
//! its state (moments, step count) goes into checkpoints and `--resume`
//! continues the same optimisation:
//!
//! m ← β1 m + (1 − β1) g;  v ← β2 v + (1 − β2) g²;
//! θ ← θ − lr · (m / (1 − β1ᵗ)) / (√(v / (1 − β2ᵗ)) + ε).

use tch::Tensor;

/// Adam's moments for a list of parameter tensors.
#[derive(Debug)]
pub struct Adam {
    /// β1.
    pub beta1: f64,
    /// β2.
    pub beta2: f64,
    /// ε, added to √v̂.
    pub epsilon: f64,
    /// Steps taken so far (t).
    pub steps: u64,
    /// First moments, one per parameter tensor.
    pub first_moments: Vec<Tensor>,
    /// Second moments, one per parameter tensor.
    pub second_moments: Vec<Tensor>,
}

impl Adam {
    /// Zero moments for `params`.
    pub fn new(params: &[&Tensor], beta1: f64, beta2: f64, epsilon: f64) -> Self {
        Self {
            beta1,
            beta2,
            epsilon,
            steps: 0,
            first_moments: params.iter().map(|p| p.zeros_like().detach()).collect(),
            second_moments: params.iter().map(|p| p.zeros_like().detach()).collect(),
        }
    }

    /// One step on `params` with their current gradients and step size `lr`.
    pub fn step(&mut self, params: &[&Tensor], lr: f64) {
        self.steps += 1;
        let t = self.steps as i32;
        let bias1 = 1.0 - self.beta1.powi(t);
        let bias2 = 1.0 - self.beta2.powi(t);
        tch::no_grad(|| {
            for ((p, m), v) in params.iter().zip(&mut self.first_moments).zip(&mut self.second_moments) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                // m ← β1 m + (1 − β1) g and v ← β2 v + (1 − β2) g², as lerps.
                let _ = m.lerp_(&g, 1.0 - self.beta1);
                let _ = v.lerp_(&g.square(), 1.0 - self.beta2);
                // θ ← θ − (lr / (1 − β1ᵗ)) · m / (√(v / (1 − β2ᵗ)) + ε).
                let denominator = (&*v / bias2).sqrt() + self.epsilon;
                let update = &*m / denominator * (-lr / bias1);
                let _ = p.shallow_clone().g_add_(&update);
            }
        });
    }
}

/// Sets every gradient of `params` to zero (or leaves it undefined).
pub fn zero_grad(params: &[&Tensor]) {
    for p in params {
        p.shallow_clone().zero_grad();
    }
}

/// The global L2 norm of all gradients together (before any clipping).
pub fn global_grad_norm(params: &[&Tensor]) -> f64 {
    tch::no_grad(|| {
        let norms: Vec<Tensor> = params.iter().map(|p| p.grad()).filter(|g| g.defined()).map(|g| g.norm()).collect();
        if norms.is_empty() {
            return 0.0;
        }
        f64::try_from(Tensor::stack(&norms, 0).norm()).unwrap_or(f64::NAN)
    })
}

/// Scales all gradients so their global norm is at most `max_norm`
/// (`torch.nn.utils.clip_grad_norm_`); `norm` is [`global_grad_norm`]'s value.
pub fn clip_grad_norm(params: &[&Tensor], norm: f64, max_norm: f64) {
    let coefficient = max_norm / (norm + 1e-6);
    if coefficient < 1.0 {
        tch::no_grad(|| {
            for p in params {
                let mut g = p.grad();
                if g.defined() {
                    let _ = g.g_mul_scalar_(coefficient);
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two steps on f(θ) = Σ θ², checked against the formula by hand.
    #[test]
    fn matches_the_adam_formula() {
        let p = Tensor::from_slice(&[1.0f32, -2.0]).set_requires_grad(true);
        let mut adam = Adam::new(&[&p], 0.9, 0.999, 1e-8);
        let mut theta = [1.0f64, -2.0];
        let (mut m, mut v) = ([0.0f64; 2], [0.0f64; 2]);
        for t in 1..=2 {
            zero_grad(&[&p]);
            p.square().sum(tch::Kind::Float).backward();
            adam.step(&[&p], 0.1);
            for i in 0..2 {
                let g = 2.0 * theta[i];
                m[i] = 0.9 * m[i] + 0.1 * g;
                v[i] = 0.999 * v[i] + 0.001 * g * g;
                let mh = m[i] / (1.0 - 0.9f64.powi(t));
                let vh = v[i] / (1.0 - 0.999f64.powi(t));
                theta[i] -= 0.1 * mh / (vh.sqrt() + 1e-8);
            }
        }
        let got = Vec::<f32>::try_from(&p.detach()).unwrap();
        for i in 0..2 {
            assert!((f64::from(got[i]) - theta[i]).abs() < 1e-5, "{got:?} vs {theta:?}");
        }
    }
}
