//! grasp's learner: PPO (clipped surrogate, GAE) on CPU libtorch.
//!
//! Read top to bottom like CleanRL's single-file PPO, one concern a file:
//! - [`rollout`]: the samples ([`rollout::Fragment`]) and the
//!   [`rollout::RolloutSource`] trait data sources implement; [`toy`]: the
//!   in-process test/demo source (a 1-D point reaching a target);
//! - [`init`] and [`model`]: the networks, whose parameters are the flat
//!   vectors of `grasp_protocol::policy`'s layouts;
//! - [`normalise`]: observation statistics (shipped with the weights) and
//!   reward scaling;
//! - [`ppo`]: [`ppo::gae`], [`ppo::loss`], [`ppo::adam`], [`ppo::update`];
//! - [`ipc`]: the actors' source over iceoryx2; [`distributed`]: a whole
//!   distributed run with evaluations and `summary.json`; [`records`]: what
//!   a run records (`summary.json`, `evaluations.jsonl`), a leaf every other
//!   module may read;
//! - [`trainer`]: one iteration; [`run`]: a whole run with its artefacts
//!   ([`metrics`], [`checkpoint`], [`plots`], [`tensorboard`]) in a [`run_dir`]; [`verify`]: a run directory's
//!   consistency after crashes; [`bench`](mod@bench): speed.
#![warn(missing_docs)]

pub mod bench;
pub mod checkpoint;
pub mod distributed;
pub mod host_split;
pub mod init;
pub mod ipc;
pub mod metrics;
pub mod model;
pub mod normalise;
pub mod onnx;
pub mod plots;
pub mod ppo;
pub mod protobuf;
pub mod records;
pub mod rollout;
pub mod run;
pub mod run_dir;
pub mod soak;
pub mod stop_check;
pub mod tensorboard;
pub mod toy;
pub mod trainer;
pub mod verify;
