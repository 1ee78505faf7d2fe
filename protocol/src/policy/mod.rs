//! The policy as it travels from the learner to the actors.
//!
//! - [`PolicyLayout`]: how the policy network's weights sit in one flat `f32`
//!   vector (PyTorch's `nn.Linear` convention, layer by layer), with a
//!   [`PolicyLayout::fingerprint`] that changes whenever the layout does;
//! - [`RunningStatistics`] and [`ObservationNormaliser`]: the observation
//!   normalisation the learner owns and ships with every set of weights;
//! - [`PolicySnapshot`]: weights + normaliser + version, with a pure-Rust
//!   forward pass ([`PolicySnapshot::action_distribution`]) for the actors, and
//!   [`PolicySnapshot::load`] to read a learner-written policy or checkpoint
//!   file without libtorch;
//! - [`file`](mod@file): the safetensors file format both sides use.
//!
//! No libtorch here: the learner's tch model is tested against this forward
//! pass (agreement to 1e-5).

pub mod file;
mod forward;
mod layout;
mod snapshot;
mod statistics;

pub use forward::{gaussian_log_prob, ActionDistribution, MlpScratch};
pub use layout::{Activation, LayerSpec, MlpLayout, PolicyLayout, StdParameterisation, TensorSpec};
pub use snapshot::{
    ForwardError, PolicyBuildError, PolicyLoadError, PolicySaveError, PolicyScratch, PolicySnapshot, FINGERPRINT_KEY,
    LAYOUT_KEY, NORMALISER_KEY, NORMALISER_TENSORS, VERSION_KEY,
};
pub use statistics::{at_shipped_precision, ObservationNormaliser, RunningStatistics, StatisticsMergeError};
