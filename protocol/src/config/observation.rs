//! `[observation]`: what the policy sees.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{positive, Validate};

/// The largest observation any preset has; fixed-size message layouts use it.
pub const MAX_OBSERVATION_DIM: usize = 16;

/// The action's size: (v_y, ω).
pub const ACTION_DIM: usize = 2;

/// Which observation vector the environment produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationPreset {
    /// `[y]`: the tool point's y, as in the report.
    Report,
    /// Everything a robust policy needs; see [`FULL_OBSERVATION_FIELDS`].
    Full,
}

/// The names of the `full` preset's entries, in order.
pub const FULL_OBSERVATION_FIELDS: [&str; MAX_OBSERVATION_DIM] = [
    "tool_y",
    "ee_angle",
    "cuboid_offset_x",
    "cuboid_offset_y",
    "cuboid_offset_z",
    "cuboid_axis_x",
    "cuboid_axis_y",
    "cuboid_axis_z",
    "cuboid_rel_velocity_x",
    "cuboid_rel_velocity_y",
    "cuboid_rel_velocity_z",
    "cuboid_rel_angular_velocity_x",
    "cuboid_rel_angular_velocity_y",
    "cuboid_rel_angular_velocity_z",
    "touching_end_effector",
    "touching_desk",
];

impl ObservationPreset {
    /// Length of the observation vector.
    pub fn dim(self) -> usize {
        match self {
            Self::Report => 1,
            Self::Full => FULL_OBSERVATION_FIELDS.len(),
        }
    }

    /// The preset's name as written in config files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Report => "report",
            Self::Full => "full",
        }
    }
}

/// The observation preset and the scales that bring each entry to order one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// `report` = [y], `full` = see [`FULL_OBSERVATION_FIELDS`].
    pub preset: ObservationPreset,
    /// y is reported as (y − y_start) / this (m).
    pub y_scale_m: f64,
    /// Angles are divided by this (rad).
    pub angle_scale_rad: f64,
    /// Positions relative to the tool point are divided by this (m).
    pub offset_scale_m: f64,
    /// Relative velocities are divided by this (m/s).
    pub velocity_scale_m_s: f64,
    /// Relative angular velocities are divided by this (rad/s).
    pub angular_velocity_scale_rad_s: f64,
}

impl Validate for ObservationConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        positive(p, "y_scale_m", self.y_scale_m)?;
        positive(p, "angle_scale_rad", self.angle_scale_rad)?;
        positive(p, "offset_scale_m", self.offset_scale_m)?;
        positive(p, "velocity_scale_m_s", self.velocity_scale_m_s)?;
        positive(p, "angular_velocity_scale_rad_s", self.angular_velocity_scale_rad_s)?;
        Ok(())
    }
}
