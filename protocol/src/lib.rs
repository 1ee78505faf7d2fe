//! The contract between grasp's processes.
//!
//! Everything two processes must agree on lives here, once:
//! - [`config`]: the configuration schema both the actor and the learner read,
//!   with one loader that validates every key;
//! - [`logging`]: the one tracing set-up every binary uses;
//! - [`process`]: process-wide settings every binary applies first (owner-only files).
//!
//! The crate links neither physics nor libtorch.
#![warn(missing_docs)]

pub mod config;
pub mod logging;
pub mod policy;
pub mod process;
pub mod transport;
