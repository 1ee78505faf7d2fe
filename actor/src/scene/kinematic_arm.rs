//! The velocity-driven arm (`physics.arm = "velocity"`): every moving link a
//! kinematic body that forward kinematics places, the joints following the
//! commanded speeds exactly, as a UR-10's own joint controller makes them on
//! `speedj`. Contacts cannot push it back; the torques the motion needs come
//! from inverse dynamics, the contact forces included.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs;

use crate::robot::{ArmPose, InverseDynamics, Kinematics, PointForce, RobotDescription, NUM_JOINTS};

/// The joint state the arm follows, and what it needs of the motors.
#[derive(Clone)]
pub struct KinematicArm {
    kinematics: Kinematics,
    dynamics: InverseDynamics,
    base_pose: Isometry3<f64>,
    links: [RigidBodyHandle; NUM_JOINTS],
    dt_s: f64,
    lower_rad: [f64; NUM_JOINTS],
    upper_rad: [f64; NUM_JOINTS],
    max_torque_nm: [f64; NUM_JOINTS],
    q_rad: [f64; NUM_JOINTS],
    /// Forward kinematics of `q_rad` (base frame): placed the links, and
    /// the inverse dynamics after the step reads it.
    pose: ArmPose,
    /// The contact forces of the last step on the links (reused buffer).
    external: Vec<PointForce>,
    qd_rad_s: [f64; NUM_JOINTS],
    qdd_rad_s2: [f64; NUM_JOINTS],
    torques_nm: [f64; NUM_JOINTS],
}

impl KinematicArm {
    /// The arm of `robot` (inertias from `physics_urdf`, whose flange carries
    /// the end effector's mass), its moving links' bodies `links`, stepped
    /// every `dt_s` (the physics step, f64 as the controller has it), at zero
    /// joint angles and at rest.
    pub(super) fn new(
        robot: &RobotDescription,
        physics_urdf: &urdf_rs::Robot,
        base_pose: Isometry3<f64>,
        links: [RigidBodyHandle; NUM_JOINTS],
        dt_s: f64,
    ) -> Result<Self, String> {
        let kinematics = Kinematics::new(robot);
        let pose = kinematics.forward(&[0.0; NUM_JOINTS]);
        Ok(Self {
            kinematics,
            pose,
            external: Vec::new(),
            dynamics: InverseDynamics::from_urdf(physics_urdf, &robot.joints)?,
            base_pose,
            links,
            dt_s,
            lower_rad: std::array::from_fn(|i| robot.joints[i].lower_rad),
            upper_rad: std::array::from_fn(|i| robot.joints[i].upper_rad),
            max_torque_nm: std::array::from_fn(|i| robot.joints[i].max_torque_nm),
            q_rad: [0.0; NUM_JOINTS],
            qd_rad_s: [0.0; NUM_JOINTS],
            qdd_rad_s2: [0.0; NUM_JOINTS],
            torques_nm: [0.0; NUM_JOINTS],
        })
    }

    /// The joint angles (rad).
    pub fn joint_angles(&self) -> [f64; NUM_JOINTS] {
        self.q_rad
    }

    /// The joint speeds of the current physics step (rad/s).
    pub fn joint_velocities(&self) -> [f64; NUM_JOINTS] {
        self.qd_rad_s
    }

    /// The URDF's effort limits (N·m).
    pub fn effort_limits_nm(&self) -> [f64; NUM_JOINTS] {
        self.max_torque_nm
    }

    /// The torques the last physics step needed (N·m); see [`Self::record_torques`].
    pub fn torques_nm(&self) -> [f64; NUM_JOINTS] {
        self.torques_nm
    }

    /// Puts the arm at `q_rad`, at rest (resets).
    pub(super) fn set_joint_angles(&mut self, bodies: &mut RigidBodySet, q_rad: &[f64; NUM_JOINTS]) {
        self.q_rad = *q_rad;
        self.qd_rad_s = [0.0; NUM_JOINTS];
        self.qdd_rad_s2 = [0.0; NUM_JOINTS];
        self.torques_nm = [0.0; NUM_JOINTS];
        let poses = self.place();
        for (handle, pose) in self.links.iter().zip(poses) {
            let rb = &mut bodies[*handle];
            rb.set_position(pose, true);
            rb.set_next_kinematic_position(pose);
        }
    }

    /// Moves the joints at `qd_rad_s` for the coming physics step (a joint
    /// stops at its position limit): the links' next kinematic poses, which
    /// the step moves them to.
    pub(super) fn drive(&mut self, bodies: &mut RigidBodySet, qd_rad_s: &[f64; NUM_JOINTS]) {
        let dt_s = self.dt_s;
        for i in 0..NUM_JOINTS {
            let q = (self.q_rad[i] + qd_rad_s[i] * dt_s).clamp(self.lower_rad[i], self.upper_rad[i]);
            let qd = (q - self.q_rad[i]) / dt_s;
            self.qdd_rad_s2[i] = (qd - self.qd_rad_s[i]) / dt_s;
            self.qd_rad_s[i] = qd;
            self.q_rad[i] = q;
        }
        let poses = self.place();
        for (handle, pose) in self.links.iter().zip(poses) {
            bodies[*handle].set_next_kinematic_position(pose);
        }
    }

    /// After a step: the torques the step's motion needed, from the contact
    /// forces `contacts` (world frame) and gravity `gravity_m_s2` (world).
    pub(super) fn record_torques(
        &mut self,
        contacts: &[(RigidBodyHandle, Point3<f64>, Vector3<f64>)],
        gravity_m_s2: &Vector3<f64>,
    ) {
        let to_base = self.base_pose.inverse();
        self.external.clear();
        self.external.extend(contacts.iter().filter_map(|(body, point, force)| {
            let link = self.links.iter().position(|l| l == body)?;
            Some(PointForce { link, point_m: to_base * point, force_n: to_base.rotation * force })
        }));
        let gravity = to_base.rotation * gravity_m_s2;
        self.torques_nm =
            self.dynamics.torques_nm(&self.pose, &self.qd_rad_s, &self.qdd_rad_s2, &gravity, &self.external);
    }

    /// Forward kinematics of the current joint angles, kept in `pose`: each
    /// moving link's pose in the world.
    fn place(&mut self) -> [Pose; NUM_JOINTS] {
        self.pose = self.kinematics.forward(&self.q_rad);
        std::array::from_fn(|i| (self.base_pose * self.pose.links[i]).cast::<f32>().into())
    }
}
