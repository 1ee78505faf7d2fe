//! `[episode]`: the time limit and the start perturbations of each reset.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::in_range;
use super::validate::Validate;

/// How an episode starts and how long it may last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeConfig {
    /// An episode that reaches this time is truncated, not terminal (s).
    pub time_limit_s: f64,
    /// The cuboid's start position is moved in x and y by a uniform draw in ±this (m).
    pub cuboid_position_noise_m: f64,
    /// The cuboid's start yaw about z is a uniform draw in ±this (deg).
    pub cuboid_yaw_noise_deg: f64,
}

impl Validate for EpisodeConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        in_range(p, "time_limit_s", self.time_limit_s, 0.05, 3600.0)?;
        in_range(p, "cuboid_position_noise_m", self.cuboid_position_noise_m, 0.0, 0.02)?;
        in_range(p, "cuboid_yaw_noise_deg", self.cuboid_yaw_noise_deg, 0.0, 20.0)?;
        Ok(())
    }
}
