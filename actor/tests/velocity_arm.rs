//! The velocity-driven arm (`physics.arm = "velocity"`): the joints follow
//! the commanded speeds exactly, the links sit where forward kinematics puts
//! them, the cuboid cannot push them, and the torques the motion needs carry
//! the cuboid's weight. (`torque_servo`, the default, keeps every episode bit
//! for bit: `fixed_scene.rs`'s pinned hashes.)

mod common;

use grasp_actor::env::{Environment, EpisodeEnd};
use grasp_actor::policy::Policy;
use grasp_actor::policy::ScriptedPolicy;
use grasp_actor::robot::Kinematics;
use grasp_actor::scene::{Scene, SceneTemplate, ServoGains};
use grasp_protocol::config::{ArmModel, Config};

fn velocity(mut config: Config) -> Config {
    config.physics.arm = ArmModel::Velocity;
    config
}

#[test]
fn the_joints_follow_the_commanded_speeds_and_the_links_their_kinematics() {
    let config = velocity(common::fast_config());
    let robot = common::robot();
    let template = SceneTemplate::build(&config, &robot).unwrap();
    let mut scene = Scene::from_template(&template);
    let q0 = [0.2, -1.2, 1.5, -1.9, -1.5, 0.3];
    scene.set_joint_angles(&q0);
    let qd = [0.3, -0.2, 0.25, 0.5, -0.4, 2.5];
    let dt = config.dt_s();
    let unused = ServoGains { stiffness_per_s2: 0.0, damping_per_s: 0.0 };
    let steps = 24;
    for _ in 0..steps {
        scene.drive_joints(&q0, &qd, &unused);
        scene.step();
    }
    let kinematics = Kinematics::new(&robot);
    let q = scene.joint_angles();
    for i in 0..6 {
        let want = q0[i] + qd[i] * dt * steps as f64;
        assert!((q[i] - want).abs() < 1e-12, "joint {i}: {} against {want}", q[i]);
        assert!((scene.joint_velocities()[i] - qd[i]).abs() < 1e-9, "joint {i}'s speed");
    }
    let flange = scene.base_pose * kinematics.forward(&q).flange;
    let body = scene.flange().pose;
    assert!((flange.translation.vector - body.translation.vector).norm() < 1e-5, "{flange} against {body}");
    assert!(flange.rotation.angle_to(&body.rotation) < 1e-5);
    // rapier moves a kinematic body at the speed its poses imply.
    let w = scene.flange().angular_velocity_rad_s.norm();
    assert!(w > 1.0, "the flange turns with its joints: {w} rad/s");
}

/// Runs the scripted controller on the report's scene; the scene at the
/// episode's end and how it ended.
fn scripted_episode(config: &Config) -> (Environment, Option<EpisodeEnd>) {
    let mut env = Environment::new(config).unwrap();
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    env.reset(1);
    policy.reset(1);
    loop {
        let out = env.step(policy.act(env.observation()));
        if out.end.is_some() {
            return (env, out.end);
        }
    }
}

#[test]
fn the_scripted_pick_holds_and_the_motors_carry_the_cuboids_weight() {
    let config = velocity(common::fast_config());
    let (env, end) = scripted_episode(&config);
    assert_eq!(end, Some(EpisodeEnd::Success), "the scripted controller picks the report's scene on the velocity arm");
    let scene = env.scene();
    // At success the cuboid has lain still in the collar for the hold: the
    // contact forces on the arm carry its weight, straight down.
    let weight_n = config.scene.cuboid_mass_kg * config.scene.gravity_m_s2;
    let total: nalgebra::Vector3<f64> = scene.cuboid_forces_on_arm().iter().map(|(_, _, f)| f).sum();
    assert!(
        (total.z + weight_n).abs() < 0.02 * weight_n,
        "forces on the arm {:?} against a weight of {weight_n} N",
        total.as_slice()
    );
    assert!(total.xy().norm() < 0.1 * weight_n, "{:?}", total.as_slice());
    let torques = scene.needed_torques_nm().expect("the velocity arm reports its torques");
    let limits = scene.motor_torque_limits_nm();
    assert!(torques[1].abs() > 10.0 && torques[1].abs() < limits[1], "the shoulder carries the arm: {torques:?}");
}

#[test]
fn the_torque_servos_report_no_needed_torques() {
    let config = common::fast_config();
    assert_eq!(config.physics.arm, ArmModel::TorqueServo, "the presets keep the torque servos");
    let env = Environment::new(&config).unwrap();
    assert_eq!(env.scene().needed_torques_nm(), None);
}

/// The scripted pick on the report's scene, through `evaluate_observed`
/// with a [`PathErrorGatherer`]: (RMS, largest) distance of the tool point
/// from the planned path (m).
fn tool_path_error(config: &Config) -> (f64, f64) {
    use grasp_actor::eval::{evaluate_observed, PathErrorGatherer};
    use grasp_protocol::evaluation::EvaluationRequest;
    use grasp_protocol::seeds::SeedSet;
    let mut env = Environment::new(config).unwrap();
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    let mut gatherer = PathErrorGatherer::default();
    let request = EvaluationRequest::first(SeedSet::study(7), 2);
    let totals = evaluate_observed(&mut env, &mut policy, &request, &mut [&mut gatherer]).unwrap();
    assert_eq!(totals.successes(), 2, "the scripted pick succeeds on the report's scene");
    assert!(gatherer.steps > 0);
    (gatherer.rms_m().unwrap(), gatherer.max_m)
}

#[test]
fn the_tool_stays_on_the_path_within_a_millimetre_and_closer_on_the_velocity_arm() {
    // Measured at 42cbe03 (20 episodes, seed 7): RMS 0.127 mm on the
    // servos, 0.053 mm on the velocity arm, which follows the commanded
    // speeds exactly.
    let servo = tool_path_error(&common::fast_config());
    let exact = tool_path_error(&velocity(common::fast_config()));
    assert!(servo.0 < 1e-3 && servo.1 < 2e-3, "servos: {servo:?}");
    assert!(exact.0 < 1e-3 && exact.1 < 2e-3, "velocity arm: {exact:?}");
    assert!(exact.0 < servo.0, "the velocity arm follows the path closer: {exact:?} against {servo:?}");
}
