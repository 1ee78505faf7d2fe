//! `[control]`: the action's limits and the resolved-rate controller that
//! turns an action into joint velocity commands.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{in_range, positive, Validate};

/// Action limits and controller gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// |v_y| limit of the action: the tool point's speed along world y (m/s).
    pub max_tool_speed_y_m_s: f64,
    /// |ω| limit of the action: the end effector's angular speed about the
    /// path plane's normal, world x (rad/s).
    pub max_angular_speed_rad_s: f64,
    /// Gain of the feedback that pulls the tool point back onto its reference
    /// point on the path (1/s).
    pub position_gain_per_s: f64,
    /// Gain of the feedback that holds the end effector's orientation at its
    /// reference (1/s).
    pub orientation_gain_per_s: f64,
    /// Largest damping λ of the damped least-squares inverse (m, rad mixed);
    /// reached when the smallest singular value of the Jacobian is zero.
    pub dls_max_damping: f64,
    /// The smallest singular value below which damping starts.
    pub dls_singular_threshold: f64,
    /// Lowest reference angle of the end effector about world x, relative to the start (rad).
    pub ee_angle_min_rad: f64,
    /// Highest reference angle of the end effector about world x, relative to the start (rad).
    pub ee_angle_max_rad: f64,
    /// Largest distance the tool point's reference may run ahead of the tool
    /// point itself (m): keeps the reference reachable when the arm is blocked.
    pub max_reference_lead_m: f64,
    /// Joint servo stiffness: how hard each joint's motor pulls toward its
    /// reference angle (1/s², rapier's acceleration-based motor model). The
    /// reference moves at the commanded joint speed. The torque stays within
    /// the robot description's effort limit whatever the gains.
    pub servo_stiffness_per_s2: f64,
    /// Joint servo damping: how hard each motor pulls toward the commanded
    /// joint speed (1/s).
    pub servo_damping_per_s: f64,
    /// Largest lag of a joint behind its servo reference (rad): the reference
    /// is held within this of the joint, so a blocked arm does not wind up.
    pub servo_max_lag_rad: f64,
    /// How fast the commanded joint speeds may change (rad/s², every joint),
    /// as the acceleration argument of UR's `speedj(qd, a, t)` bounds it: each
    /// physics step moves the speeds the servos follow toward the resolved-rate
    /// controller's by at most this × the step. 0: no bound (they change at
    /// once, as before the key existed).
    pub joint_acceleration_limit_rad_s2: f64,
    /// The time from an observation to the moment the action that answers it
    /// takes effect (s), rounded to whole physics steps: until then the
    /// previous action stays in effect (the first episode step's: standing
    /// still). Inside the control period or across it. 0: at once.
    pub action_delay_s: f64,
}

impl Validate for ControlConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        in_range(p, "max_tool_speed_y_m_s", self.max_tool_speed_y_m_s, 1e-3, 2.0)?;
        in_range(p, "max_angular_speed_rad_s", self.max_angular_speed_rad_s, 1e-3, 10.0)?;
        in_range(p, "position_gain_per_s", self.position_gain_per_s, 0.0, 1000.0)?;
        in_range(p, "orientation_gain_per_s", self.orientation_gain_per_s, 0.0, 1000.0)?;
        in_range(p, "dls_max_damping", self.dls_max_damping, 0.0, 1.0)?;
        positive(p, "dls_singular_threshold", self.dls_singular_threshold)?;
        in_range(p, "ee_angle_min_rad", self.ee_angle_min_rad, -std::f64::consts::TAU, 0.0)?;
        in_range(p, "ee_angle_max_rad", self.ee_angle_max_rad, 0.0, std::f64::consts::TAU)?;
        positive(p, "max_reference_lead_m", self.max_reference_lead_m)?;
        in_range(p, "servo_stiffness_per_s2", self.servo_stiffness_per_s2, 0.0, 1e9)?;
        in_range(p, "servo_damping_per_s", self.servo_damping_per_s, 1e-3, 1e9)?;
        in_range(p, "servo_max_lag_rad", self.servo_max_lag_rad, 1e-6, 1.0)?;
        in_range(p, "joint_acceleration_limit_rad_s2", self.joint_acceleration_limit_rad_s2, 0.0, 1000.0)?;
        in_range(p, "action_delay_s", self.action_delay_s, 0.0, 1.0)?;
        Ok(())
    }
}
