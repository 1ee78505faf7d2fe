//! Inverse dynamics of the arm: the joint torques a motion needs, gravity
//! and contact forces included (recursive Newton–Euler, in the robot's base
//! frame, from the URDF's link inertias).
//!
//! The velocity-driven arm ([`grasp_protocol::config::ArmModel::Velocity`])
//! follows its joint speeds whatever it costs; these torques say what the
//! robot's motors would have had to give, so that steps past the URDF's
//! effort limits can be counted (a real UR-10 would stop there).

use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use super::description::{JointSpec, NUM_JOINTS};
use super::kinematics::ArmPose;

/// Mass properties of one moving link, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkInertia {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the link frame (m).
    pub centre_of_mass_m: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the link frame's axes (kg·m²).
    pub inertia_kg_m2: Matrix3<f64>,
}

/// A force on one link of the arm at a point, in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointForce {
    /// Which moving link (joint order: 0 is the shoulder link, 5 the flange's).
    pub link: usize,
    /// Where it acts (m, base frame).
    pub point_m: Point3<f64>,
    /// The force on the link (N, base frame).
    pub force_n: Vector3<f64>,
}

/// The arm's link inertias, and the torques they need.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseDynamics {
    links: [LinkInertia; NUM_JOINTS],
}

impl InverseDynamics {
    /// The inertias of each joint's child link in `urdf` (the links the
    /// physics has: pass the URDF whose flange carries the end effector's
    /// mass, [`super::merge_fixed_link`]). The error names the first joint
    /// whose child link `urdf` lacks.
    pub fn from_urdf(urdf: &urdf_rs::Robot, joints: &[JointSpec; NUM_JOINTS]) -> Result<Self, String> {
        let mut links = Vec::with_capacity(NUM_JOINTS);
        for spec in joints {
            let link = urdf
                .links
                .iter()
                .find(|l| l.name == spec.child_link)
                .ok_or_else(|| format!("no link `{}` (child of joint `{}`)", spec.child_link, spec.name))?;
            let inertial = &link.inertial;
            let [r, p, y] = inertial.origin.rpy.0;
            let frame = UnitQuaternion::from_euler_angles(r, p, y).to_rotation_matrix();
            let i = &inertial.inertia;
            let local = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
            links.push(LinkInertia {
                mass_kg: inertial.mass.value,
                centre_of_mass_m: Vector3::from(inertial.origin.xyz.0),
                inertia_kg_m2: frame * local * frame.transpose(),
            });
        }
        Ok(Self { links: links.try_into().expect("one per joint") })
    }

    /// The links' mass properties, joint order.
    pub fn links(&self) -> &[LinkInertia; NUM_JOINTS] {
        &self.links
    }

    /// The joint torques (N·m, about each joint's axis, positive along it)
    /// that move the arm at `pose` with joint speeds `qd_rad_s` and
    /// accelerations `qdd_rad_s2` under `gravity_m_s2` (base frame) while the
    /// `external` forces act on its links.
    pub fn torques_nm(
        &self,
        pose: &ArmPose,
        qd_rad_s: &[f64; NUM_JOINTS],
        qdd_rad_s2: &[f64; NUM_JOINTS],
        gravity_m_s2: &Vector3<f64>,
        external: &[PointForce],
    ) -> [f64; NUM_JOINTS] {
        // Outward: angular velocity and acceleration of each link, the linear
        // acceleration of its joint point and of its centre of mass. The base
        // accelerating up at g stands in for gravity on every link.
        let mut omega = Vector3::zeros();
        let mut alpha = Vector3::zeros();
        let mut joint_point_accel = -gravity_m_s2;
        let mut previous_point = pose.joint_points[0];
        let mut force_on_link = [Vector3::zeros(); NUM_JOINTS];
        let mut moment_on_link = [Vector3::zeros(); NUM_JOINTS];
        let mut centres = [Point3::origin(); NUM_JOINTS];
        for i in 0..NUM_JOINTS {
            let p = pose.joint_points[i];
            let lever = p - previous_point;
            joint_point_accel += alpha.cross(&lever) + omega.cross(&omega.cross(&lever));
            let z = pose.joint_axes[i];
            let spin = z * qd_rad_s[i];
            alpha += z * qdd_rad_s2[i] + omega.cross(&spin);
            omega += spin;
            let link = &self.links[i];
            let rotation: Rotation3<f64> = pose.links[i].rotation.to_rotation_matrix();
            let centre = pose.links[i] * Point3::from(link.centre_of_mass_m);
            let r = centre - p;
            let centre_accel = joint_point_accel + alpha.cross(&r) + omega.cross(&omega.cross(&r));
            let inertia = rotation.matrix() * link.inertia_kg_m2 * rotation.matrix().transpose();
            force_on_link[i] = centre_accel * link.mass_kg;
            moment_on_link[i] = inertia * alpha + omega.cross(&(inertia * omega));
            centres[i] = centre;
            previous_point = p;
        }
        // Inward: the force and moment (about its joint point) each joint
        // passes to its child link, the external forces taken off.
        let mut torques = [0.0; NUM_JOINTS];
        let mut child_force = Vector3::zeros();
        let mut child_moment = Vector3::zeros();
        for i in (0..NUM_JOINTS).rev() {
            let p = pose.joint_points[i];
            let mut f = force_on_link[i] + child_force;
            let mut n = moment_on_link[i] + (centres[i] - p).cross(&force_on_link[i]) + child_moment;
            if i + 1 < NUM_JOINTS {
                n += (pose.joint_points[i + 1] - p).cross(&child_force);
            }
            for e in external.iter().filter(|e| e.link == i) {
                f -= e.force_n;
                n -= (e.point_m - p).cross(&e.force_n);
            }
            torques[i] = pose.joint_axes[i].dot(&n);
            child_force = f;
            child_moment = n;
        }
        torques
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{Kinematics, RobotDescription};

    fn robot() -> (RobotDescription, InverseDynamics) {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/urdf");
        let description = RobotDescription::load(&urdf.join("ur10.urdf"), &urdf.join("collar_58mm.urdf")).unwrap();
        let merged = crate::robot::merge_fixed_link(&description.urdf, crate::robot::END_EFFECTOR_LINK).unwrap();
        let dynamics = InverseDynamics::from_urdf(&merged, &description.joints).unwrap();
        (description, dynamics)
    }

    const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);
    const Q: [f64; NUM_JOINTS] = [0.3, -1.1, 1.4, -0.9, 1.2, 0.4];

