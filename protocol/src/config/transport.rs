//! `[transport]`: the messages between actors and learner.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::Validate;

/// Transport settings (filled in by the protocol issue).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportConfig {}

impl Validate for TransportConfig {
    fn validate(&self, _p: &str) -> Result<(), InvalidValue> {
        Ok(())
    }
}
