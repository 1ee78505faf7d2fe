//! Whole episodes: success, falls, truncation, determinism, physics
//! blow-ups, bad actions, torque limits and path tracking.

mod common;

use grasp_actor::env::{Environment, EpisodeEnd, StepOutcome};
use grasp_actor::eval::evaluate;
use grasp_actor::policy::{Policy, RandomPolicy, ScriptedPolicy, ZeroPolicy};
use grasp_protocol::evaluation::EvaluationRequest;
use grasp_protocol::seeds::SeedSet;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn run_episode(env: &mut Environment, policy: &mut dyn Policy, seed: u64) -> Vec<StepOutcome> {
    env.reset(seed);
    policy.reset(seed);
    let mut steps = Vec::new();
    loop {
        let out = env.step(policy.act(env.observation()));
        let end = out.end.is_some();
        steps.push(out);
        if end {
            return steps;
        }
    }
}

#[test]
fn the_scripted_policy_picks_the_cuboid_and_tracks_the_path() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    env.reset(11);
    policy.reset(11);
    let mut squared = Vec::new();
    let mut hold_progress = vec![env.privileged()[3]];
    let end = loop {
        let out = env.step(policy.act(env.observation()));
        squared.push(env.path().distance_m(&env.tool_point()).powi(2));
        hold_progress.push(env.privileged()[3]);
        if let Some(end) = out.end {
            assert!(out.terminal && !out.truncated);
            break end;
        }
    };
    assert_eq!(end, EpisodeEnd::Success);
    // The critic's hold timer: 0 at the start, full at the success.
    assert_eq!((hold_progress[0], *hold_progress.last().unwrap()), (0.0, 1.0), "{hold_progress:?}");
    assert!(hold_progress.iter().any(|&p| p > 0.0 && p < 1.0), "{hold_progress:?}");
    let rms = (squared.iter().sum::<f64>() / squared.len() as f64).sqrt();
    println!("RMS distance of the tool point from the path: {:.3} mm", rms * 1e3);
    assert!(rms < 0.002, "RMS distance of the tool point from the path: {rms} m");
    let status = env.status();
    assert!(status.horizontal && status.on_end_effector && !status.touching_desk);
    assert!(env.scene().cuboid().pose.translation.z > config.scene.desk_top_height_m + 0.1);
}

#[test]
fn success_rates_of_the_three_baseline_policies() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    let (vmax, wmax) = (config.control.max_tool_speed_y_m_s, config.control.max_angular_speed_rad_s);
    let scripted = evaluate(
        &mut env,
        &mut ScriptedPolicy::new(&config.scripted, 0.05),
        &EvaluationRequest::first(SeedSet::study(1), 20),
        None,
    )
    .unwrap();
    assert!(scripted.success_rate() >= 0.8, "scripted: {scripted:?}");
    let zero = evaluate(&mut env, &mut ZeroPolicy, &EvaluationRequest::first(SeedSet::study(1), 5), None).unwrap();
    assert_eq!(zero.successes(), 0, "zero: {zero:?}");
    assert_eq!(zero.ends.time_limit, 5, "doing nothing runs into the time limit: {zero:?}");
    let random =
        evaluate(&mut env, &mut RandomPolicy::new(vmax, wmax), &EvaluationRequest::first(SeedSet::study(1), 10), None)
            .unwrap();
    assert!(random.success_rate() <= 0.2, "random: {random:?}");
}

#[test]
fn the_time_limit_truncates_and_is_not_terminal() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    let steps = run_episode(&mut env, &mut ZeroPolicy, 3);
    let last = steps.last().unwrap();
    assert_eq!(last.end, Some(EpisodeEnd::TimeLimit));
    assert!(last.truncated && !last.terminal);
    let expected = (config.episode.time_limit_s / config.physics.control_period_s).round() as usize;
    assert_eq!(steps.len(), expected);
    assert!(steps[..steps.len() - 1].iter().all(|s| !s.truncated && !s.terminal && s.end.is_none()));
    // The cuboid never moved onto the end effector: every step cost exactly one.
    assert!(steps.iter().all(|s| s.reward == config.reward.every_step));
}

#[test]
fn knocking_the_cuboid_over_is_a_fall() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(5);
    // Lay the cuboid flat on the desk, away from the collar.
    let lying = Isometry3::from_parts(
        Translation3::new(0.7, -0.2, config.scene.desk_top_height_m + 0.025),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    env.scene_mut().place_cuboid(&lying);
    let out = env.step([0.0, 0.0]);
    assert_eq!(out.end, Some(EpisodeEnd::Fell));
    assert!(out.terminal && !out.truncated);
    assert_eq!(out.reward, config.reward.every_step + config.reward.fall);
}

