//! Shared by the actor's tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use grasp_actor::env::{Environment, EpisodeEnd};
use grasp_actor::policy::Policy;
use grasp_protocol::config::Config;

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_owned()
}

/// `assets/config/report.toml`, loaded.
pub fn report_config() -> Config {
    Config::load(&repo().join("assets/config/report.toml")).expect("report.toml loads")
}

/// `assets/config/fast.toml`, loaded.
pub fn fast_config() -> Config {
    Config::load(&repo().join("assets/config/fast.toml")).expect("fast.toml loads")
}

/// `assets/config/robust.toml`, loaded.
pub fn robust_config() -> Config {
    Config::load(&repo().join("assets/config/robust.toml")).expect("robust.toml loads")
}

/// The arm with the presets' collar (`assets/urdf/ur10.urdf` + `collar_58mm.urdf`).
pub fn robot() -> grasp_actor::robot::RobotDescription {
    let urdf = repo().join("assets/urdf");
    grasp_actor::robot::RobotDescription::load(&urdf.join("ur10.urdf"), &urdf.join("collar_58mm.urdf"))
        .expect("the robot description loads")
}

/// Universal Robots' standard DH table for the UR-10 (a, d, alpha; joints 1-6),
/// written here independently of the URDF (shared/notes/ur10.md, from
/// Universal Robots' "DH parameters for calculations of kinematics and dynamics").
pub const DH_A: [f64; 6] = [0.0, -0.612, -0.5723, 0.0, 0.0, 0.0];
/// The DH table's d_i (m).
pub const DH_D: [f64; 6] = [0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922];
/// The DH table's alpha_i (rad).
pub const DH_ALPHA: [f64; 6] =
    [std::f64::consts::FRAC_PI_2, 0.0, 0.0, std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, 0.0];

/// One whole episode of `policy` from `seed`, measuring the cuboid's contact
/// penetration after every physics step: how it ended and the deepest
/// penetration (m).
pub fn episode_with_deepest_penetration(
    env: &mut Environment,
    policy: &mut dyn Policy,
    seed: u64,
) -> (EpisodeEnd, f64) {
    env.reset(seed);
    policy.reset(seed);
    env.scene_mut().watch_penetration();
    loop {
        let out = env.step(policy.act(env.observation()));
        if let Some(end) = out.end {
            let deepest = env.scene().deepest_watched_penetration_m().expect("watched since the reset");
            return (end, deepest);
        }
    }
}

/// An action schedule of the scripted kind, (v_y m/s, ω rad/s) at control
/// step `step`: turn while moving up the path for 12 steps, then hold.
pub fn turn_then_hold(step: usize) -> [f64; 2] {
    if step < 12 {
        [0.1, 2.0]
    } else {
        [0.0, 0.0]
    }
}
