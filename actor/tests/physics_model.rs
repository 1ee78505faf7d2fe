//! The size of the physics model: what rapier is given to simulate every
//! step, which is what `physics_step_us` pays for.

mod common;

use grasp_actor::env::Environment;
use grasp_actor::policy::{Policy, ScriptedPolicy};

#[test]
fn the_physics_has_one_body_per_degree_of_freedom_plus_the_cuboid() {
    let config = common::fast_config();
    let env = Environment::new(&config).unwrap();
    let world = &env.scene().world;
    // The base (the multibody's fixed root), six arm links (the flange
    // carrying the collar and the tool point) and the cuboid; the desk is a
    // collider without a body.
    assert_eq!(
        world.bodies.len(),
        1 + 6 + 1,
        "the end effector must be merged into the flange, and no massless link may become a body"
    );
    assert_eq!(world.multibody_joints.multibodies().count(), 1);
    let multibody = world.multibody_joints.multibodies().next().unwrap();
    assert_eq!(multibody.num_links(), 7);
    assert_eq!(multibody.ndofs(), 6);
}

#[test]
fn no_two_arm_links_are_ever_paired_for_contacts() {
    let config = common::fast_config();
    let mut env = Environment::new(&config).unwrap();
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    env.reset(3);
    policy.reset(3);
    let arm = env.scene().handles.links.map(Some);
    let base = env.scene().world.multibody_joints.multibodies().next().unwrap().link(0).unwrap().rigid_body_handle();
    let is_arm = |env: &Environment, collider| {
        let parent = env.scene().world.colliders.get(collider).and_then(|c| c.parent());
        parent == Some(base) || arm.contains(&parent)
    };
    for _ in 0..30 {
        env.step(policy.act(env.observation()));
        let pairs: Vec<_> = env.scene().world.narrow_phase.contact_pairs().collect();
        assert!(!pairs.is_empty(), "the cuboid touches something");
        for pair in pairs {
            assert!(
                !(is_arm(&env, pair.collider1) && is_arm(&env, pair.collider2)),
                "two arm links share a contact pair: the arm's collision groups let them meet"
            );
        }
    }
}
