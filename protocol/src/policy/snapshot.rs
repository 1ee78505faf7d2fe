//! A policy as the actors use it: layout, flat weights, observation
//! normaliser and version, with the forward pass and the file round trip.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::file::{self, DecodedFile, FileDecodeError, FileEncodeError, NamedTensor};
use super::forward::{ActionDistribution, MlpScratch};
use super::layout::{PolicyLayout, StdParameterisation};
use super::statistics::{ObservationNormaliser, RunningStatistics};

/// Metadata key: the [`PolicyLayout`] as JSON.
pub const LAYOUT_KEY: &str = "grasp.policy_layout";
/// Metadata key: the layout's fingerprint (16 lowercase hex digits).
pub const FINGERPRINT_KEY: &str = "grasp.policy_layout_fingerprint";
/// Metadata key: the policy version (decimal).
pub const VERSION_KEY: &str = "grasp.policy_version";
/// Metadata key: `{"clip": .., "epsilon": ..}` as JSON, or `none`.
pub const NORMALISER_KEY: &str = "grasp.observation_normaliser";
/// Tensor names of the normaliser's statistics (`F64`: `[1]`, `[obs_dim]`, `[obs_dim]`).
pub const NORMALISER_TENSORS: [&str; 3] =
    ["observation_normaliser.count", "observation_normaliser.mean", "observation_normaliser.var"];

/// A policy the actor can run: weights in `layout`'s flat order, the
/// observation normaliser they were trained with, and their version.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicySnapshot {
    layout: PolicyLayout,
    weights: Vec<f32>,
    normaliser: Option<ObservationNormaliser>,
    policy_version: u64,
}

/// Building a snapshot from parts failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyBuildError {
    /// The weight vector's length does not match the layout.
    #[error("the layout needs {expected} weights but {found} were given")]
    WeightCount {
        /// `layout.param_count()`.
        expected: usize,
        /// Weights given.
        found: usize,
    },
    /// A weight is NaN or infinite.
    #[error("weight {index} is {value}; a policy's weights must be finite")]
    NonFiniteWeight {
        /// Its index in the flat vector.
        index: usize,
        /// Its value.
        value: f32,
    },
    /// The normaliser's statistics have another length than the observation.
    #[error("the observation normaliser has {found} entries but the layout's observation has {expected}")]
    NormaliserDim {
        /// The layout's observation size.
        expected: usize,
        /// The normaliser's size.
        found: usize,
    },
    /// The normaliser holds a negative/non-finite value or count.
    #[error("the observation normaliser is invalid: {0}")]
    InvalidNormaliser(String),
    /// The layout itself cannot be evaluated.
    #[error("invalid layout: {0}")]
    InvalidLayout(String),
}

/// Running the policy on an observation failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ForwardError {
    /// The observation has the wrong length.
    #[error("the policy reads {expected}-entry observations but got {found} entries")]
    ObservationDim {
        /// The layout's observation size.
        expected: usize,
        /// Entries given.
        found: usize,
    },
}

/// Reading a policy file failed; nothing was loaded.
#[derive(Debug, thiserror::Error)]
pub enum PolicyLoadError {
    /// The file could not be read.
    #[error("{path}: cannot read the policy file: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a complete, uncorrupted grasp file.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        #[source]
        source: FileDecodeError,
    },
    /// A grasp file whose policy part is missing or inconsistent.
    #[error("{path}: {message}")]
    Content {
        /// The file.
        path: PathBuf,
        /// What is missing or wrong.
        message: String,
    },
    /// A valid policy, but of another layout than the caller expects.
    #[error(
        "{path}: the policy's layout {found} (fingerprint {found_fingerprint:016x}) is not the expected {expected} \
         (fingerprint {expected_fingerprint:016x}); it was trained for another config"
    )]
    LayoutMismatch {
        /// The file.
        path: PathBuf,
        /// The file's layout, as JSON.
        found: String,
        /// Its fingerprint.
        found_fingerprint: u64,
        /// The expected layout, as JSON.
        expected: String,
        /// Its fingerprint.
        expected_fingerprint: u64,
    },
}

/// Writing a policy file failed.
#[derive(Debug, thiserror::Error)]
pub enum PolicySaveError {
    /// The tensors could not be encoded.
    #[error("{path}: cannot encode the policy: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: FileEncodeError,
    },
    /// The file could not be written.
    #[error("{path}: cannot write the policy file: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
}

/// Scratch buffers for [`PolicySnapshot::action_mean_std_into`], so a hot
/// loop does not allocate.
#[derive(Debug, Clone, Default)]
pub struct PolicyScratch {
    normalised: Vec<f32>,
    mlp: MlpScratch,
    out: Vec<f32>,
}