#[test]
fn the_same_seed_gives_the_same_episode_bit_for_bit() {
    let config = common::report_config();
    let mut a = Environment::new(&config).unwrap();
    let mut b = Environment::new(&config).unwrap();
    let (vmax, wmax) = (config.control.max_tool_speed_y_m_s, config.control.max_angular_speed_rad_s);
    for seed in [SeedSet::study(9).episode_seed(0), SeedSet::study(9).episode_seed(1)] {
        let run = |env: &mut Environment| {
            let mut p = RandomPolicy::new(vmax, wmax);
            let steps = run_episode(env, &mut p, seed);
            (serde_json::to_string(&steps).unwrap(), env.scene().cuboid().pose, env.scene().joint_angles())
        };
        let first = run(&mut a);
        // Run something else in between on `a` to show no state leaks across resets.
        run_episode(&mut a, &mut ZeroPolicy, 77);
        let second = run(&mut a);
        let other = run(&mut b);
        assert_eq!(first, second, "the same environment repeats the episode");
        assert_eq!(first, other, "another environment gives the same episode");
    }
    // Different seeds give different starts.
    a.reset(1);
    let p1 = a.scene().cuboid().pose;
    a.reset(2);
    assert_ne!(p1, a.scene().cuboid().pose);
}

#[test]
fn a_physics_blow_up_ends_the_episode_as_a_failure_without_a_panic() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(1);
    let cuboid = env.scene().handles.cuboid;
    env.scene_mut().world.bodies[cuboid].set_linvel(rapier3d::prelude::Vector::new(f32::NAN, 0.0, 0.0), true);
    let out = env.step([0.0, 0.0]);
    assert!(matches!(out.end, Some(EpisodeEnd::PhysicsBlowUp { .. })), "{:?}", out.end);
    assert!(out.terminal);
    // The environment is usable again after a reset.
    env.reset(2);
    assert!(env.step([0.0, 0.0]).end.is_none());
}

#[test]
fn a_non_finite_action_aborts_the_episode() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(1);
    let out = env.step([f64::NAN, 0.0]);
    assert_eq!(out.end, Some(EpisodeEnd::InvalidAction));
    assert!(out.truncated && !out.terminal);
}

#[test]
fn actions_are_clipped_to_the_configured_limits() {
    let config = common::report_config();
    let mut env = Environment::new(&config).unwrap();
    env.reset(1);
    let out = env.step([10.0, -10.0]);
    assert_eq!(out.info.action.v_y_m_s, config.control.max_tool_speed_y_m_s);
    assert_eq!(out.info.action.omega_rad_s, -config.control.max_angular_speed_rad_s);
}

#[test]
fn joint_motors_are_bounded_by_the_urdf_torque_limits() {
    let config = common::report_config();
    let env = Environment::new(&config).unwrap();
    let limits = env.scene().motor_torque_limits_nm();
    assert_eq!(limits, [330.0, 330.0, 150.0, 56.0, 56.0, 56.0]);
}

#[test]
fn a_joint_whose_torque_limit_is_below_gravity_cannot_hold_the_arm() {
    // With the shoulder-lift motor limited to 5 N·m (gravity needs far more),
    // the arm sinks under its own weight; with the UR-10's 330 N·m it holds.
    // This shows rapier enforces the limit rather than moving the links freely.
    let dir = tempfile::tempdir().unwrap();
    let urdf = std::fs::read_to_string(common::repo().join("assets/urdf/ur10.urdf")).unwrap();
    // The second `effort="330"` is the shoulder-lift joint's.
    let at = urdf.match_indices("effort=\"330\"").nth(1).expect("two 330 N·m joints").0;
    let weak = format!("{}effort=\"5\"{}", &urdf[..at], &urdf[at + "effort=\"330\"".len()..]);
    let weak_path = dir.path().join("weak.urdf");
    std::fs::write(&weak_path, weak).unwrap();

    let sag_after_one_second = |urdf: &std::path::Path| {
        let mut config = common::report_config();
        config.scene.robot_urdf = urdf.to_owned();
        let mut env = Environment::new(&config).unwrap();
        env.reset(1);
        let start = env.tool_point();
        for _ in 0..20 {
            env.step([0.0, 0.0]);
        }
        (start - env.tool_point()).norm()
    };
    let strong = sag_after_one_second(&common::repo().join("assets/urdf/ur10.urdf"));
    let weak = sag_after_one_second(&weak_path);
    assert!(strong < 0.001, "with the UR-10's limits the tool point moved {strong} m");
    assert!(weak > 0.05, "with a 5 N·m shoulder the tool point moved only {weak} m");
}
