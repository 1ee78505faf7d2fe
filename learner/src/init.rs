//! Initial weights, written straight into the flat vectors (pure Rust, from
//! the learner's seeded generator, so a seed gives the same network on every
//! machine and libtorch build).
//!
//! - Orthogonal (Saxe et al. 2014; the PPO details study): each weight
//!   matrix is `gain · Q`, `Q` with orthonormal rows or columns from a
//!   Gaussian matrix (Gram-Schmidt, signs fixed so `R` has a positive
//!   diagonal, as `torch.nn.init.orthogonal_` does); biases 0.
//! - Otherwise PyTorch's `nn.Linear` default: weights and biases
//!   U(−1/√fan_in, 1/√fan_in).

use grasp_protocol::policy::MlpLayout;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal, Uniform};

/// How one MLP's layers start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitScheme {
    /// Orthogonal weights with these gains, zero biases.
    Orthogonal {
        /// Gain of every hidden layer (√2 for ReLU/tanh nets, usually).
        hidden_gain: f64,
        /// Gain of the output layer.
        output_gain: f64,
    },
    /// PyTorch's `nn.Linear` default.
    TorchDefault,
}

/// Fills `params` (the MLP's flat vector, `layout.param_count()` long).
pub fn init_mlp(layout: &MlpLayout, scheme: InitScheme, rng: &mut impl Rng, params: &mut [f32]) {
    let layers = layout.layers();
    let last = layers.len() - 1;
    for (i, l) in layers.iter().enumerate() {
        let w = &mut params[l.weight_offset..l.weight_offset + l.weight_len()];
        match scheme {
            InitScheme::Orthogonal { hidden_gain, output_gain } => {
                let gain = if i == last { output_gain } else { hidden_gain };
                let q = orthogonal(l.output, l.input, rng);
                for (dst, v) in w.iter_mut().zip(q) {
                    *dst = (gain * v) as f32;
                }
                params[l.bias_offset..l.bias_offset + l.output].fill(0.0);
            }
            InitScheme::TorchDefault => {
                let bound = 1.0 / (l.input as f64).sqrt();
                let u = Uniform::new_inclusive(-bound, bound).expect("a finite bound");
                for dst in w.iter_mut() {
                    *dst = u.sample(rng) as f32;
                }
                for dst in &mut params[l.bias_offset..l.bias_offset + l.output] {
                    *dst = u.sample(rng) as f32;
                }
            }
        }
    }
}

/// A `rows × cols` row-major matrix with orthonormal rows (rows ≤ cols) or
/// orthonormal columns (rows > cols).
pub fn orthogonal(rows: usize, cols: usize, rng: &mut impl Rng) -> Vec<f64> {
    // Work on a tall matrix (n ≥ k) and orthonormalise its k columns.
    let (n, k, transpose) = if rows >= cols { (rows, cols, false) } else { (cols, rows, true) };
    let mut columns: Vec<Vec<f64>> = (0..k).map(|_| (0..n).map(|_| StandardNormal.sample(rng)).collect()).collect();
    // Modified Gram-Schmidt: R's diagonal is each column's remaining norm,
    // positive, which is the sign convention of torch's orthogonal_.
    for j in 0..k {
        for p in 0..j {
            let dot: f64 = columns[j].iter().zip(&columns[p]).map(|(a, b)| a * b).sum();
            let (head, tail) = columns.split_at_mut(j);
            for (x, q) in tail[0].iter_mut().zip(&head[p]) {
                *x -= dot * q;
            }
        }
        let norm = columns[j].iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
        columns[j].iter_mut().for_each(|x| *x /= norm);
    }
    let mut out = vec![0.0; rows * cols];
    for (c, col) in columns.iter().enumerate() {
        for (r, v) in col.iter().enumerate() {
            // Tall case: entry (r, c) of the rows×cols matrix. Wide case: the
            // transpose, entry (c, r).
            if transpose {
                out[c * cols + r] = *v;
            } else {
                out[r * cols + c] = *v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn orthogonal_matrices_have_orthonormal_rows_or_columns() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (rows, cols) in [(5, 1), (2, 5), (64, 16), (4, 4)] {
            let m = orthogonal(rows, cols, &mut rng);
            let (k, dot) = if rows >= cols {
                (
                    cols,
                    Box::new(|a: usize, b: usize| (0..rows).map(|r| m[r * cols + a] * m[r * cols + b]).sum::<f64>())
                        as Box<dyn Fn(usize, usize) -> f64>,
                )
            } else {
                (
                    rows,
                    Box::new(|a: usize, b: usize| (0..cols).map(|c| m[a * cols + c] * m[b * cols + c]).sum::<f64>())
                        as Box<dyn Fn(usize, usize) -> f64>,
                )
            };
            for a in 0..k {
                for b in 0..k {
                    let expected = if a == b { 1.0 } else { 0.0 };
                    assert!((dot(a, b) - expected).abs() < 1e-9, "{rows}x{cols}: <{a},{b}> = {}", dot(a, b));
                }
            }
        }
    }
}
