//! A run's name, checked once: every process of a run is given the same
//! one, and it names the run's files (see [`super::namespace`]).

use core::fmt;

/// The longest run id (bytes).
pub const MAX_RUN_ID_LEN: usize = 48;

/// A run's name: 1 to [`MAX_RUN_ID_LEN`] letters, digits or `-`. Every
/// process of a run is given the same one (the launcher's `--run-id`). No
/// `_`: it ends the run id in the run's file names
/// (`<iceoryx2_prefix><run>_...`), so with it run `r1`'s files could not
/// be told from run `r1_x`'s.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    /// Checks `id`.
    pub fn new(id: &str) -> Result<Self, RunIdError> {
        let ok =
            !id.is_empty() && id.len() <= MAX_RUN_ID_LEN && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-');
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
    "run id {id:?} is invalid: use 1 to {max} letters, digits or '-' ('_' ends a run id in its files' names)",
    max = MAX_RUN_ID_LEN
)]
pub struct RunIdError {
    /// The rejected id.
    pub id: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: with `_` allowed, run `r1`'s files (`grasp_r1_*`) took in
    /// run `r1_x`'s (`grasp_r1_x_*`), and removing one run's files removed the other's.
    #[test]
    fn an_underscore_is_refused_so_no_run_id_is_the_start_of_another_runs_file_names() {
        assert!(RunId::new("r1-x").is_ok() && RunId::new("local-183329-23468").is_ok());
        let err = RunId::new("r1_x").unwrap_err().to_string();
        assert!(err.contains("\"r1_x\"") && err.contains("'_' ends a run id"), "{err}");
        for bad in ["", "a b", "a/b", "é"] {
            assert!(RunId::new(bad).is_err(), "{bad:?}");
        }
        assert!(RunId::new(&"a".repeat(MAX_RUN_ID_LEN)).is_ok());
        assert!(RunId::new(&"a".repeat(MAX_RUN_ID_LEN + 1)).is_err());
    }
}
