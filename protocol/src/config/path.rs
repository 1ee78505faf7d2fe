//! `[path]`: the planned picking path the tool point follows.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{finite, in_range, Validate};

/// The parabola z = a·y² + b·y + c (m) in the vertical plane x = `plane_x_m`,
/// in world coordinates. The report's path is a = 1, b = −0.4, c = 1.04.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathConfig {
    /// Coefficient a (1/m).
    pub a_per_m: f64,
    /// Coefficient b (dimensionless).
    pub b: f64,
    /// Coefficient c (m).
    pub c_m: f64,
    /// The x coordinate of the path's vertical plane (m).
    pub plane_x_m: f64,
    /// Lowest y the tool point may be commanded to (m).
    pub y_min_m: f64,
    /// Highest y the tool point may be commanded to (m).
    pub y_max_m: f64,
}

impl PathConfig {
    /// Height of the path at `y_m` (m).
    pub fn z_at(&self, y_m: f64) -> f64 {
        (self.a_per_m * y_m + self.b) * y_m + self.c_m
    }

    /// Slope dz/dy of the path at `y_m`.
    pub fn slope_at(&self, y_m: f64) -> f64 {
        2.0 * self.a_per_m * y_m + self.b
    }

    /// The y of the parabola's vertex (its minimum for a > 0) (m).
    pub fn vertex_y_m(&self) -> f64 {
        -self.b / (2.0 * self.a_per_m)
    }
}

impl Validate for PathConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        finite(p, "b", &[self.b])?;
        in_range(p, "a_per_m", self.a_per_m, 1e-3, 100.0)?;
        finite(p, "c_m", &[self.c_m])?;
        finite(p, "plane_x_m", &[self.plane_x_m])?;
        finite(p, "y_min_m", &[self.y_min_m])?;
        if !(self.y_max_m.is_finite() && self.y_max_m > self.y_min_m) {
            return Err(InvalidValue::new(
                format!("{p}.y_max_m"),
                self.y_max_m,
                "must be finite and greater than path.y_min_m",
            ));
        }
        let v = self.vertex_y_m();
        if !(self.y_min_m..=self.y_max_m).contains(&v) {
            return Err(InvalidValue::new(
                format!("{p}.y_min_m"),
                (self.y_min_m, self.y_max_m),
                format!("the range [y_min_m, y_max_m] must contain the path's start (its vertex, y = {v} m)"),
            ));
        }
        Ok(())
    }
}