impl PolicySnapshot {
    /// Checks and assembles a snapshot (for weights that arrive over IPC).
    pub fn from_parts(
        layout: PolicyLayout,
        weights: Vec<f32>,
        normaliser: Option<ObservationNormaliser>,
        policy_version: u64,
    ) -> Result<Self, PolicyBuildError> {
        if layout.observation_dim == 0 || layout.action_dim == 0 || layout.hidden_sizes.contains(&0) {
            return Err(PolicyBuildError::InvalidLayout(format!("zero-sized layer in {layout:?}")));
        }
        if let StdParameterisation::NetworkHead { log_std_min, log_std_max } = layout.std {
            if !(log_std_min.is_finite() && log_std_max.is_finite() && log_std_min < log_std_max) {
                return Err(PolicyBuildError::InvalidLayout(format!(
                    "log-std range [{log_std_min}, {log_std_max}] must be finite and increasing"
                )));
            }
        }
        if weights.len() != layout.param_count() {
            return Err(PolicyBuildError::WeightCount { expected: layout.param_count(), found: weights.len() });
        }
        if let Some((index, &value)) = weights.iter().enumerate().find(|(_, w)| !w.is_finite()) {
            return Err(PolicyBuildError::NonFiniteWeight { index, value });
        }
        if let Some(n) = &normaliser {
            let s = &n.statistics;
            if s.mean.len() != layout.observation_dim || s.var.len() != layout.observation_dim {
                return Err(PolicyBuildError::NormaliserDim {
                    expected: layout.observation_dim,
                    found: s.mean.len().max(s.var.len()),
                });
            }
            let ok = s.count.is_finite()
                && s.count >= 0.0
                && s.mean.iter().all(|m| m.is_finite())
                && s.var.iter().all(|v| v.is_finite() && *v >= 0.0)
                && n.clip.is_finite()
                && n.clip > 0.0
                && n.epsilon.is_finite()
                && n.epsilon > 0.0;
            if !ok {
                return Err(PolicyBuildError::InvalidNormaliser(format!("{n:?}")));
            }
        }
        Ok(Self { layout, weights, normaliser, policy_version })
    }

    /// The layout the weights are in.
    pub fn layout(&self) -> &PolicyLayout {
        &self.layout
    }

    /// The flat weight vector (layout order).
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// The observation normaliser, if the policy reads normalised observations.
    pub fn normaliser(&self) -> Option<&ObservationNormaliser> {
        self.normaliser.as_ref()
    }

    /// The learner's version counter of these weights (one per update).
    pub fn policy_version(&self) -> u64 {
        self.policy_version
    }

    /// The Gaussian over actions for one raw (unnormalised) observation.
    pub fn action_distribution(&self, raw_observation: &[f32]) -> Result<ActionDistribution, ForwardError> {
        let a = self.layout.action_dim;
        let mut out = ActionDistribution { mean: vec![0.0; a], std: vec![0.0; a] };
        let mut scratch = PolicyScratch::default();
        self.action_mean_std_into(raw_observation, &mut scratch, &mut out.mean, &mut out.std)?;
        Ok(out)
    }

    /// As [`action_distribution`](Self::action_distribution), writing the mean
    /// and std into `mean` and `std` (each `action_dim` long) without allocating
    /// once `scratch` has grown.
    pub fn action_mean_std_into(
        &self,
        raw_observation: &[f32],
        scratch: &mut PolicyScratch,
        mean: &mut [f32],
        std: &mut [f32],
    ) -> Result<(), ForwardError> {
        let dim = self.layout.observation_dim;
        if raw_observation.len() != dim {
            return Err(ForwardError::ObservationDim { expected: dim, found: raw_observation.len() });
        }
        scratch.normalised.resize(dim, 0.0);
        match &self.normaliser {
            Some(n) => n.normalise_into(raw_observation, &mut scratch.normalised),
            None => scratch.normalised.copy_from_slice(raw_observation),
        }
        let mlp = self.layout.mlp();
        scratch.out.resize(mlp.output_dim, 0.0);
        mlp.forward_into(&self.weights, &scratch.normalised, &mut scratch.mlp, &mut scratch.out);
        let a = self.layout.action_dim;
        mean.copy_from_slice(&scratch.out[..a]);
        match self.layout.std {
            StdParameterisation::StateIndependent => {
                let offset = self.layout.log_std_offset().unwrap_or(0);
                for (s, l) in std.iter_mut().zip(&self.weights[offset..offset + a]) {
                    *s = l.exp();
                }
            }
            StdParameterisation::NetworkHead { log_std_min, log_std_max } => {
                for (s, l) in std.iter_mut().zip(&scratch.out[a..2 * a]) {
                    *s = l.clamp(log_std_min as f32, log_std_max as f32).exp();
                }
            }
        }
        Ok(())
    }

