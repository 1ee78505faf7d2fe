//! The precise meaning of the report's words: "on the end effector",
//! "falls", "horizontal" and "stable", each with its threshold in `[reward]`.

use nalgebra::{Point3, Vector3};

use grasp_protocol::config::RewardConfig;

use crate::scene::{BodyState, ContactFlags};

/// What the definitions say about the cuboid at one moment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CuboidStatus {
    /// Carried by the end effector: touching it, not touching the desk, and
    /// with its centre within `on_end_effector_max_distance_m` of the tool point.
    /// A cuboid that stands on the desk and leans on the collar is not "on" it.
    pub on_end_effector: bool,
    /// Its centre is below `fall_min_height_above_desk_m` above the desk, or
    /// farther than `fall_max_distance_m` from the tool point.
    pub fallen: bool,
    /// Its long axis is within `horizontal_tolerance_deg` of the horizontal plane.
    pub horizontal: bool,
    /// Its velocity and angular velocity relative to the end effector are
    /// under the `stable_*` bounds right now (the hold time is counted by the episode).
    pub still_relative_to_end_effector: bool,
    /// Touching the desk.
    pub touching_desk: bool,
    /// Height of its centre (m).
    pub centre_height_m: f64,
    /// Angle of its long axis above or below the horizontal plane (deg).
    pub tilt_from_horizontal_deg: f64,
    /// Distance of its centre from the tool point (m).
    pub distance_to_tool_point_m: f64,
}

/// Applies the definitions to the cuboid's and end effector's states.
pub fn assess(
    cuboid: &BodyState,
    end_effector: &BodyState,
    tool_point: &Point3<f64>,
    contacts: ContactFlags,
    desk_top_height_m: f64,
    reward: &RewardConfig,
) -> CuboidStatus {
    let centre = Point3::from(cuboid.pose.translation.vector);
    let distance = (centre - tool_point).norm();
    let long_axis = cuboid.pose.rotation * Vector3::z();
    let tilt_deg = long_axis.z.abs().clamp(0.0, 1.0).asin().to_degrees();
    let relative_velocity = cuboid.velocity_at(&centre) - end_effector.velocity_at(&centre);
    let relative_angular_velocity = cuboid.angular_velocity_rad_s - end_effector.angular_velocity_rad_s;
    let height_above_desk = centre.z - desk_top_height_m;
    CuboidStatus {
        on_end_effector: contacts.cuboid_end_effector
            && !contacts.cuboid_desk
            && distance <= reward.on_end_effector_max_distance_m,
        fallen: height_above_desk < reward.fall_min_height_above_desk_m || distance > reward.fall_max_distance_m,
        horizontal: tilt_deg <= reward.horizontal_tolerance_deg,
        still_relative_to_end_effector: relative_velocity.norm() < reward.stable_max_relative_speed_m_s
            && relative_angular_velocity.norm() < reward.stable_max_relative_angular_speed_rad_s,
        touching_desk: contacts.cuboid_desk,
        centre_height_m: centre.z,
        tilt_from_horizontal_deg: tilt_deg,
        distance_to_tool_point_m: distance,
    }
}

impl CuboidStatus {
    /// Whether this moment counts toward the stable hold of a success: on the
    /// end effector, off the desk, horizontal and still relative to it.
    pub fn held_horizontal_and_still(&self) -> bool {
        self.on_end_effector && !self.touching_desk && self.horizontal && self.still_relative_to_end_effector
    }
}
