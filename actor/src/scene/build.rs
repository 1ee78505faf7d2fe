//! Building the world once, as a template that every reset clones.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use grasp_protocol::config::{ArmModel, Config, PhysicsConfig};

use super::kinematic_arm::KinematicArm;

use crate::robot::{merge_fixed_link, RobotDescription, END_EFFECTOR_LINK, FLANGE_LINK, NUM_JOINTS};

/// Building the scene failed.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The robot description has no joint or link the scene needs.
    #[error("{path}: {message}")]
    Robot {
        /// The URDF file.
        path: std::path::PathBuf,
        /// What is missing.
        message: String,
    },
}

/// Handles of everything an episode reads or drives.
#[derive(Debug, Clone)]
pub struct SceneHandles {
    /// The desk top's collider.
    pub desk: ColliderHandle,
    /// The cuboid's body.
    pub cuboid: RigidBodyHandle,
    /// The cuboid's collider.
    pub cuboid_collider: ColliderHandle,
    /// The body of each moving link, joint order.
    pub links: [RigidBodyHandle; NUM_JOINTS],
    /// The body that carries the end effector (the flange's: the two are one rigid body).
    pub end_effector: RigidBodyHandle,
    /// Pose of the end effector link in that body's frame.
    pub flange_to_end_effector: Isometry3<f64>,
    /// The end effector's colliders (stem and collar walls).
    pub end_effector_colliders: Vec<ColliderHandle>,
}

/// How the arm's joints are driven (`physics.arm`).
#[derive(Clone)]
pub enum ArmDrive {
    /// Torque-bounded servos in rapier's multibody: the multibody joint of
    /// each revolute joint, joint order.
    TorqueServo {
        /// The multibody joints.
        joints: [MultibodyJointHandle; NUM_JOINTS],
    },
    /// Kinematic links that follow the commanded joint speeds exactly.
    Velocity(KinematicArm),
}

/// The world at rest with the arm at zero joint angles; cloned at every reset.
#[derive(Clone)]
pub struct SceneTemplate {
    pub(super) bodies: RigidBodySet,
    pub(super) colliders: ColliderSet,
    pub(super) multibody_joints: MultibodyJointSet,
    pub(super) handles: SceneHandles,
    pub(super) arm: ArmDrive,
    pub(super) integration_parameters: IntegrationParameters,
    pub(super) gravity: Vector,
    /// The robot base's pose in the world (f64).
    pub base_pose: Isometry3<f64>,
}

