//! The contract between grasp's processes.
//!
//! Everything two processes must agree on lives here, once:
//! - [`config`]: the configuration schema both the actor and the learner read,
//!   with one loader that validates every key;
//! - [`policy`]: the policy's flat weight layout, observation normaliser and
//!   safetensors files, with a libtorch-free forward pass for the actors;
//! - [`transport`]: the zero-copy actor–learner protocol over iceoryx2 shared
//!   memory (message layouts, services, the actor's and the learner's ports);
//! - [`logging`]: the one tracing set-up every binary uses;
//! - [`process`]: process-wide settings every binary applies first (owner-only files, `--exit-with-parent`);
//! - [`seeds`]: which episode starts from which seed, with training,
//!   stopping evaluations and final evaluations kept apart by construction;
//! - [`evaluation`]: an evaluation's result as sums, from the actors to `summary.json`;
//! - [`sweep`]: the friction sweep's JSON lines, from `actor sweep` to `learner plot-sweep`.
//!
//! The crate links neither physics nor libtorch.
#![warn(missing_docs)]

pub mod config;
pub mod evaluation;
pub mod hash;
pub mod logging;
pub mod policy;
pub mod process;
pub mod run_dir;
pub mod seeds;
pub mod sweep;
pub mod transport;
