//! The observation vector: each entry computed by its field, in the order
//! the preset lists them (`grasp_protocol::config::ObservationPreset::fields`,
//! the one place that order lives), scaled to order-one ranges.

use nalgebra::{Point3, UnitQuaternion, Vector3};

use grasp_protocol::config::{ObservationConfig, ObservationField, MAX_OBSERVATION_DIM};

use super::draw::EpisodeDraw;
use crate::control::PlannedPath;
use crate::scene::{BodyState, ContactFlags};

/// Everything an observation is made of, at one moment.
#[derive(Debug, Clone, Copy)]
pub struct ObservationInputs<'a> {
    /// The tool point (world, m).
    pub tool_point: &'a Point3<f64>,
    /// The episode's planned path.
    pub path: &'a PlannedPath,
    /// The episode's draw (the path's parameters, the cuboid's nominal size).
    pub draw: &'a EpisodeDraw,
    /// The fixed scene's path vertex (world, m): the draws' offsets are from it.
    pub nominal_vertex: Point3<f64>,
    /// The tool point's s along the path at the start of the episode (m).
    pub start_s_m: f64,
    /// The end effector's turn about the path's turn axis since the start (rad).
    pub ee_angle_rad: f64,
    /// The end effector's state.
    pub end_effector: &'a BodyState,
    /// The cuboid's state.
    pub cuboid: &'a BodyState,
    /// The cuboid's contacts.
    pub contacts: ContactFlags,
    /// Time the cuboid has been held horizontal and still / `reward.stable_hold_s` (at most 1).
    pub hold_progress: f64,
}

/// Writes the observation of `config.preset` into `out` (zeros beyond its
/// length) and returns its length. Entries of the previous step
/// (`ObservationField::previous_of`) are left 0 here: the environment
/// repeats them from its last observation after the noise
/// (`super::history::repeat_previous`).
pub fn observe(
    config: &ObservationConfig,
    inputs: &ObservationInputs<'_>,
    out: &mut [f32; MAX_OBSERVATION_DIM],
) -> usize {
    *out = [0.0; MAX_OBSERVATION_DIM];
    let relative = Relative::of(inputs);
    let fields = config.preset.fields();
    // robust_mirrored: a scene and its mirror image give the same entries.
    let mirror = if config.preset.mirrors_direction() { inputs.path.direction() } else { 1.0 };
    for (o, field) in out.iter_mut().zip(fields) {
        let sign = if field.is_direction_odd() { mirror } else { 1.0 };
        *o = (sign * value(*field, config, inputs, &relative)) as f32;
    }
    fields.len()
}

/// The cuboid relative to the end effector, in the end effector's frame.
struct Relative {
    offset_m: Vector3<f64>,
    axis: Vector3<f64>,
    velocity_m_s: Vector3<f64>,
    angular_velocity_rad_s: Vector3<f64>,
}

impl Relative {
    fn of(inputs: &ObservationInputs<'_>) -> Self {
        let to_ee: UnitQuaternion<f64> = inputs.end_effector.pose.rotation.inverse();
        let centre = Point3::from(inputs.cuboid.pose.translation.vector);
        Self {
            offset_m: to_ee * (centre - inputs.tool_point),
            axis: to_ee * (inputs.cuboid.pose.rotation * Vector3::z()),
            velocity_m_s: to_ee * (inputs.cuboid.velocity_at(&centre) - inputs.end_effector.velocity_at(&centre)),
            angular_velocity_rad_s: to_ee
                * (inputs.cuboid.angular_velocity_rad_s - inputs.end_effector.angular_velocity_rad_s),
        }
    }
}

/// One entry, scaled as [`ObservationField::meaning`] says.
fn value(field: ObservationField, c: &ObservationConfig, inputs: &ObservationInputs<'_>, r: &Relative) -> f64 {
    use ObservationField as F;
    let flag = |b: bool| f64::from(u8::from(b));
    match field {
        F::ToolY => inputs.path.direction() * (inputs.path.s_of(inputs.tool_point) - inputs.start_s_m) / c.y_scale_m,
        F::EeAngle => inputs.ee_angle_rad / c.angle_scale_rad,
        F::CuboidOffsetX => r.offset_m.x / c.offset_scale_m,
        F::CuboidOffsetY => r.offset_m.y / c.offset_scale_m,
        F::CuboidOffsetZ => r.offset_m.z / c.offset_scale_m,
        F::CuboidAxisX => r.axis.x,
        F::CuboidAxisY => r.axis.y,
        F::CuboidAxisZ => r.axis.z,
        F::CuboidRelVelocityX => r.velocity_m_s.x / c.velocity_scale_m_s,
        F::CuboidRelVelocityY => r.velocity_m_s.y / c.velocity_scale_m_s,
        F::CuboidRelVelocityZ => r.velocity_m_s.z / c.velocity_scale_m_s,
        F::CuboidRelAngularVelocityX => r.angular_velocity_rad_s.x / c.angular_velocity_scale_rad_s,
        F::CuboidRelAngularVelocityY => r.angular_velocity_rad_s.y / c.angular_velocity_scale_rad_s,
        F::CuboidRelAngularVelocityZ => r.angular_velocity_rad_s.z / c.angular_velocity_scale_rad_s,
        F::TouchingEndEffector => flag(inputs.contacts.cuboid_end_effector),
        F::TouchingDesk => flag(inputs.contacts.cuboid_desk),
        F::PathCurvature => inputs.draw.path.curvature_per_m,
        F::PathDirection => inputs.draw.path.direction,
        F::PathYaw => inputs.draw.path.yaw_rad / c.angle_scale_rad,
        F::PathVertexOffsetX => (inputs.draw.path.vertex_m[0] - inputs.nominal_vertex.x) / c.offset_scale_m,
        F::PathVertexOffsetY => (inputs.draw.path.vertex_m[1] - inputs.nominal_vertex.y) / c.offset_scale_m,
        F::CuboidSide => inputs.draw.cuboid_size_m[0] / c.offset_scale_m,
        F::CuboidLength => inputs.draw.cuboid_size_m[2] / c.offset_scale_m,
        F::ToolSpeed => {
            let v = inputs.end_effector.velocity_at(inputs.tool_point);
            inputs.path.direction() * inputs.path.axis().dot(&v) / c.velocity_scale_m_s
        }
        F::EeAngularSpeed => {
            inputs.path.turn_axis().dot(&inputs.end_effector.angular_velocity_rad_s) / c.angular_velocity_scale_rad_s
        }
        F::HoldProgress => inputs.hold_progress,
        // Repeated from the last observation after the noise
        // (super::history::repeat_previous), not computed here.
        F::PreviousCuboidRelVelocityX
        | F::PreviousCuboidRelVelocityY
        | F::PreviousCuboidRelVelocityZ
        | F::PreviousCuboidRelAngularVelocityX
        | F::PreviousCuboidRelAngularVelocityY
        | F::PreviousCuboidRelAngularVelocityZ
        | F::PreviousEeAngularSpeed => 0.0,
    }
}
