//! The presets that are copies of another with a few keys changed: the copy
//! is kept by this test, so that a change to the original cannot leave it
//! behind.

use std::path::Path;

use grasp_protocol::config::{Config, ObservationPreset};

fn preset(name: &str) -> Config {
    Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config").join(name)).unwrap()
}

/// robust_rtde.toml is robust.toml with the robot's control loop drawn
/// (the delay, the observation noise, speedj's acceleration bound), and
/// nothing else but what its committed policy was trained with and
/// robust.toml has since changed: the observation preset `robust`, where
/// robust.toml observes the arm's motion and the hold timer with the path's
/// direction mirrored out (`robust_mirrored`), and no training episodes at
/// the nominal scene, where robust.toml trains a quarter of them there.
#[test]
fn robust_rtde_is_robust_with_the_control_loop_drawn_and_nothing_else() {
    let robust = preset("robust.toml");
    let mut rtde = preset("robust_rtde.toml");
    let base = robust.randomisation.as_ref().expect("robust.toml draws its scenes");
    let r = rtde.randomisation.as_mut().expect("robust_rtde.toml draws its scenes");
    for (key, range) in [
        ("action_delay_s", r.action_delay_s),
        ("observation_noise_std", r.observation_noise_std),
        ("joint_acceleration_limit_rad_s2", r.joint_acceleration_limit_rad_s2),
    ] {
        assert!(range[0] < range[1], "robust_rtde.toml's randomisation.{key} = {range:?} draws nothing");
    }
    r.action_delay_s = base.action_delay_s;
    r.observation_noise_std = base.observation_noise_std;
    r.joint_acceleration_limit_rad_s2 = base.joint_acceleration_limit_rad_s2;
    assert_eq!(rtde.observation.preset, ObservationPreset::Robust, "robust_rtde.toml's policy observes `robust`");
    assert_eq!(robust.observation.preset, ObservationPreset::RobustMirrored);
    rtde.observation.preset = robust.observation.preset;
    assert_eq!(r.training_nominal_scene_share, 0.0, "robust_rtde.toml's policy trained without the nominal share");
    assert_eq!(base.training_nominal_scene_share, 0.25);
    r.training_nominal_scene_share = base.training_nominal_scene_share;
    assert_eq!(rtde, robust, "robust_rtde.toml differs from robust.toml beyond the control loop's ranges");
}
