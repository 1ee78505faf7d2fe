//! `[scripted]`: the hand-designed controller that shows the task can be solved.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{finite, in_range, Validate};

/// An open-loop schedule: turn the end effector about x by `turn_angle_rad`
/// at `angular_speed_rad_s`, while moving the tool point along the path by
/// `travel_y_m` at `tool_speed_y_m_s`; then hold still.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptedConfig {
    /// Signed angular speed of the turn (rad/s).
    pub angular_speed_rad_s: f64,
    /// Total turn (rad, same sign as the speed).
    pub turn_angle_rad: f64,
    /// Signed speed along y (m/s).
    pub tool_speed_y_m_s: f64,
    /// Total travel along y (m, same sign as the speed).
    pub travel_y_m: f64,
}

impl Validate for ScriptedConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        finite(p, "angular_speed_rad_s", &[self.angular_speed_rad_s])?;
        in_range(p, "turn_angle_rad", self.turn_angle_rad.abs(), 0.0, std::f64::consts::TAU)?;
        finite(p, "tool_speed_y_m_s", &[self.tool_speed_y_m_s])?;
        in_range(p, "travel_y_m", self.travel_y_m.abs(), 0.0, 2.0)?;
        for (key, speed, amount) in [
            ("turn_angle_rad", self.angular_speed_rad_s, self.turn_angle_rad),
            ("travel_y_m", self.tool_speed_y_m_s, self.travel_y_m),
        ] {
            if amount != 0.0 && speed * amount <= 0.0 {
                return Err(InvalidValue::new(
                    format!("{p}.{key}"),
                    amount,
                    "must have the sign of its speed, which must not be zero",
                ));
            }
        }
        Ok(())
    }
}
