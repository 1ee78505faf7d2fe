//! Running mean and variance, and the observation normaliser built on them.
//!
//! The learner owns the one set of statistics, updates it from the samples
//! it trains on, and ships it with every set of weights; actors only read it.

use serde::{Deserialize, Serialize};

/// Count, mean and (population) variance of a stream of vectors, per entry.
///
/// Partial statistics merge exactly (Chan, Golub and LeVeque's parallel
/// formula), so statistics of batches merged one after another equal the
/// statistics of the concatenated data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningStatistics {
    /// How many vectors were seen (f64, as a weight: merges never overflow).
    pub count: f64,
    /// Mean of each entry.
    pub mean: Vec<f64>,
    /// Population variance of each entry (`1` while `count` is `0`, so that
    /// normalising before any data changes nothing but the clip).
    pub var: Vec<f64>,
}

/// Two statistics of different vector lengths cannot be merged.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("cannot merge statistics of {left}-entry vectors with statistics of {right}-entry vectors")]
pub struct StatisticsMergeError {
    /// Entries of the statistics merged into.
    pub left: usize,
    /// Entries of the statistics merged in.
    pub right: usize,
}

impl RunningStatistics {
    /// No data yet: count 0, mean 0, variance 1.
    pub fn new(dim: usize) -> Self {
        Self { count: 0.0, mean: vec![0.0; dim], var: vec![1.0; dim] }
    }

    /// Number of entries of each vector.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Statistics of `rows`, a row-major `[n, dim]` array (n may be 0).
    pub fn of_rows(rows: &[f32], dim: usize) -> Self {
        let mut s = Self::new(dim);
        if dim == 0 || rows.is_empty() {
            return s;
        }
        let n = rows.len() / dim;
        let mut mean = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for (m, &x) in mean.iter_mut().zip(row) {
                *m += f64::from(x);
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut var = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for ((v, &m), &x) in var.iter_mut().zip(&mean).zip(row) {
                let d = f64::from(x) - m;
                *v += d * d;
            }
        }
        var.iter_mut().for_each(|v| *v /= n as f64);
        s.count = n as f64;
        s.mean = mean;
        s.var = var;
        s
    }

    /// Merges `other` into `self`: afterwards `self` describes both data sets together.
    pub fn merge(&mut self, other: &Self) -> Result<(), StatisticsMergeError> {
        if self.dim() != other.dim() {
            return Err(StatisticsMergeError { left: self.dim(), right: other.dim() });
        }
        if other.count == 0.0 {
            return Ok(());
        }
        if self.count == 0.0 {
            *self = other.clone();
            return Ok(());
        }
        let (na, nb) = (self.count, other.count);
        let n = na + nb;
        for i in 0..self.dim() {
            let delta = other.mean[i] - self.mean[i];
            let m2 = self.var[i] * na + other.var[i] * nb + delta * delta * na * nb / n;
            self.mean[i] += delta * nb / n;
            self.var[i] = m2 / n;
        }
        self.count = n;
        Ok(())
    }

    /// Adds the rows of a row-major `[n, dim]` array.
    pub fn update_from_rows(&mut self, rows: &[f32]) {
        let batch = Self::of_rows(rows, self.dim());
        // Same dim by construction.
        let _ = self.merge(&batch);
    }

    /// Adds one scalar observation (for one-entry statistics such as the
    /// reward scaler's discounted return).
    pub fn update_scalar(&mut self, x: f64) {
        let one = Self { count: 1.0, mean: vec![x], var: vec![0.0] };
        let _ = self.merge(&one);
    }
}

/// A statistic as policies act on it: rounded to f32, the precision the
/// weights message ships it in ([`crate::transport::NormaliserStats`]).
///
/// The learner keeps its running statistics in f64 and writes them to policy
/// files in f64, but every normalisation of an observation (the actors',
/// the learner's for the loss, a policy file's in `actor eval`, the ONNX
/// export's) goes through this rounding, so all of them see the same inputs.
pub fn at_shipped_precision(statistic: f64) -> f64 {
    f64::from(statistic as f32)
}

/// `(x − mean) / sqrt(var + epsilon)`, clipped to `±clip`, entry by entry,
/// with mean and variance at [`at_shipped_precision`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservationNormaliser {
    /// The learner's running statistics of raw observations.
    pub statistics: RunningStatistics,
    /// Normalised entries are clipped to `[-clip, clip]`.
    pub clip: f64,
    /// Added to the variance before the square root.
    pub epsilon: f64,
}

