//! The `robust_motion` observation: `robust`'s entries unchanged, then the
//! arm's own motion (the tool's speed along the path, the end effector's
//! turn rate), which agree with how the observed tool travel and turn
//! change from step to step, and the hold timer's progress, which is the
//! value network's privileged entry of the same name, step for step.

mod common;

use grasp_actor::env::Environment;
use grasp_protocol::config::{ArmModel, Config, ObservationField, ObservationPreset};
use grasp_protocol::seeds::SeedSet;

fn robust(preset: ObservationPreset) -> Config {
    let mut config = Config::load(&common::repo().join("assets/config/robust.toml")).expect("robust.toml loads");
    config.observation.preset = preset;
    config
}

fn index(field: ObservationField) -> usize {
    ObservationPreset::RobustMotion.fields().iter().position(|f| *f == field).expect("robust_motion has the field")
}

#[test]
fn robust_motion_is_robust_then_the_arms_motion_and_the_hold_timer() {
    let fields = ObservationPreset::RobustMotion.fields();
    let robust_dim = ObservationPreset::Robust.dim();
    assert_eq!(&fields[..robust_dim], ObservationPreset::Robust.fields());
    assert_eq!(
        &fields[robust_dim..],
        [ObservationField::ToolSpeed, ObservationField::EeAngularSpeed, ObservationField::HoldProgress]
    );

    // The same episodes and actions: robust's entries bit for bit.
    let mut with = Environment::new(&robust(ObservationPreset::RobustMotion)).unwrap();
    let mut without = Environment::new(&robust(ObservationPreset::Robust)).unwrap();
    for i in 0..3 {
        let seed = SeedSet::study(9).episode_seed(i);
        assert_eq!(&with.reset(seed)[..robust_dim], without.reset(seed));
        for step in 0..30 {
            let action = [0.1, if step < 15 { 2.0 } else { -0.5 }];
            let (a, b) = (with.step(action), without.step(action));
            assert_eq!(
                serde_json::to_string(&a).unwrap(),
                serde_json::to_string(&b).unwrap(),
                "episode {i} step {step}"
            );
            assert_eq!(&with.observation()[..robust_dim], without.observation(), "episode {i} step {step}");
            if a.end.is_some() {
                break;
            }
        }
    }
}

/// Over ten steps of a steady command, the observed speeds (sampled at the
/// steps' ends) against how far the observed travel and turn moved, on the
/// velocity-driven arm, where the joints follow their speeds exactly (the
/// torque servos ripple inside a step and give way to the cuboid, so a
/// speed sampled at a step's end is not the step's mean there).
#[test]
fn the_motion_entries_agree_with_the_observed_travel_and_turn() {
    let (arm, tolerance) = (ArmModel::Velocity, 0.005);
    let mut config = robust(ObservationPreset::RobustMotion);
    config.physics.arm = arm;
    let o = config.observation.clone();
    let dt = config.physics.control_period_s;
    let mut env = Environment::new(&config).unwrap();
    let at = |obs: &[f32], f| f64::from(obs[index(f)]);
    for i in 0..4 {
        let first = env.reset(SeedSet::study(13).episode_seed(i)).to_vec();
        assert_eq!(first[index(ObservationField::ToolSpeed)], 0.0, "{arm:?} episode {i}: the arm starts at rest");
        assert_eq!(first[index(ObservationField::EeAngularSpeed)], 0.0, "{arm:?} episode {i}: at rest");
        let mut seen = vec![first];
        for _ in 0..12 {
            env.step([0.05, 1.0]);
            seen.push(env.observation().to_vec());
        }
        let span_s = 10.0 * dt;
        let moved = |f| (at(&seen[12], f) - at(&seen[2], f)) / span_s;
        let mean = |f| seen[3..=12].iter().map(|obs| at(obs, f)).sum::<f64>() / 10.0;
        let travel_m_s = moved(ObservationField::ToolY) * o.y_scale_m;
        let turn_rad_s = moved(ObservationField::EeAngle) * o.angle_scale_rad;
        let speed_m_s = mean(ObservationField::ToolSpeed) * o.velocity_scale_m_s;
        let rate_rad_s = mean(ObservationField::EeAngularSpeed) * o.angular_velocity_scale_rad_s;
        assert!(
            (travel_m_s - speed_m_s).abs() <= tolerance * travel_m_s.abs(),
            "{arm:?} episode {i}: the tool travelled {travel_m_s} m/s, tool_speed says {speed_m_s} m/s"
        );
        assert!(
            (turn_rad_s - rate_rad_s).abs() <= tolerance * turn_rad_s.abs(),
            "{arm:?} episode {i}: the collar turned {turn_rad_s} rad/s, ee_angular_speed says {rate_rad_s} rad/s"
        );
        assert!(
            travel_m_s > 0.02 && turn_rad_s > 0.3,
            "{arm:?} episode {i}: the arm moved ({travel_m_s} m/s, {turn_rad_s} rad/s)"
        );
    }
}

#[test]
fn the_observed_hold_timer_is_the_critics_privileged_one() {
    let config = robust(ObservationPreset::RobustMotion);
    let mut env = Environment::new(&config).unwrap();
    let scripted = &config.scripted;
    let mut held = 0;
    for i in 0..6 {
        env.reset(SeedSet::study(7).episode_seed(i));
        let mut turned = 0.0;
        loop {
            // The scripted turn (assets/config/robust.toml's [scripted]): it picks most draws.
            let omega = if turned < scripted.turn_angle_rad { scripted.angular_speed_rad_s } else { 0.0 };
            turned += omega * config.physics.control_period_s;
            let outcome = env.step([scripted.tool_speed_y_m_s, omega]);
            let observed = env.observation()[index(ObservationField::HoldProgress)];
            assert_eq!(observed, env.privileged()[3], "episode {i}");
            held += usize::from(observed > 0.0 && observed < 1.0);
            if outcome.end.is_some() {
                break;
            }
        }
    }
    assert!(held > 0, "no step of six scripted episodes was inside a hold");
}