    /// The tensors and metadata of this policy as stored in files: the
    /// layout's tensors (`policy.*`), the normaliser (`observation_normaliser.*`)
    /// and the metadata keys above. The learner adds its own tensors to these.
    pub fn file_parts(&self) -> (Vec<NamedTensor>, BTreeMap<String, String>) {
        let mut tensors: Vec<NamedTensor> = self
            .layout
            .tensors()
            .into_iter()
            .map(|t| NamedTensor::f32(t.name, t.shape, self.weights[t.offset..t.offset + t.len].to_vec()))
            .collect();
        let mut meta = BTreeMap::new();
        meta.insert(LAYOUT_KEY.into(), serde_json::to_string(&self.layout).expect("a layout serialises"));
        meta.insert(FINGERPRINT_KEY.into(), format!("{:016x}", self.layout.fingerprint()));
        meta.insert(VERSION_KEY.into(), self.policy_version.to_string());
        match &self.normaliser {
            Some(n) => {
                let s = &n.statistics;
                tensors.push(NamedTensor::f64(NORMALISER_TENSORS[0], vec![1], vec![s.count]));
                tensors.push(NamedTensor::f64(NORMALISER_TENSORS[1], vec![s.dim()], s.mean.clone()));
                tensors.push(NamedTensor::f64(NORMALISER_TENSORS[2], vec![s.dim()], s.var.clone()));
                meta.insert(
                    NORMALISER_KEY.into(),
                    serde_json::json!({ "clip": n.clip, "epsilon": n.epsilon }).to_string(),
                );
            }
            None => {
                meta.insert(NORMALISER_KEY.into(), "none".into());
            }
        }
        (tensors, meta)
    }

    /// Writes this policy alone as a grasp safetensors file, atomically.
    pub fn save(&self, path: &Path) -> Result<(), PolicySaveError> {
        let (tensors, meta) = self.file_parts();
        let bytes =
            file::encode(&tensors, meta).map_err(|source| PolicySaveError::Encode { path: path.to_owned(), source })?;
        file::write_atomically(path, &bytes).map_err(|source| PolicySaveError::Write { path: path.to_owned(), source })
    }

    /// Reads a policy file or a learner checkpoint (`*.safetensors`) without
    /// libtorch. Refuses, with a message naming the file, anything truncated,
    /// corrupted, foreign or inconsistent.
    pub fn load(path: &Path) -> Result<Self, PolicyLoadError> {
        let bytes = std::fs::read(path).map_err(|source| PolicyLoadError::Read { path: path.to_owned(), source })?;
        let decoded = file::decode(&bytes).map_err(|source| PolicyLoadError::File { path: path.to_owned(), source })?;
        Self::from_decoded(&decoded).map_err(|message| PolicyLoadError::Content { path: path.to_owned(), message })
    }

    /// As [`load`](Self::load), and refuses a policy whose layout is not `expected`
    /// (the layout the caller's config describes).
    pub fn load_expecting(path: &Path, expected: &PolicyLayout) -> Result<Self, PolicyLoadError> {
        let snapshot = Self::load(path)?;
        if snapshot.layout.fingerprint() != expected.fingerprint() {
            return Err(PolicyLoadError::LayoutMismatch {
                path: path.to_owned(),
                found: serde_json::to_string(&snapshot.layout).unwrap_or_default(),
                found_fingerprint: snapshot.layout.fingerprint(),
                expected: serde_json::to_string(expected).unwrap_or_default(),
                expected_fingerprint: expected.fingerprint(),
            });
        }
        Ok(snapshot)
    }

