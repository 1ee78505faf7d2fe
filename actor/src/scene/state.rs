//! The live world of one episode: reading state and driving the motors.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;

use super::build::{ArmDrive, SceneHandles, SceneTemplate};
use super::contacts::{cuboid_penetration_m, ContactFlags};
use crate::robot::NUM_JOINTS;

/// Pose and velocity of one body in the world frame, in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Pose of the body frame (m, unit quaternion).
    pub pose: Isometry3<f64>,
    /// Linear velocity of the body's centre of mass (m/s).
    pub linear_velocity_m_s: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Centre of mass in the world (m).
    pub centre_of_mass: Point3<f64>,
}

impl BodyState {
    /// Velocity of the material point at `point` moving with this body (m/s).
    pub fn velocity_at(&self, point: &Point3<f64>) -> Vector3<f64> {
        self.linear_velocity_m_s + self.angular_velocity_rad_s.cross(&(point - self.centre_of_mass))
    }
}

/// Gains of the joint servos (rapier's acceleration-based motor model:
/// the motor acts as a spring-damper toward the reference angle and speed,
/// scaled by the joint's effective inertia).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoGains {
    /// Pull toward the reference angle (1/s²).
    pub stiffness_per_s2: f64,
    /// Pull toward the reference speed (1/s).
    pub damping_per_s: f64,
}

/// One episode's physics world.
pub struct Scene {
    /// Every rapier set, the pipeline and its parameters.
    pub world: PhysicsWorld,
    /// Handles of the desk, cuboid and links.
    pub handles: SceneHandles,
    /// How the arm is driven, and its joints (`physics.arm`).
    pub arm: ArmDrive,
    /// The robot base's pose in the world.
    pub base_pose: Isometry3<f64>,
    /// The deepest cuboid penetration seen after any step since
    /// [`Scene::watch_penetration`] (m); `None` while nobody asked.
    penetration_watch_m: Option<f64>,
}

impl Scene {
    /// A fresh world, equal to `template` (fresh broad phase, narrow phase
    /// and islands, so nothing from an earlier episode carries over).
    pub fn from_template(template: &SceneTemplate) -> Self {
        let world = PhysicsWorld {
            gravity: template.gravity,
            integration_parameters: template.integration_parameters,
            bodies: template.bodies.clone(),
            colliders: template.colliders.clone(),
            multibody_joints: template.multibody_joints.clone(),
            ..PhysicsWorld::default()
        };
        Self {
            world,
            handles: template.handles.clone(),
            arm: template.arm.clone(),
            base_pose: template.base_pose,
            penetration_watch_m: None,
        }
    }

    /// The six joint angles (rad).
    pub fn joint_angles(&self) -> [f64; NUM_JOINTS] {
        match &self.arm {
            ArmDrive::TorqueServo { joints } => std::array::from_fn(|i| {
                let (mb, id) = self.world.multibody_joints.get(joints[i]).expect("joint exists");
                f64::from(mb.link(id).expect("link exists").joint().coords()[3])
            }),
            ArmDrive::Velocity(arm) => arm.joint_angles(),
        }
    }

    /// The six joint speeds (rad/s).
    pub fn joint_velocities(&self) -> [f64; NUM_JOINTS] {
        match &self.arm {
            ArmDrive::TorqueServo { joints } => std::array::from_fn(|i| {
                let (mb, id) = self.world.multibody_joints.get(joints[i]).expect("joint exists");
                f64::from(mb.joint_velocity(mb.link(id).expect("link exists"))[0])
            }),
            ArmDrive::Velocity(arm) => arm.joint_velocities(),
        }
    }

