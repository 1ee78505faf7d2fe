//! What can go wrong when a config file is loaded.

use std::path::PathBuf;

/// Loading a config file failed. Every variant names the file and, where
/// there is one, the dotted key (`physics.substeps_per_control_step`).
#[derive(Debug, thiserror::Error)]
pub enum ConfigLoadError {
    /// The file could not be read (missing, unreadable).
    #[error("{path}: cannot read the config file: {source}")]
    Read {
        /// The file that was asked for.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML, or a key is unknown, missing or of the wrong type.
    #[error("{path}: {key}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The dotted key the problem is at (`.` for the top level).
        key: String,
        /// What is wrong there.
        message: String,
    },
    /// A value parsed but is out of its allowed range.
    #[error("{path}: {}", .error)]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key, the value and what is wrong with it.
        error: InvalidValue,
    },
}

/// A value outside its allowed range or inconsistent with another value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value}: {message}")]
pub struct InvalidValue {
    /// The dotted key (`reward.horizontal_tolerance_deg`).
    pub key: String,
    /// The value as written.
    pub value: String,
    /// What the value must be.
    pub message: String,
}

impl InvalidValue {
    /// Builds an error for `key` holding `value`.
    pub fn new(key: impl Into<String>, value: impl std::fmt::Debug, message: impl Into<String>) -> Self {
        Self { key: key.into(), value: format!("{value:?}"), message: message.into() }
    }
}