    fn potential_energy_j(kinematics: &Kinematics, dynamics: &InverseDynamics, q: &[f64; NUM_JOINTS]) -> f64 {
        let pose = kinematics.forward(q);
        dynamics
            .links()
            .iter()
            .zip(&pose.links)
            .map(|(l, frame)| -l.mass_kg * G.dot(&(frame * Point3::from(l.centre_of_mass_m)).coords))
            .sum()
    }

    #[test]
    fn holding_still_takes_the_gradient_of_the_potential_energy() {
        let (description, dynamics) = robot();
        let kinematics = Kinematics::new(&description);
        let tau = dynamics.torques_nm(&kinematics.forward(&Q), &[0.0; 6], &[0.0; 6], &G, &[]);
        for i in 0..NUM_JOINTS {
            let (mut up, mut down) = (Q, Q);
            up[i] += 1e-6;
            down[i] -= 1e-6;
            let dv = (potential_energy_j(&kinematics, &dynamics, &up)
                - potential_energy_j(&kinematics, &dynamics, &down))
                / 2e-6;
            assert!((tau[i] - dv).abs() < 1e-4 * (1.0 + dv.abs()), "joint {i}: {tau:?} against dV/dq {dv}");
        }
        assert!(tau[1].abs() > 10.0, "the shoulder carries the arm: {tau:?}");
    }

    #[test]
    fn a_force_at_the_tool_takes_the_jacobian_transpose() {
        let (description, dynamics) = robot();
        let kinematics = Kinematics::new(&description);
        let pose = kinematics.forward(&Q);
        let point = pose.tool_point * Point3::origin();
        let force = Vector3::new(3.0, -5.0, 7.0);
        let with = dynamics.torques_nm(
            &pose,
            &[0.0; 6],
            &[0.0; 6],
            &G,
            &[PointForce { link: 5, point_m: point, force_n: force }],
        );
        let without = dynamics.torques_nm(&pose, &[0.0; 6], &[0.0; 6], &G, &[]);
        let jt_f = kinematics.jacobian(&pose).fixed_view::<3, 6>(0, 0).transpose() * force;
        for i in 0..NUM_JOINTS {
            // The motors hold against the force: τ = τ_gravity − Jᵀ F.
            assert!((with[i] - without[i] + jt_f[i]).abs() < 1e-9, "joint {i}: {with:?} {without:?} {jt_f:?}");
        }
    }

    #[test]
    fn accelerating_one_joint_alone_takes_its_inertia_about_the_axis() {
        // Without gravity, at rest, accelerating only the last joint needs
        // I_axis · q̈ there (the flange link's inertia about its axis).
        let (description, dynamics) = robot();
        let kinematics = Kinematics::new(&description);
        let pose = kinematics.forward(&Q);
        let mut qdd = [0.0; 6];
        qdd[5] = 2.0;
        let tau = dynamics.torques_nm(&pose, &[0.0; 6], &qdd, &Vector3::zeros(), &[]);
        let link = &dynamics.links()[5];
        let z = description.joints[5].axis.into_inner();
        let r = link.centre_of_mass_m - z * z.dot(&link.centre_of_mass_m);
        let i_axis = z.dot(&(link.inertia_kg_m2 * z)) + link.mass_kg * r.norm_squared();
        assert!((tau[5] - i_axis * 2.0).abs() < 1e-9, "{tau:?} against {}", i_axis * 2.0);
    }
}