impl ObservationNormaliser {
    /// Normalises one raw observation into `out` (same length as `raw`).
    pub fn normalise_into(&self, raw: &[f32], out: &mut [f32]) {
        for (i, (o, &x)) in out.iter_mut().zip(raw).enumerate() {
            let mean = at_shipped_precision(self.statistics.mean[i]);
            let var = at_shipped_precision(self.statistics.var[i]);
            let z = (f64::from(x) - mean) / (var + self.epsilon).sqrt();
            *o = z.clamp(-self.clip, self.clip) as f32;
        }
    }

    /// Normalises a row-major `[n, dim]` array in place.
    pub fn normalise_rows_in_place(&self, rows: &mut [f32]) {
        let dim = self.statistics.dim();
        if dim == 0 {
            return;
        }
        let mut tmp = vec![0.0f32; dim];
        for row in rows.chunks_exact_mut(dim) {
            self.normalise_into(row, &mut tmp);
            row.copy_from_slice(&tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn merging_partial_statistics_equals_statistics_of_the_concatenation() {
        // Three uneven chunks of a 2-entry stream, one of them empty.
        let data: Vec<f32> =
            (0..37).flat_map(|i| [(i as f32 * 0.37).sin() * 3.0 + 1.0, (i * i) as f32 * 0.01]).collect();
        let whole = RunningStatistics::of_rows(&data, 2);
        let mut merged = RunningStatistics::new(2);
        for chunk in [&data[0..10], &data[10..10], &data[10..50], &data[50..]] {
            merged.merge(&RunningStatistics::of_rows(chunk, 2)).unwrap();
        }
        assert_eq!(merged.count, whole.count);
        for i in 0..2 {
            assert!(close(merged.mean[i], whole.mean[i]), "{merged:?} vs {whole:?}");
            assert!(close(merged.var[i], whole.var[i]), "{merged:?} vs {whole:?}");
        }
        // Scalar updates agree too.
        let mut s = RunningStatistics::new(1);
        let xs = [1.0, 2.0, 4.0, 8.0];
        xs.iter().for_each(|&x| s.update_scalar(x));
        assert!(close(s.mean[0], 3.75));
        assert!(close(s.var[0], (7.5625 + 3.0625 + 0.0625 + 18.0625) / 4.0));
    }

    #[test]
    fn merging_different_dims_is_refused() {
        let mut a = RunningStatistics::new(2);
        assert_eq!(a.merge(&RunningStatistics::new(3)), Err(StatisticsMergeError { left: 2, right: 3 }));
    }

    /// Regression: a policy file keeps f64 statistics, the weights message
    /// f32 ones, and `actor eval` on a file judged 3 of 500 episodes
    /// otherwise than the training actors had on the same seeds.
    #[test]
    fn a_normaliser_normalises_as_its_shipped_f32_form_does() {
        let full = ObservationNormaliser {
            statistics: RunningStatistics { count: 7.0, mean: vec![0.1, -1.0 / 3.0], var: vec![1.0 / 3.0, 0.07] },
            clip: 10.0,
            epsilon: 1e-8,
        };
        let shipped = crate::transport::NormaliserStats::from_normaliser(Some(&full)).to_normaliser(2).unwrap();
        assert_ne!(shipped.statistics, full.statistics, "the statistics must not be f32-exact for this test");
        let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
        let mut unrounded_differs = false;
        for k in 0..1000 {
            let raw = [k as f32 * 0.0137 - 5.0, (k as f32 * 0.31).sin() * 2.0];
            full.normalise_into(&raw, &mut a);
            shipped.normalise_into(&raw, &mut b);
            assert_eq!(a, b, "raw {raw:?}");
            let z = (f64::from(raw[0]) - 0.1) / (1.0f64 / 3.0 + 1e-8).sqrt();
            unrounded_differs |= z as f32 != a[0];
        }
        assert!(unrounded_differs, "f64 statistics would have changed some input: the test can fail");
    }

    #[test]
    fn normaliser_centres_scales_and_clips() {
        let n = ObservationNormaliser {
            statistics: RunningStatistics { count: 10.0, mean: vec![1.0, -2.0], var: vec![4.0, 0.0] },
            clip: 5.0,
            epsilon: 1e-8,
        };
        let mut out = [0.0; 2];
        n.normalise_into(&[3.0, -1.0], &mut out);
        assert!((out[0] - 1.0).abs() < 1e-6);
        assert_eq!(out[1], 5.0, "1 / sqrt(1e-8) is clipped to 5");
    }
}
