//! Forward kinematics and the geometric Jacobian of the arm, from the robot
//! description, in the robot's base frame.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3};

use super::description::{RobotDescription, NUM_JOINTS};

/// The arm's kinematic chain.
#[derive(Debug, Clone)]
pub struct Kinematics {
    origins: [Isometry3<f64>; NUM_JOINTS],
    axes: [Vector3<f64>; NUM_JOINTS],
    flange_to_tool_point: Isometry3<f64>,
    flange_to_end_effector: Isometry3<f64>,
}

/// Every frame of the arm for one joint vector, in the robot's base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    /// The frame of each moving link (link i+1 after joint i turned).
    pub links: [Isometry3<f64>; NUM_JOINTS],
    /// Each joint's axis (unit).
    pub joint_axes: [Vector3<f64>; NUM_JOINTS],
    /// A point on each joint's axis (m).
    pub joint_points: [Point3<f64>; NUM_JOINTS],
    /// The tool flange (wrist-3 link frame, DH frame 6).
    pub flange: Isometry3<f64>,
    /// The end effector link's frame.
    pub end_effector: Isometry3<f64>,
    /// The tool point's frame (the collar's centre).
    pub tool_point: Isometry3<f64>,
}

impl Kinematics {
    /// The chain of `description`.
    pub fn new(description: &RobotDescription) -> Self {
        Self {
            origins: std::array::from_fn(|i| description.joints[i].origin),
            axes: std::array::from_fn(|i| description.joints[i].axis.into_inner()),
            flange_to_tool_point: description.flange_to_tool_point,
            flange_to_end_effector: description.flange_to_end_effector,
        }
    }

    /// Forward kinematics: every frame for joint angles `q_rad`.
    pub fn forward(&self, q_rad: &[f64; NUM_JOINTS]) -> ArmPose {
        let mut frame = Isometry3::identity();
        let mut links = [Isometry3::identity(); NUM_JOINTS];
        let mut joint_axes = [Vector3::zeros(); NUM_JOINTS];
        let mut joint_points = [Point3::origin(); NUM_JOINTS];
        for i in 0..NUM_JOINTS {
            let joint_frame = frame * self.origins[i];
            joint_axes[i] = joint_frame.rotation * self.axes[i];
            joint_points[i] = Point3::from(joint_frame.translation.vector);
            let turn = UnitQuaternion::from_scaled_axis(self.axes[i] * q_rad[i]);
            frame = joint_frame * Isometry3::from_parts(Translation3::identity(), turn);
            links[i] = frame;
        }
        ArmPose {
            links,
            joint_axes,
            joint_points,
            flange: frame,
            end_effector: frame * self.flange_to_end_effector,
            tool_point: frame * self.flange_to_tool_point,
        }
    }

    /// The geometric Jacobian of the tool point for `pose`: rows 0–2 map
    /// joint speeds (rad/s) to the tool point's linear velocity (m/s), rows
    /// 3–5 to the end effector's angular velocity (rad/s), in the base frame.
    pub fn jacobian(&self, pose: &ArmPose) -> Matrix6<f64> {
        let p = pose.tool_point.translation.vector;
        let mut j = Matrix6::zeros();
        for i in 0..NUM_JOINTS {
            let z = pose.joint_axes[i];
            let v = z.cross(&(p - pose.joint_points[i].coords));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        j
    }
}
