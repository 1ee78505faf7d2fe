//! Reading the robot description (URDF) into a serial chain.
//!
//! The URDF is the one source of truth for the arm: joint origins, axes,
//! position/velocity/effort limits, masses, collision shapes, the end effector
//! and the tool point. rapier builds the multibody from the same file.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

/// The arm's number of revolute joints.
pub const NUM_JOINTS: usize = 6;

/// Name of the robot's root link in the URDF (fixed to the desk).
pub const BASE_LINK: &str = "base_link";
/// Name of the link whose frame is the tool flange (DH frame 6).
pub const FLANGE_LINK: &str = "wrist_3_link";
/// Name of the rigid end effector link, fixed to the flange.
pub const END_EFFECTOR_LINK: &str = "end_effector";
/// Name of the virtual tool-point link (the collar's centre), fixed to the end effector.
pub const TOOL_POINT_LINK: &str = "tool_point";

/// One revolute joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// The joint's name in the URDF.
    pub name: String,
    /// The child link's name in the URDF.
    pub child_link: String,
    /// Pose of the joint frame in the parent link's frame (fixed joints in
    /// between already folded in).
    pub origin: Isometry3<f64>,
    /// Rotation axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Lowest joint angle (rad).
    pub lower_rad: f64,
    /// Highest joint angle (rad).
    pub upper_rad: f64,
    /// Largest motor torque (N·m), the URDF's `effort`.
    pub max_torque_nm: f64,
    /// Largest joint speed (rad/s), the URDF's `velocity`.
    pub max_velocity_rad_s: f64,
}

/// The arm as a serial chain from the base link to the tool point.
#[derive(Debug, Clone)]
pub struct RobotDescription {
    /// Where it was read from.
    pub path: PathBuf,
    /// The parsed URDF, for building the physics.
    pub urdf: urdf_rs::Robot,
    /// The six revolute joints, base to wrist.
    pub joints: [JointSpec; NUM_JOINTS],
    /// Pose of the end effector link in the flange frame.
    pub flange_to_end_effector: Isometry3<f64>,
    /// Pose of the tool point in the flange frame.
    pub flange_to_tool_point: Isometry3<f64>,
}

/// Reading the robot description failed.
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// The file could not be read or is not valid URDF.
    #[error("{path}: cannot read the robot description: {message}")]
    Read {
        /// The URDF file.
        path: PathBuf,
        /// What the URDF reader said.
        message: String,
    },
    /// A link the task needs is missing, or the chain is not what grasp expects.
    #[error("{path}: {message}")]
    Structure {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl RobotDescription {
    /// Reads the URDF at `path` and extracts the chain
    /// `base_link → … → wrist_3_link → end_effector → tool_point`.
    pub fn load(path: &Path) -> Result<Self, DescriptionError> {
        let urdf = urdf_rs::read_file(path)
            .map_err(|e| DescriptionError::Read { path: path.to_owned(), message: e.to_string() })?;
        Self::from_urdf(urdf, path)
    }

    /// Extracts the chain from an already parsed URDF; `path` names it in errors.
    pub fn from_urdf(urdf: urdf_rs::Robot, path: &Path) -> Result<Self, DescriptionError> {
        let structure = |message: String| DescriptionError::Structure { path: path.to_owned(), message };
        // Walk from the tool point up to the base, then reverse.
        let mut chain = Vec::new();
        let mut link = TOOL_POINT_LINK.to_owned();
        while link != BASE_LINK {
            let joint = urdf.joints.iter().find(|j| j.child.link == link).ok_or_else(|| {
                structure(format!(
                    "no joint has `{link}` as its child; expected a chain from `{BASE_LINK}` to `{TOOL_POINT_LINK}`"
                ))
            })?;
            chain.push(joint.clone());
            link = joint.parent.link.clone();
            if chain.len() > 64 {
                return Err(structure("the joints form a loop".into()));
            }
        }
        chain.reverse();

        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        let mut flange_to_end_effector = None;
        let mut after_flange: Option<Isometry3<f64>> = None;
        for joint in &chain {
            let origin = pending * pose_of(&joint.origin);
            match joint.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    if after_flange.is_some() {
                        return Err(structure(format!(
                            "joint `{}` moves after the flange `{FLANGE_LINK}`; the end effector must be rigid",
                            joint.name
                        )));
                    }
                    let axis = Vector3::from(*joint.axis.xyz);
                    let axis = Unit::try_new(axis, 1e-9)
                        .ok_or_else(|| structure(format!("joint `{}` has a zero axis", joint.name)))?;
                    let limit = &joint.limit;
                    if !(limit.effort > 0.0 && limit.velocity > 0.0) {
                        return Err(structure(format!(
                            "joint `{}` needs <limit effort=... velocity=...> greater than zero (the motors use them)",
                            joint.name
                        )));
                    }
                    joints.push(JointSpec {
                        name: joint.name.clone(),
                        child_link: joint.child.link.clone(),
                        origin,
                        axis,
                        lower_rad: limit.lower,
                        upper_rad: limit.upper,
                        max_torque_nm: limit.effort,
                        max_velocity_rad_s: limit.velocity,
                    });
                    pending = Isometry3::identity();
                }
                urdf_rs::JointType::Fixed => {
                    if let Some(t) = after_flange.as_mut() {
                        *t *= pose_of(&joint.origin);
                        if joint.child.link == END_EFFECTOR_LINK {
                            flange_to_end_effector = Some(*t);
                        }
                    } else {
                        pending = origin;
                    }
                }
                _ => return Err(structure(format!("joint `{}` is neither revolute nor fixed", joint.name))),
            }
            if joint.child.link == FLANGE_LINK {
                after_flange = Some(Isometry3::identity());
            }
        }
        let joints: [JointSpec; NUM_JOINTS] = joints.try_into().map_err(|j: Vec<JointSpec>| {
            structure(format!("expected {NUM_JOINTS} revolute joints, found {}", j.len()))
        })?;
        if joints[NUM_JOINTS - 1].child_link != FLANGE_LINK {
            return Err(structure(format!("the last revolute joint must move `{FLANGE_LINK}`")));
        }
        let flange_to_tool_point = after_flange.ok_or_else(|| structure(format!("no link `{FLANGE_LINK}`")))?;
        let flange_to_end_effector = flange_to_end_effector
            .ok_or_else(|| structure(format!("no link `{END_EFFECTOR_LINK}` fixed to `{FLANGE_LINK}`")))?;
        Ok(Self { path: path.to_owned(), urdf, joints, flange_to_end_effector, flange_to_tool_point })
    }
}

/// A URDF origin (xyz, then roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll)) as an isometry.
pub(crate) fn pose_of(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *p.xyz;
    let [roll, pitch, yaw] = *p.rpy;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(roll, pitch, yaw))
}
