//! The `robust_history` observation: `robust_mirrored`'s entries, then the
//! cuboid's relative velocity and angular velocity and the end effector's
//! turn rate as they were observed one control step earlier.

mod common;

use grasp_actor::env::Environment;
use grasp_protocol::config::{Config, ObservationField, ObservationPreset};
use grasp_protocol::seeds::SeedSet;

fn robust(preset: ObservationPreset, noise_std: f64) -> Config {
    let mut config = Config::load(&common::repo().join("assets/config/robust.toml")).expect("robust.toml loads");
    config.observation.preset = preset;
    config.observation.noise_std = noise_std;
    // [randomisation]'s control loop draws the noise in place of the key above.
    let r = config.randomisation.as_mut().expect("robust.toml has [randomisation]");
    r.observation_noise_std = [noise_std, noise_std];
    config
}

/// Where each repeated entry's base sits in `robust_history`.
fn repeated() -> Vec<(usize, usize)> {
    let fields = ObservationPreset::RobustHistory.fields();
    let index = |f: ObservationField| fields.iter().position(|g| *g == f).unwrap();
    fields.iter().enumerate().filter_map(|(i, f)| f.previous_of().map(|base| (i, index(base)))).collect()
}

#[test]
fn robust_history_is_robust_mirrored_then_the_previous_steps_entries() {
    let mirrored_fields = ObservationPreset::RobustMirrored.fields();
    let history_fields = ObservationPreset::RobustHistory.fields();
    assert_eq!(&history_fields[..mirrored_fields.len()], mirrored_fields);
    let names: Vec<&str> = history_fields[mirrored_fields.len()..].iter().map(|f| f.name()).collect();
    assert_eq!(
        names,
        [
            "previous_cuboid_rel_velocity_x",
            "previous_cuboid_rel_velocity_y",
            "previous_cuboid_rel_velocity_z",
            "previous_cuboid_rel_angular_velocity_x",
            "previous_cuboid_rel_angular_velocity_y",
            "previous_cuboid_rel_angular_velocity_z",
            "previous_ee_angular_speed",
        ]
    );
    assert_eq!(repeated().len(), names.len());
}

/// With and without noise: the present entries are `robust_mirrored`'s bit
/// for bit (the same episodes, the same noise), and each repeated entry is
/// its base as observed one step earlier (at a start, as observed now).
#[test]
fn each_repeated_entry_is_its_base_one_control_step_earlier() {
    let pairs = repeated();
    for noise_std in [0.0, 0.05] {
        let mut history = Environment::new(&robust(ObservationPreset::RobustHistory, noise_std)).unwrap();
        let mut mirrored = Environment::new(&robust(ObservationPreset::RobustMirrored, noise_std)).unwrap();
        let present = ObservationPreset::RobustMirrored.dim();
        let mut changed = 0;
        for i in 0..4 {
            let seed = SeedSet::study(9).episode_seed(i);
            history.reset(seed);
            mirrored.reset(seed);
            let mut previous = history.observation().to_vec();
            for (r, b) in &pairs {
                assert_eq!(previous[*r], previous[*b], "noise {noise_std}, episode {i}: at the start, the entry now");
            }
            for step in 0..25 {
                let (a, b) = (history.step(common::turn_then_hold(step)), mirrored.step(common::turn_then_hold(step)));
                assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap(), "episode {i}");
                let now = history.observation().to_vec();
                assert_eq!(&now[..present], mirrored.observation(), "noise {noise_std}, episode {i} step {step}");
                for (r, b) in &pairs {
                    assert_eq!(now[*r], previous[*b], "noise {noise_std}, episode {i} step {step}: entry {r}");
                    changed += usize::from(now[*r] != now[*b]);
                }
                previous = now;
                if a.end.is_some() {
                    break;
                }
            }
        }
        // A test that could not tell a repeat from a copy of the present would pass with 0.
        assert!(changed > 100, "noise {noise_std}: the repeated entries differ from the present ones ({changed})");
    }
}