    /// Moves the joints to `q_rad` at rest, updating every link's pose.
    /// Only for resets: during an episode the motors move the links.
    pub fn set_joint_angles(&mut self, q_rad: &[f64; NUM_JOINTS]) {
        let current = self.joint_angles();
        let joints = match &mut self.arm {
            ArmDrive::TorqueServo { joints } => *joints,
            ArmDrive::Velocity(arm) => return arm.set_joint_angles(&mut self.world.bodies, q_rad),
        };
        let (mb, _) = self.world.multibody_joints.get_mut(joints[0]).expect("joint exists");
        let mut displacement: Vec<Real> = vec![0.0; mb.ndofs()];
        for i in 0..NUM_JOINTS {
            let (mb, id) = self.world.multibody_joints.get(joints[i]).expect("joint exists");
            let dof = mb.link(id).expect("link exists").assembly_id();
            displacement[dof] = (q_rad[i] - current[i]) as Real;
        }
        let (mb, _) = self.world.multibody_joints.get_mut(joints[0]).expect("joint exists");
        mb.apply_displacements(&displacement);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&self.world.bodies, true);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
    }

    /// Drives the joints for the coming physics step. Torque servos: each
    /// joint's motor, a servo, toward the angle `q_ref_rad` moving at
    /// `qd_rad_s`, with the gains of `servo`, its torque bounded by the robot
    /// description's effort limit. The velocity arm: every joint moves at
    /// `qd_rad_s` exactly (`q_ref_rad` and `servo` unused).
    pub fn drive_joints(&mut self, q_ref_rad: &[f64; NUM_JOINTS], qd_rad_s: &[f64; NUM_JOINTS], servo: &ServoGains) {
        let joints = match &mut self.arm {
            ArmDrive::TorqueServo { joints } => *joints,
            ArmDrive::Velocity(arm) => return arm.drive(&mut self.world.bodies, qd_rad_s),
        };
        for i in 0..NUM_JOINTS {
            let (mb, id) = self.world.multibody_joints.get_mut(joints[i]).expect("joint exists");
            let link = mb.link_mut(id).expect("link exists");
            link.joint.data.set_motor(
                JointAxis::AngX,
                q_ref_rad[i] as Real,
                qd_rad_s[i] as Real,
                servo.stiffness_per_s2 as Real,
                servo.damping_per_s as Real,
            );
        }
    }

    /// The largest torque each joint's motor may apply (N·m): as rapier has
    /// it for the torque servos, the URDF's effort limits for the velocity
    /// arm (which it may pass: see [`Scene::needed_torques_nm`]).
    pub fn motor_torque_limits_nm(&self) -> [f64; NUM_JOINTS] {
        match &self.arm {
            ArmDrive::TorqueServo { joints } => std::array::from_fn(|i| {
                let (mb, id) = self.world.multibody_joints.get(joints[i]).expect("joint exists");
                let data = &mb.link(id).expect("link exists").joint().data;
                f64::from(data.motor(JointAxis::AngX).map_or(0.0, |m| m.max_force))
            }),
            ArmDrive::Velocity(arm) => arm.effort_limits_nm(),
        }
    }

    /// The velocity arm: the joint torques the last physics step's motion
    /// needed (N·m, inverse dynamics with gravity and the cuboid's contact
    /// forces). `None` for the torque servos, whose torques rapier does not
    /// report.
    pub fn needed_torques_nm(&self) -> Option<[f64; NUM_JOINTS]> {
        match &self.arm {
            ArmDrive::TorqueServo { .. } => None,
            ArmDrive::Velocity(arm) => Some(arm.torques_nm()),
        }
    }

    /// The contact forces the cuboid puts on the arm's bodies after the last
    /// step: (body, point, force), world frame (m, N), from the impulses
    /// rapier keeps per contact point over the step (the normal impulse acts
    /// along the manifold's normal on the second collider, the friction
    /// impulse, kept in world axes for warm starts, on the first). Checked
    /// against the cuboid at rest in the collar (`actor/tests/velocity_arm.rs`)
    /// and its momentum balance step by step:
    /// the vertical force of a cuboid at rest in the collar is its weight to
    /// 0.5 %; horizontally the friction estimate is off by up to 8 % of the
    /// weight (0.37 N at 0.5 kg), a few tenths of a N·m at the joints.
    pub fn cuboid_forces_on_arm(&self) -> Vec<(RigidBodyHandle, Point3<f64>, Vector3<f64>)> {
        let step_s = f64::from(self.world.integration_parameters.dt);
        let cuboid = self.handles.cuboid_collider;
        let mut forces = Vec::new();
        for pair in self.world.narrow_phase.contact_pairs_with(cuboid) {
            let arm_is_first = pair.collider1 != cuboid;
            let other = if arm_is_first { pair.collider1 } else { pair.collider2 };
            let Some(collider) = self.world.colliders.get(other) else { continue };
            let Some(body) = collider.parent() else { continue };
            if body == self.handles.cuboid || other == self.handles.desk {
                continue;
            }
            let pose: nalgebra::Isometry3<f32> = (*collider.position()).into();
            for manifold in pair.manifolds() {
                let n = manifold.data.normal;
                for point in &manifold.points {
                    let d = &point.data;
                    let t = d.warmstart_tangent_world;
                    // The impulse on the first collider's body.
                    let on_first = Vector3::new(t.x - n.x * d.impulse, t.y - n.y * d.impulse, t.z - n.z * d.impulse)
                        .cast::<f64>()
                        / step_s;
                    let local = if arm_is_first { point.local_p1 } else { point.local_p2 };
                    let at = pose * nalgebra::Point3::new(local.x, local.y, local.z);
                    forces.push((body, at.cast::<f64>(), if arm_is_first { on_first } else { -on_first }));
                }
            }
        }
        forces
    }

    /// Gives the cuboid the edges `size_m` (x, y, z; z the long axis) and
    /// `mass_kg`, its inertia that of a uniform box.
    pub fn set_cuboid_size_and_mass(&mut self, size_m: [f64; 3], mass_kg: f64) {
        let c = &mut self.world.colliders[self.handles.cuboid_collider];
        let [x, y, z] = size_m.map(|e| (0.5 * e) as Real);
        c.set_shape(SharedShape::cuboid(x, y, z));
        c.set_mass(mass_kg as Real);
    }

    /// Sets the friction coefficients that decide the two contact pairs the
    /// task rests on: cuboid–end effector and cuboid–desk. Pairs combine by
    /// the minimum, so the cuboid's own coefficient is set above both and
    /// each pair gets exactly its value.
    pub fn set_pair_frictions(&mut self, end_effector: f64, desk: f64) {
        let colliders = &mut self.world.colliders;
        colliders[self.handles.cuboid_collider].set_friction(end_effector.max(desk) as Real);
        colliders[self.handles.desk].set_friction(desk as Real);
        for &h in &self.handles.end_effector_colliders {
            colliders[h].set_friction(end_effector as Real);
        }
    }

    /// The cuboid's mass (kg) and half-extents (m) as the physics has them.
    pub fn cuboid_mass_and_half_extents(&self) -> (f64, [f64; 3]) {
        let c = &self.world.colliders[self.handles.cuboid_collider];
        let half = c.shape().as_cuboid().map_or([0.0; 3], |b| {
            let h = b.half_extents;
            [f64::from(h.x), f64::from(h.y), f64::from(h.z)]
        });
        (f64::from(c.mass()), half)
    }

    /// Puts the cuboid at `pose`, at rest.
    pub fn place_cuboid(&mut self, pose: &Isometry3<f64>) {
        let rb = &mut self.world.bodies[self.handles.cuboid];
        rb.set_position(pose.cast::<f32>().into(), true);
        rb.set_linvel(Vector::ZERO, true);
        rb.set_angvel(AngVector::ZERO, true);
    }

    /// One physics step.
    pub fn step(&mut self) {
        self.world.step();
        if matches!(self.arm, ArmDrive::Velocity(_)) {
            let forces = self.cuboid_forces_on_arm();
            let g = self.world.gravity;
            let gravity = Vector3::new(f64::from(g.x), f64::from(g.y), f64::from(g.z));
            if let ArmDrive::Velocity(arm) = &mut self.arm {
                arm.record_torques(&forces, &gravity);
            }
        }
        if let Some(deepest) = self.penetration_watch_m {
            self.penetration_watch_m = Some(deepest.max(self.cuboid_penetration_m()));
        }
    }

    /// The deepest overlap, now, between the cuboid and any shape it shares
    /// a contact pair with (m; 0 when nothing overlaps): a contact query per
    /// pair on the colliders' current poses. (rapier's contact manifolds are
    /// filled at the start of a step, before the solver moves the bodies, so
    /// after a step they describe the poses one step earlier.)
    pub fn cuboid_penetration_m(&self) -> f64 {
        cuboid_penetration_m(&self.world.narrow_phase, &self.world.colliders, &self.handles)
    }

    /// From now on, every [`step`](Self::step) also measures the cuboid's
    /// penetration and keeps the deepest (a contact query per contact pair:
    /// off unless asked for; a reset's fresh scene starts with it off).
    pub fn watch_penetration(&mut self) {
        self.penetration_watch_m = Some(self.cuboid_penetration_m());
    }

    /// The deepest cuboid penetration after any step since
    /// [`watch_penetration`](Self::watch_penetration) (m), or `None` if it was not called.
    pub fn deepest_watched_penetration_m(&self) -> Option<f64> {
        self.penetration_watch_m
    }

    /// Whether rapier disabled a body or collider in the last step because
    /// its state went non-finite.
    pub fn quarantined(&self) -> bool {
        !self.world.quarantine().is_empty()
    }

    /// State of `handle`'s body.
    pub fn body_state(&self, handle: RigidBodyHandle) -> BodyState {
        let rb = &self.world.bodies[handle];
        let pose: nalgebra::Isometry3<f32> = (*rb.position()).into();
        let v = rb.linvel();
        let w = rb.angvel();
        let c = rb.center_of_mass();
        BodyState {
            pose: pose.cast::<f64>(),
            linear_velocity_m_s: Vector3::new(v.x, v.y, v.z).cast::<f64>(),
            angular_velocity_rad_s: Vector3::new(w.x, w.y, w.z).cast::<f64>(),
            centre_of_mass: Point3::new(c.x, c.y, c.z).cast::<f64>(),
        }
    }

    /// The cuboid's state.
    pub fn cuboid(&self) -> BodyState {
        self.body_state(self.handles.cuboid)
    }

    /// The end effector's state (its link frame's pose; the body's velocities).
    pub fn end_effector(&self) -> BodyState {
        let mut state = self.body_state(self.handles.end_effector);
        state.pose *= self.handles.flange_to_end_effector;
        state
    }

    /// The flange's (wrist-3 link's) state.
    pub fn flange(&self) -> BodyState {
        self.body_state(self.handles.links[NUM_JOINTS - 1])
    }

    /// Which contacts the cuboid has now; see [`ContactFlags::read`].
    pub fn contacts(&self, touching_distance_m: f64) -> ContactFlags {
        ContactFlags::read(&self.world.narrow_phase, &self.handles, touching_distance_m)
    }

    /// Whether every body's pose and velocity is finite.
    pub fn all_finite(&self) -> bool {
        self.world.bodies.iter().all(|(_, rb)| {
            let p = rb.translation();
            let q = rb.rotation();
            let v = rb.linvel();
            let w = rb.angvel();
            [p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z].iter().all(|x| x.is_finite())
        })
    }
}
