//! The observation presets, scaled to order-one ranges.

use nalgebra::{Point3, Vector3};

use grasp_protocol::config::{ObservationConfig, ObservationPreset, MAX_OBSERVATION_DIM};

use crate::scene::{BodyState, ContactFlags};

/// Everything an observation is made of, at one moment.
#[derive(Debug, Clone, Copy)]
pub struct ObservationInputs<'a> {
    /// The tool point (world, m).
    pub tool_point: &'a Point3<f64>,
    /// The tool point's y at the start of the episode (m).
    pub start_y_m: f64,
    /// The end effector's angle about world x since the start (rad).
    pub ee_angle_rad: f64,
    /// The end effector's state.
    pub end_effector: &'a BodyState,
    /// The cuboid's state.
    pub cuboid: &'a BodyState,
    /// The cuboid's contacts.
    pub contacts: ContactFlags,
}

/// Writes the observation of `preset` into `out`; returns its length.
/// `report` = [y]; `full` = the entries named by `FULL_OBSERVATION_FIELDS`,
/// relative quantities in the end effector's frame.
pub fn observe(
    config: &ObservationConfig,
    inputs: &ObservationInputs<'_>,
    out: &mut [f32; MAX_OBSERVATION_DIM],
) -> usize {
    *out = [0.0; MAX_OBSERVATION_DIM];
    let y = (inputs.tool_point.y - inputs.start_y_m) / config.y_scale_m;
    match config.preset {
        ObservationPreset::Report => {
            out[0] = y as f32;
        }
        ObservationPreset::Full => {
            let to_ee = inputs.end_effector.pose.rotation.inverse();
            let centre = Point3::from(inputs.cuboid.pose.translation.vector);
            let offset = to_ee * (centre - inputs.tool_point) / config.offset_scale_m;
            let axis = to_ee * (inputs.cuboid.pose.rotation * Vector3::z());
            let rel_v = to_ee * (inputs.cuboid.velocity_at(&centre) - inputs.end_effector.velocity_at(&centre))
                / config.velocity_scale_m_s;
            let rel_w = to_ee * (inputs.cuboid.angular_velocity_rad_s - inputs.end_effector.angular_velocity_rad_s)
                / config.angular_velocity_scale_rad_s;
            let values = [
                y,
                inputs.ee_angle_rad / config.angle_scale_rad,
                offset.x,
                offset.y,
                offset.z,
                axis.x,
                axis.y,
                axis.z,
                rel_v.x,
                rel_v.y,
                rel_v.z,
                rel_w.x,
                rel_w.y,
                rel_w.z,
                f64::from(u8::from(inputs.contacts.cuboid_end_effector)),
                f64::from(u8::from(inputs.contacts.cuboid_desk)),
            ];
            for (o, v) in out.iter_mut().zip(values) {
                *o = v as f32;
            }
        }
    }
    config.preset.dim()
}