impl SceneTemplate {
    /// Builds the desk, the cuboid (standing at the path's vertex) and the
    /// robot from `config` and `robot`.
    pub fn build(config: &Config, robot: &RobotDescription) -> Result<Self, SceneError> {
        let scene = &config.scene;
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();

        // The desk: a fixed slab whose top face is at desk_top_height_m.
        let slab = 0.05;
        let desk = colliders.insert(
            ColliderBuilder::cuboid(
                (0.5 * scene.desk_size_xy_m[0]) as Real,
                (0.5 * scene.desk_size_xy_m[1]) as Real,
                0.5 * slab as Real,
            )
            .translation(Vector::new(
                scene.desk_centre_xy_m[0] as Real,
                scene.desk_centre_xy_m[1] as Real,
                (scene.desk_top_height_m - 0.5 * slab) as Real,
            ))
            .friction(scene.desk_friction as Real)
            .friction_combine_rule(CoefficientCombineRule::Min),
        );

        // The cuboid, standing upright with its centre at the path's vertex.
        let [sx, sy, sz] = scene.cuboid_size_m;
        let cuboid = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(
                    config.path.plane_x_m as Real,
                    config.path.vertex_y_m() as Real,
                    (scene.desk_top_height_m + 0.5 * sz) as Real,
                ))
                .can_sleep(false),
        );
        let cuboid_collider = colliders.insert_with_parent(
            ColliderBuilder::cuboid((0.5 * sx) as Real, (0.5 * sy) as Real, (0.5 * sz) as Real)
                .mass(scene.cuboid_mass_kg as Real)
                .friction(scene.cuboid_friction as Real)
                .friction_combine_rule(CoefficientCombineRule::Min),
            cuboid,
            &mut bodies,
        );

        // The robot, its root fixed at the base pose.
        let base_pose = Isometry3::from_parts(
            Translation3::from(Vector3::from(scene.robot_base_position_m)),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), scene.robot_base_yaw_rad),
        );
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            shift: base_pose.cast::<f32>().into(),
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(scene.end_effector_friction as Real)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(ARM_GROUPS),
            ..UrdfLoaderOptions::default()
        };
        // One rigid body for the flange and the end effector fixed to it.
        let physics_urdf = merge_fixed_link(&robot.urdf, END_EFFECTOR_LINK).ok_or_else(|| SceneError::Robot {
            path: robot.path.clone(),
            message: format!("`{END_EFFECTOR_LINK}` must be attached to `{FLANGE_LINK}` by a fixed joint"),
        })?;
        let urdf_robot = UrdfRobot::from_robot(&physics_urdf, options, std::path::Path::new("."));
        let link_names: Vec<String> =
            urdf_robot.links.iter().map(|l| physics_urdf.links[l.urdf_link_index].name.clone()).collect();
        let joint_names: Vec<String> =
            urdf_robot.joints.iter().map(|j| physics_urdf.joints[j.urdf_joint_index].name.clone()).collect();
        let arm_model = config.physics.arm;
        let inserted_links = match arm_model {
            ArmModel::TorqueServo => {
                let inserted = urdf_robot.insert_using_multibody_joints(
                    &mut bodies,
                    &mut colliders,
                    &mut multibody_joints,
                    UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
                );
                (inserted.links, Some(inserted.joints))
            }
            ArmModel::Velocity => (insert_kinematic_links(urdf_robot, &mut bodies, &mut colliders), None),
        };
        let (inserted_links, inserted_joints) = inserted_links;
        let missing = |what: String| SceneError::Robot { path: robot.path.clone(), message: what };
        let link_index = |name: &str| {
            link_names.iter().position(|n| n == name).ok_or_else(|| missing(format!("no link `{name}` in the physics")))
        };
        let mut links = Vec::new();
        let mut joints = Vec::new();
        for spec in &robot.joints {
            links.push(inserted_links[link_index(&spec.child_link)?].body);
            if let Some(inserted_joints) = &inserted_joints {
                let j = joint_names
                    .iter()
                    .position(|n| *n == spec.name)
                    .and_then(|i| inserted_joints[i].joint)
                    .ok_or_else(|| missing(format!("joint `{}` is not a multibody joint", spec.name)))?;
                joints.push(j);
            }
        }
        let links: [RigidBodyHandle; NUM_JOINTS] = links.try_into().expect("six links");
        let flange = &inserted_links[link_index(FLANGE_LINK)?];
        // The flange's own shapes come first in the merged link; the end effector's after.
        let flange_shapes = robot.urdf.links.iter().find(|l| l.name == FLANGE_LINK).map_or(0, |l| l.collision.len());
        let handles = SceneHandles {
            desk,
            cuboid,
            cuboid_collider,
            links,
            end_effector: flange.body,
            flange_to_end_effector: robot.flange_to_end_effector,
            end_effector_colliders: flange.colliders.iter().skip(flange_shapes).map(|c| c.handle).collect(),
        };

        let arm = match arm_model {
            ArmModel::TorqueServo => {
                let joints: [MultibodyJointHandle; NUM_JOINTS] = joints.try_into().expect("six joints");
                // Servo motors, bounded by the description's torque limits; the
                // episode sets their references (Scene::drive_joints).
                for (spec, handle) in robot.joints.iter().zip(joints) {
                    let (mb, link_id) = multibody_joints.get_mut(handle).expect("inserted above");
                    let link = mb.link_mut(link_id).expect("inserted above");
                    link.joint
                        .data
                        .set_motor_model(JointAxis::AngX, MotorModel::AccelerationBased)
                        .set_motor_max_force(JointAxis::AngX, spec.max_torque_nm as Real);
                }
                ArmDrive::TorqueServo { joints }
            }
            ArmModel::Velocity => ArmDrive::Velocity(
                KinematicArm::new(robot, &physics_urdf, base_pose, links, config.dt_s())
                    .map_err(|message| SceneError::Robot { path: robot.path.clone(), message })?,
            ),
        };

        let integration_parameters = IntegrationParameters {
            dt: config.dt_s() as Real,
            num_solver_iterations: config.physics.solver_iterations as usize,
            num_internal_pgs_iterations: config.physics.internal_pgs_iterations as usize,
            // Recycled contact points drift inside a thin collar: see shared notes/task.md.
            contact_recycling: false,
            normalized_prediction_distance: config.physics.contact_prediction_distance_m as Real,
            // The same softness for contacts with the desk (a fixed body) as between moving bodies.
            contact_softness: contact_softness(&config.physics),
            static_contact_softness: contact_softness(&config.physics),
            ..IntegrationParameters::default()
        };

        Ok(Self {
            bodies,
            colliders,
            multibody_joints,
            handles,
            arm,
            integration_parameters,
            gravity: Vector::new(0.0, 0.0, -(scene.gravity_m_s2 as Real)),
            base_pose,
        })
    }
}

/// Inserts the robot's links as bodies without joints: the roots fixed, every
/// other link a kinematic body (moved by [`KinematicArm`]).
fn insert_kinematic_links(
    urdf_robot: UrdfRobot,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> Vec<rapier3d_urdf::UrdfLinkHandle> {
    urdf_robot
        .links
        .into_iter()
        .map(|mut link| {
            if !link.body.is_fixed() {
                link.body.set_body_type(RigidBodyType::KinematicPositionBased, false);
            }
            let body = bodies.insert(link.body);
            let colliders = link
                .colliders
                .into_iter()
                .map(|c| rapier3d_urdf::UrdfColliderHandle {
                    handle: colliders.insert_with_parent(c.collider, body, bodies),
                    visual: c.visual,
                })
                .collect();
            rapier3d_urdf::UrdfLinkHandle { body, colliders }
        })
        .collect()
}

/// The arm's shapes touch the desk and the cuboid, never each other: the
/// broad phase then never pairs two links (the multibody's self-contacts are
/// off, so such pairs only cost time).
const ARM_GROUPS: InteractionGroups =
    InteractionGroups::new(Group::GROUP_1, Group::GROUP_1.complement(), InteractionTestMode::And);

/// rapier's contact softness (a spring-damper that pushes overlapping shapes
/// apart) from `[physics]`.
fn contact_softness(physics: &PhysicsConfig) -> SpringCoefficients<Real> {
    SpringCoefficients::new(physics.contact_natural_frequency_hz as Real, physics.contact_damping_ratio as Real)
}