    /// The policy part of a decoded file; `Err` says what is missing or wrong.
    pub fn from_decoded(decoded: &DecodedFile) -> Result<Self, String> {
        let meta = |key: &str| decoded.metadata.get(key).ok_or_else(|| format!("metadata key {key} is missing"));
        let layout: PolicyLayout = serde_json::from_str(meta(LAYOUT_KEY)?)
            .map_err(|e| format!("metadata {LAYOUT_KEY} is not a layout: {e}"))?;
        let fingerprint = format!("{:016x}", layout.fingerprint());
        if meta(FINGERPRINT_KEY)? != &fingerprint {
            return Err(format!(
                "the stored layout fingerprint {} differs from this build's fingerprint {fingerprint} of the same \
                 layout: the file was written under other layout rules",
                meta(FINGERPRINT_KEY)?
            ));
        }
        let policy_version: u64 =
            meta(VERSION_KEY)?.parse().map_err(|e| format!("metadata {VERSION_KEY} is not an integer: {e}"))?;
        let mut weights = vec![0.0f32; layout.param_count()];
        for spec in layout.tensors() {
            let t = decoded.tensors.get(&spec.name).ok_or_else(|| format!("tensor {} is missing", spec.name))?;
            let values = t.as_f32(&spec.shape).ok_or_else(|| {
                format!("tensor {} is {} but the layout needs F32{:?}", spec.name, t.describe(), spec.shape)
            })?;
            weights[spec.offset..spec.offset + spec.len].copy_from_slice(values);
        }
        let normaliser = match meta(NORMALISER_KEY)?.as_str() {
            "none" => None,
            text => {
                #[derive(serde::Deserialize)]
                #[serde(deny_unknown_fields)]
                struct Settings {
                    clip: f64,
                    epsilon: f64,
                }
                let s: Settings = serde_json::from_str(text)
                    .map_err(|e| format!("metadata {NORMALISER_KEY} is neither `none` nor clip/epsilon JSON: {e}"))?;
                let dim = layout.observation_dim;
                let get = |name: &str, shape: &[usize]| -> Result<Vec<f64>, String> {
                    let t = decoded.tensors.get(name).ok_or_else(|| format!("tensor {name} is missing"))?;
                    t.as_f64(shape)
                        .map(<[f64]>::to_vec)
                        .ok_or_else(|| format!("tensor {name} is {} but must be F64{shape:?}", t.describe()))
                };
                let statistics = RunningStatistics {
                    count: get(NORMALISER_TENSORS[0], &[1])?[0],
                    mean: get(NORMALISER_TENSORS[1], &[dim])?,
                    var: get(NORMALISER_TENSORS[2], &[dim])?,
                };
                Some(ObservationNormaliser { statistics, clip: s.clip, epsilon: s.epsilon })
            }
        };
        Self::from_parts(layout, weights, normaliser, policy_version).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::super::layout::Activation;
    use super::*;

    fn snapshot() -> PolicySnapshot {
        let layout = PolicyLayout {
            observation_dim: 1,
            hidden_sizes: vec![5],
            activation: Activation::Relu,
            action_dim: 2,
            std: StdParameterisation::StateIndependent,
        };
        let weights: Vec<f32> = (0..layout.param_count()).map(|i| (i as f32 * 0.7).sin()).collect();
        let normaliser = ObservationNormaliser {
            statistics: RunningStatistics { count: 3.0, mean: vec![0.5], var: vec![2.0] },
            clip: 10.0,
            epsilon: 1e-8,
        };
        PolicySnapshot::from_parts(layout, weights, Some(normaliser), 7).unwrap()
    }

    #[test]
    fn forward_pass_matches_a_hand_computation() {
        let s = snapshot();
        let w = s.weights().to_vec();
        let x = ((2.0f64 - 0.5) / (2.0f64 + 1e-8).sqrt()) as f32;
        let h: Vec<f32> = (0..5).map(|j| (w[j] * x + w[5 + j]).max(0.0)).collect();
        let mean: Vec<f32> =
            (0..2).map(|o| (0..5).map(|j| w[10 + o * 5 + j] * h[j]).sum::<f32>() + w[20 + o]).collect();
        let d = s.action_distribution(&[2.0]).unwrap();
        for o in 0..2 {
            assert!((d.mean[o] - mean[o]).abs() < 1e-6);
            assert!((d.std[o] - w[22 + o].exp()).abs() < 1e-6);
        }
        assert_eq!(s.action_distribution(&[1.0, 2.0]), Err(ForwardError::ObservationDim { expected: 1, found: 2 }));
    }

    #[test]
    fn file_round_trip_and_layout_check() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.safetensors");
        let s = snapshot();
        s.save(&path).unwrap();
        assert_eq!(PolicySnapshot::load(&path).unwrap(), s);
        let mut other = s.layout().clone();
        other.hidden_sizes = vec![6];
        assert!(matches!(PolicySnapshot::load_expecting(&path, &other), Err(PolicyLoadError::LayoutMismatch { .. })));
        // Truncated.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
        let err = PolicySnapshot::load(&path).unwrap_err();
        assert!(err.to_string().contains("truncated"), "{err}");
    }

    #[test]
    fn log_prob_matches_the_gaussian_density() {
        let d = ActionDistribution { mean: vec![0.5, -1.0], std: vec![2.0, 0.5] };
        let a = [1.5f32, -1.0];
        let expected = -0.5 * 0.25 - 2.0f64.ln() - 0.5f64.ln() - (2.0 * std::f64::consts::PI).ln();
        assert!((f64::from(d.log_prob(&a)) - expected).abs() < 1e-6);
        assert_eq!(d.sample_with_noise(&[1.0, -2.0]), vec![2.5, -2.0]);
    }
}
