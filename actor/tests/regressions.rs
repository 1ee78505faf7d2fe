//! One test per bug found while building the simulation, named after it.

mod common;

use grasp_actor::env::Environment;

/// Bug: moving the joints at reset ran rapier's forward kinematics from the
/// multibody's stored root pose, which ignores the base's placement on the
/// desk, so the whole arm jumped to the world origin.
#[test]
fn regression_reset_keeps_the_robot_on_its_base_pose() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(0);
    let scene = env.scene();
    let fk = scene.base_pose * env.kinematics().forward(&scene.joint_angles()).flange;
    let simulated = scene.flange().pose;
    assert!((fk.translation.vector - simulated.translation.vector).norm() < 2e-5);
    assert!((scene.base_pose.translation.z - config.scene.robot_base_position_m[2]).abs() < 1e-12);
}

/// Bug: rapier keeps speculative contact points a few millimetres apart, and
/// counting those made the collar "touch" the cuboid it only surrounds.
#[test]
fn regression_speculative_contacts_do_not_count_as_touching() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(0);
    env.step([0.0, 0.0]);
    let scene = env.scene();
    let collar_pairs = scene
        .world
        .narrow_phase
        .contact_pairs_with(scene.handles.cuboid_collider)
        .filter(|p| {
            let other = if p.collider1 == scene.handles.cuboid_collider { p.collider2 } else { p.collider1 };
            scene.handles.end_effector_colliders.contains(&other) && p.manifolds().iter().any(|m| !m.points.is_empty())
        })
        .count();
    assert!(collar_pairs > 0, "the collar's walls are within rapier's prediction distance of the cuboid");
    let contacts = scene.contacts(config.reward.touching_distance_m);
    assert!(!contacts.cuboid_end_effector && contacts.cuboid_desk, "{contacts:?}");
}

/// Bug: pure velocity motors (no angle reference) let the arm sag under
/// gravity by millimetres and settle off the path, since rapier's motor
/// constraint is soft; the servos now track a moving reference angle.
#[test]
fn regression_the_arm_holds_the_tool_point_against_gravity() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(0);
    let start = env.tool_point();
    for _ in 0..40 {
        env.step([0.0, 0.0]);
    }
    let drift = (env.tool_point() - start).norm();
    assert!(drift < 5e-4, "the tool point drifted {drift} m in 2 s of a zero action");
}
