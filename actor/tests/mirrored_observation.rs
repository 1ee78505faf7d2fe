//! The `robust_mirrored` observation: `robust_motion`'s entries without
//! `path_direction`, the direction-odd ones multiplied by the path's
//! direction, so that a scene and its mirror image (the path toward −s)
//! look the same to the policy, as the action already is.

mod common;

use grasp_actor::env::Environment;
use grasp_protocol::config::{Config, ObservationField, ObservationPreset, PathDirections};
use grasp_protocol::seeds::SeedSet;

fn robust(preset: ObservationPreset) -> Config {
    let mut config = Config::load(&common::repo().join("assets/config/robust.toml")).expect("robust.toml loads");
    config.observation.preset = preset;
    config
}

/// The report's scene as a drawn one, toward `directions`, without the
/// planner's start noise (which is not mirrored: the same seed offsets the
/// cuboid the same way in world x and y).
fn report_scene(preset: ObservationPreset, directions: PathDirections) -> Config {
    let mut config = robust(preset).at_fixed_scene();
    config.randomisation.as_mut().expect("robust.toml has [randomisation]").path_directions = directions;
    config.episode.cuboid_position_noise_m = 0.0;
    config.episode.cuboid_yaw_noise_deg = 0.0;
    config
}

#[test]
fn robust_mirrored_is_robust_motion_without_the_direction_and_its_odd_entries_mirrored() {
    let motion_fields = ObservationPreset::RobustMotion.fields();
    let mirrored_fields = ObservationPreset::RobustMirrored.fields();
    let kept: Vec<ObservationField> =
        motion_fields.iter().copied().filter(|f| *f != ObservationField::PathDirection).collect();
    assert_eq!(mirrored_fields, kept.as_slice());
    let odd: Vec<&str> = mirrored_fields.iter().filter(|f| f.is_direction_odd()).map(|f| f.name()).collect();
    assert_eq!(
        odd,
        [
            "cuboid_offset_y",
            "cuboid_axis_y",
            "cuboid_rel_velocity_y",
            "cuboid_rel_angular_velocity_x",
            "cuboid_rel_angular_velocity_z"
        ]
    );

    // The same episodes and actions: robust_motion's entries, each odd one
    // times the direction, bit for bit; both directions occur.
    let mut mirrored = Environment::new(&robust(ObservationPreset::RobustMirrored)).unwrap();
    let mut motion = Environment::new(&robust(ObservationPreset::RobustMotion)).unwrap();
    let mut directions = Vec::new();
    for i in 0..6 {
        let seed = SeedSet::study(9).episode_seed(i);
        mirrored.reset(seed);
        motion.reset(seed);
        let direction = motion.draw().path.direction;
        directions.push(direction);
        for step in 0..25 {
            let expected: Vec<f32> = motion_fields
                .iter()
                .zip(motion.observation())
                .filter(|(f, _)| **f != ObservationField::PathDirection)
                .map(|(f, v)| if f.is_direction_odd() { direction as f32 * v } else { *v })
                .collect();
            assert_eq!(mirrored.observation(), expected.as_slice(), "episode {i} step {step}");
            let (a, b) = (mirrored.step(common::turn_then_hold(step)), motion.step(common::turn_then_hold(step)));
            assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap(), "episode {i}");
            if a.end.is_some() {
                break;
            }
        }
    }
    assert!(directions.contains(&1.0) && directions.contains(&-1.0), "both directions drawn: {directions:?}");
}

/// The report's scene and its mirror image under the same actions, over
/// the first 0.3 s (the turn and the slide before the cuboid leaves the
/// desk; after that its contacts, and so its velocities, part ways within a
/// step): the mirrored observation agrees entry by entry up to the arm's
/// own asymmetry (its base is not mirrored), while robust_motion's odd
/// entries have opposite signs.
#[test]
fn a_scene_and_its_mirror_image_look_alike_in_robust_mirrored_only() {
    let gaps = |preset: ObservationPreset| {
        let mut plus = Environment::new(&report_scene(preset, PathDirections::Positive)).unwrap();
        let mut minus = Environment::new(&report_scene(preset, PathDirections::Negative)).unwrap();
        let seed = SeedSet::study(4).episode_seed(0);
        plus.reset(seed);
        minus.reset(seed);
        assert_eq!((plus.draw().path.direction, minus.draw().path.direction), (1.0, -1.0));
        // The largest gap of any entry, and of the odd entries.
        let (mut any, mut odd) = (0.0f32, 0.0f32);
        for step in 0..6 {
            for (k, field) in preset.fields().iter().enumerate() {
                let gap = (plus.observation()[k] - minus.observation()[k]).abs();
                if *field != ObservationField::PathDirection {
                    any = any.max(gap);
                }
                if field.is_direction_odd() {
                    odd = odd.max(gap);
                }
            }
            plus.step(common::turn_then_hold(step));
            minus.step(common::turn_then_hold(step));
        }
        (any, odd)
    };
    let (mirrored_any, _) = gaps(ObservationPreset::RobustMirrored);
    // Measured: 0.034, the turn rate (the torque servos of a joint that
    // turns the other way lag it differently), 0.018 the cuboid's sliding
    // speed; every odd entry within 0.015.
    assert!(mirrored_any < 0.05, "robust_mirrored: a scene and its mirror image differ by up to {mirrored_any}");
    let (_, motion_odd) = gaps(ObservationPreset::RobustMotion);
    assert!(motion_odd > 0.2, "robust_motion: its odd entries differ by only {motion_odd}");
}
