//! `[ppo]`: the PPO learner's hyper-parameters and networks.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::Validate;

/// The learner's settings (filled in by the learner issue).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {}

impl Validate for PpoConfig {
    fn validate(&self, _p: &str) -> Result<(), InvalidValue> {
        Ok(())
    }
}
