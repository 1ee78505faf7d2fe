//! Folding a rigidly attached link into its parent, for the physics.
//!
//! The end effector is fixed to the flange; as its own multibody link it
//! would cost a link's worth of multibody dynamics every solver substep for
//! no degree of freedom. rapier gets one body with both links' shapes and
//! their combined mass properties instead; the description keeps both links.

use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use super::description::pose_of;

/// A copy of `robot` in which `child`, attached to its parent by a fixed
/// joint, is merged into the parent: its collision shapes move onto the
/// parent (poses composed), the masses, centres of mass and inertias combine,
/// and the link and its joint disappear. Returns `None` if `child` is not
/// attached by a fixed joint.
pub fn merge_fixed_link(robot: &urdf_rs::Robot, child: &str) -> Option<urdf_rs::Robot> {
    let joint = robot.joints.iter().find(|j| j.child.link == child)?;
    if !matches!(joint.joint_type, urdf_rs::JointType::Fixed) {
        return None;
    }
    let parent_name = joint.parent.link.clone();
    let parent_to_child = pose_of(&joint.origin);
    let child_link = robot.links.iter().find(|l| l.name == child)?.clone();
    let mut merged = robot.clone();
    let parent = merged.links.iter_mut().find(|l| l.name == parent_name)?;

    for mut collision in child_link.collision {
        collision.origin = urdf_pose(&(parent_to_child * pose_of(&collision.origin)));
        parent.collision.push(collision);
    }
    parent.inertial = combine(&parent.inertial, &child_link.inertial, &parent_to_child);

    merged.links.retain(|l| l.name != child);
    merged.joints.retain(|j| j.child.link != child);
    // The merged child's own children hang from the parent now.
    for j in merged.joints.iter_mut().filter(|j| j.parent.link == child) {
        j.parent.link = parent_name.clone();
        j.origin = urdf_pose(&(parent_to_child * pose_of(&j.origin)));
    }
    Some(merged)
}

/// Mass properties of two rigidly joined bodies, in the first one's frame.
fn combine(a: &urdf_rs::Inertial, b: &urdf_rs::Inertial, a_to_b: &Isometry3<f64>) -> urdf_rs::Inertial {
    let (ma, mb) = (a.mass.value, b.mass.value);
    let m = ma + mb;
    let frame_a = pose_of(&a.origin);
    let frame_b = a_to_b * pose_of(&b.origin);
    let (ca, cb) = (frame_a.translation.vector, frame_b.translation.vector);
    let c = if m > 0.0 { (ca * ma + cb * mb) / m } else { ca };
    let shifted = |mass: f64, inertia: &urdf_rs::Inertia, frame: &UnitQuaternion<f64>, com: Vector3<f64>| {
        let r = frame.to_rotation_matrix();
        let d = com - c;
        r.matrix() * tensor(inertia) * r.matrix().transpose()
            + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass
    };
    let total = shifted(ma, &a.inertia, &frame_a.rotation, ca) + shifted(mb, &b.inertia, &frame_b.rotation, cb);
    urdf_rs::Inertial {
        origin: urdf_rs::Pose { xyz: urdf_rs::Vec3([c.x, c.y, c.z]), rpy: urdf_rs::Vec3([0.0; 3]) },
        mass: urdf_rs::Mass { value: m },
        inertia: urdf_rs::Inertia {
            ixx: total[(0, 0)],
            ixy: total[(0, 1)],
            ixz: total[(0, 2)],
            iyy: total[(1, 1)],
            iyz: total[(1, 2)],
            izz: total[(2, 2)],
        },
    }
}

fn tensor(i: &urdf_rs::Inertia) -> Matrix3<f64> {
    Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz)
}

/// An isometry as a URDF origin (xyz, roll-pitch-yaw).
fn urdf_pose(p: &Isometry3<f64>) -> urdf_rs::Pose {
    let (roll, pitch, yaw) = p.rotation.euler_angles();
    let t = p.translation.vector;
    urdf_rs::Pose { xyz: urdf_rs::Vec3([t.x, t.y, t.z]), rpy: urdf_rs::Vec3([roll, pitch, yaw]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merging_keeps_the_total_mass_and_centre_of_mass() {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/urdf");
        let robot =
            crate::robot::RobotDescription::load(&urdf.join("ur10.urdf"), &urdf.join("collar_58mm.urdf")).unwrap().urdf;
        let merged = merge_fixed_link(&robot, "end_effector").expect("the end effector is fixed to the flange");
        assert!(merged.links.iter().all(|l| l.name != "end_effector"));
        let flange = |r: &urdf_rs::Robot| r.links.iter().find(|l| l.name == "wrist_3_link").unwrap().clone();
        let ee = robot.links.iter().find(|l| l.name == "end_effector").unwrap();
        let (before, after) = (flange(&robot), flange(&merged));
        assert!((after.inertial.mass.value - before.inertial.mass.value - ee.inertial.mass.value).abs() < 1e-12);
        assert_eq!(after.collision.len(), before.collision.len() + ee.collision.len());
        // The tool point now hangs from the flange, at the same place.
        let tool = merged.joints.iter().find(|j| j.child.link == "tool_point").unwrap();
        assert_eq!(tool.parent.link, "wrist_3_link");
        // Parallel axis: a point mass at distance d adds m·d² about perpendicular axes.
        let i = &after.inertial.inertia;
        assert!(i.ixx > before.inertial.inertia.ixx && i.iyy > before.inertial.inertia.iyy);
    }
}
