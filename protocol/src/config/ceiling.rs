//! `[ceiling]`: the search that measures which drawn scenes any controller
//! can pick (`actor ceiling`, `deploy/ceiling.sh`).
//!
//! For each draw of the final evaluation, the search tries the scripted
//! controller of `[scripted]`, then any policies it is given, then up to
//! `tries_per_draw` open-loop schedules of the scripted kind, each drawn
//! uniformly from the ranges below (a turn of some angle at some speed,
//! starting after some delay, while the tool travels some way along the path
//! at some speed), until one picks the cuboid. The draw counts as pickable
//! if anything picked it. Each try's schedule comes from the draw's episode
//! seed and the try's index alone, so the search repeats exactly.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::randomisation::PathDirections;
use super::validate::{int_in_range, join, Validate};

/// The search's budget and the ranges its schedules are drawn from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CeilingConfig {
    /// Schedules tried per draw at most, after the scripted controller and
    /// the given policies failed.
    pub tries_per_draw: u32,
    /// The turn's angular speed, unsigned (rad/s).
    pub angular_speed_rad_s: [f64; 2],
    /// The turn's angle, unsigned (rad).
    pub turn_angle_rad: [f64; 2],
    /// Which way the collar turns: `positive` (the scripted controller's
    /// way), `negative` or `either` (half of the tries each).
    pub turn_directions: PathDirections,
    /// How long the collar waits before it turns (s).
    pub turn_delay_s: [f64; 2],
    /// The tool's speed along the path, unsigned (m/s).
    pub tool_speed_y_m_s: [f64; 2],
    /// The tool's travel along the path, signed (m; + toward the path's end).
    pub travel_y_m: [f64; 2],
}

/// A checked `[lo, hi]` range inside `[min, max]`.
fn range(p: &str, key: &str, r: [f64; 2], min: f64, max: f64) -> Result<(), InvalidValue> {
    let [lo, hi] = r;
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return Err(InvalidValue::new(join(p, key), r, "must be a range [lo, hi] of finite numbers with lo <= hi"));
    }
    if lo < min || hi > max {
        return Err(InvalidValue::new(join(p, key), r, format!("must lie within [{min}, {max}]")));
    }
    Ok(())
}

impl Validate for CeilingConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        int_in_range(p, "tries_per_draw", u64::from(self.tries_per_draw), 1, 100_000)?;
        range(p, "angular_speed_rad_s", self.angular_speed_rad_s, 1e-3, 100.0)?;
        range(p, "turn_angle_rad", self.turn_angle_rad, 0.0, std::f64::consts::TAU)?;
        range(p, "turn_delay_s", self.turn_delay_s, 0.0, 60.0)?;
        range(p, "tool_speed_y_m_s", self.tool_speed_y_m_s, 1e-3, 10.0)?;
        range(p, "travel_y_m", self.travel_y_m, -2.0, 2.0)?;
        Ok(())
    }
}

impl super::Config {
    /// Checks `[ceiling]` against `[control]`: a schedule faster than the
    /// action limits would be clipped, so its range would lie; run by
    /// [`Config::validate`](super::Validate).
    pub(super) fn check_ceiling(&self) -> Result<(), InvalidValue> {
        let Some(c) = &self.ceiling else { return Ok(()) };
        let limits = [
            (
                "angular_speed_rad_s",
                c.angular_speed_rad_s[1],
                self.control.max_angular_speed_rad_s,
                "control.max_angular_speed_rad_s",
            ),
            (
                "tool_speed_y_m_s",
                c.tool_speed_y_m_s[1],
                self.control.max_tool_speed_y_m_s,
                "control.max_tool_speed_y_m_s",
            ),
        ];
        for (key, hi, limit, limit_key) in limits {
            if hi > limit {
                return Err(InvalidValue::new(
                    join("ceiling", key),
                    hi,
                    format!(
                        "is above {limit_key} = {limit}: the actions would be clipped; lower it to at most {limit}"
                    ),
                ));
            }
        }
        Ok(())
    }
}
