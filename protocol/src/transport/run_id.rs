//! A run's name, checked once: every process of a run is given the same
//! one, and it names the run's files (see [`super::namespace`]).

use core::fmt;

/// The longest run id (bytes).
pub const MAX_RUN_ID_LEN: usize = 48;

/// A run's name: 1 to [`MAX_RUN_ID_LEN`] letters, digits, `_` or `-`. Every
/// process of a run is given the same one (the launcher's `--run-id`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    /// Checks `id`.
    pub fn new(id: &str) -> Result<Self, RunIdError> {
        let ok = !id.is_empty()
            && id.len() <= MAX_RUN_ID_LEN
            && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if ok {
            Ok(Self(id.to_owned()))
        } else {
            Err(RunIdError { id: id.to_owned() })
        }
    }

    /// The id as given.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// A run id that cannot name files.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "run id {id:?} is invalid: use 1 to {max} letters, digits, '_' or '-'",
    max = MAX_RUN_ID_LEN
)]
pub struct RunIdError {
    /// The rejected id.
    pub id: String,
}
