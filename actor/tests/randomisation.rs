//! The robust preset's per-episode draws: reproducible from the episode
//! seed, inside their ranges, applied to the physics, and reaching the
//! observation in the documented order; ranges the robot cannot serve are
//! refused before any episode runs, naming the key; a drawn start inside
//! the ranges that the arm cannot serve is drawn again (counted), never a
//! crash (100,000 starts over robust.toml's ranges).

mod common;

use grasp_actor::env::{EnvError, Environment};
use grasp_protocol::config::{Config, ObservationField, ObservationPreset, PathDirections};
use grasp_protocol::seeds::SeedSet;

fn robust() -> Config {
    Config::load(&common::repo().join("assets/config/robust.toml")).expect("robust.toml loads")
}

fn within(value: f64, [lo, hi]: [f64; 2], what: &str) {
    assert!((lo..=hi).contains(&value), "{what} = {value} is outside [{lo}, {hi}]");
}

#[test]
fn every_draw_comes_from_its_seed_alone_and_gives_the_same_episode() {
    let config = robust();
    let mut a = Environment::new(&config).unwrap();
    let mut b = Environment::new(&config).unwrap();
    let seeds = SeedSet::study(5);
    for i in 0..4 {
        let seed = seeds.episode_seed(i);
        a.reset(seed);
        // b runs another episode first: nothing may carry over.
        b.reset(seeds.episode_seed(i + 100));
        b.step([0.1, 1.0]);
        b.reset(seed);
        assert_eq!(a.draw(), b.draw(), "episode {i}");
        assert_eq!(a.observation(), b.observation(), "episode {i}");
        for _ in 0..10 {
            let (oa, ob) = (a.step([0.1, 2.0]), b.step([0.1, 2.0]));
            assert_eq!(serde_json::to_string(&oa).unwrap(), serde_json::to_string(&ob).unwrap());
            assert_eq!(a.observation(), b.observation());
        }
    }
}

#[test]
fn draws_stay_in_their_ranges_and_reach_the_physics() {
    let config = robust();
    let r = config.randomisation.clone().expect("robust.toml has [randomisation]");
    let mut env = Environment::new(&config).unwrap();
    let seeds = SeedSet::study(11);
    let (mut positive, mut negative) = (0, 0);
    for i in 0..200 {
        env.reset(seeds.episode_seed(i));
        let d = env.draw().clone();
        assert!(d.randomised);
        within(d.end_effector_friction, r.end_effector_friction, "end_effector_friction");
        within(d.desk_friction, r.desk_friction, "desk_friction");
        within(d.cuboid_size_m[0], r.cuboid_side_m, "side");
        assert_eq!(d.cuboid_size_m[0], d.cuboid_size_m[1], "a square cross-section");
        within(d.cuboid_size_m[2], r.cuboid_length_m, "length");
        within(d.cuboid_mass_kg, r.cuboid_mass_kg, "mass");
        within(d.path.curvature_per_m, r.path_curvature_per_m, "curvature");
        within(d.path.yaw_rad.to_degrees(), r.start_yaw_deg, "yaw");
        let nominal = config.path.vertex_y_m();
        within(d.path.vertex_m[0] - config.path.plane_x_m, r.start_offset_x_m, "x offset");
        within(d.path.vertex_m[1] - nominal, r.start_offset_y_m, "y offset");
        // The vertex is the standing cuboid's centre: z follows the length.
        let centre_z = config.scene.desk_top_height_m + 0.5 * d.cuboid_size_m[2];
        assert!((d.path.vertex_m[2] - centre_z).abs() < 1e-12);
        if d.path.direction > 0.0 {
            positive += 1
        } else {
            negative += 1
        }
        // The physics holds the drawn cuboid where the draw puts it.
        let (mass, half) = env.scene().cuboid_mass_and_half_extents();
        assert!((mass - d.cuboid_mass_kg).abs() < 1e-4 * d.cuboid_mass_kg, "mass {mass} vs {}", d.cuboid_mass_kg);
        for (k, (h, edge)) in half.iter().zip(d.cuboid_size_m).enumerate() {
            assert!((2.0 * h - edge).abs() < 1e-6, "edge {k}: {} vs {edge}", 2.0 * h);
        }
        let c = env.scene().cuboid().pose.translation;
        assert!((c.x - d.path.vertex_m[0] - d.cuboid_offset_m[0]).abs() < 1e-6);
        assert!((c.y - d.path.vertex_m[1] - d.cuboid_offset_m[1]).abs() < 1e-6);
        // The collar starts centred on the planned cuboid.
        let tool = env.tool_point();
        let vertex = nalgebra::Point3::from(d.path.vertex_m);
        assert!((tool - vertex).norm() < 2e-3, "the tool point starts {} m from the vertex", (tool - vertex).norm());
    }
    assert_eq!(r.path_directions, PathDirections::Either);
    assert!(positive > 60 && negative > 60, "both directions are drawn: {positive} / {negative}");
}

/// The documented order (the observation table of docs/simulation.md): entry i of
/// an observation is its preset's `fields()[i]` (`full`'s sixteen first),
/// and the path's parameters and the cuboid's nominal size sit there,
/// scaled as documented, in every preset that observes the scene
/// (robust.toml's among them); `robust_mirrored` leaves the direction out.
#[test]
fn the_path_parameters_reach_the_observation_in_the_documented_order() {
    let scene_presets = [
        ObservationPreset::Robust,
        ObservationPreset::RobustMotion,
        ObservationPreset::RobustMirrored,
        ObservationPreset::RobustHistory,
    ];
    assert!(scene_presets.contains(&robust().observation.preset), "robust.toml observes the scene");
    for preset in scene_presets {
        let mut config = robust();
        config.observation.preset = preset;
        let o = &config.observation;
        let mut env = Environment::new(&config).unwrap();
        let fields = preset.fields();
        assert_eq!(&fields[..ObservationPreset::Full.dim()], ObservationPreset::Full.fields(), "{preset:?}");
        let kept: Vec<ObservationField> =
            ObservationPreset::Robust.fields().iter().copied().filter(|f| fields.contains(f)).collect();
        assert_eq!(&fields[..kept.len()], kept.as_slice(), "{preset:?}: robust's entries first");
        assert_eq!(fields.contains(&ObservationField::PathDirection), !preset.mirrors_direction(), "{preset:?}");
        assert_eq!(env.observation().len(), fields.len());
        let index = |f: ObservationField| fields.iter().position(|g| *g == f);
        for i in 0..20 {
            let obs = env.reset(SeedSet::study(3).episode_seed(i)).to_vec();
            let d = env.draw();
            let expect = [
                (ObservationField::PathCurvature, d.path.curvature_per_m),
                (ObservationField::PathDirection, d.path.direction),
                (ObservationField::PathYaw, d.path.yaw_rad / o.angle_scale_rad),
                (ObservationField::PathVertexOffsetX, (d.path.vertex_m[0] - config.path.plane_x_m) / o.offset_scale_m),
                (
                    ObservationField::PathVertexOffsetY,
                    (d.path.vertex_m[1] - config.path.vertex_y_m()) / o.offset_scale_m,
                ),
                (ObservationField::CuboidSide, d.cuboid_size_m[0] / o.offset_scale_m),
                (ObservationField::CuboidLength, d.cuboid_size_m[2] / o.offset_scale_m),
            ];
            for (field, value) in expect {
                let Some(k) = index(field) else { continue };
                let got = f64::from(obs[k]);
                assert!(
                    (got - value).abs() < 1e-6,
                    "{preset:?} episode {i}: {} is {got}, the draw gives {value}",
                    field.name()
                );
            }
            // The documented order: the scene's entries follow full's sixteen.
            assert_eq!(index(ObservationField::PathCurvature), Some(ObservationPreset::Full.dim()));
        }
    }
}

#[test]
fn ranges_the_robot_cannot_serve_are_refused_naming_the_key() {
    let refused = |edit: &dyn Fn(&mut Config), key: &str, says: &str| {
        let mut config = robust();
        edit(&mut config);
        let Err(EnvError::Range(e)) = Environment::new(&config) else { panic!("{key}: the ranges were accepted") };
        let message = e.to_string();
        assert!(message.contains(key) && message.contains(says), "{message}");
    };
    // Wider than the 68 mm collar leaves with 4 mm per side.
    refused(
        &|c| c.randomisation.as_mut().unwrap().cuboid_side_m = [0.04, 0.065],
        "randomisation.cuboid_side_m",
        "clearance",
    );
    // So thin that levelling it takes more than the collar may turn.
    refused(
        &|c| c.randomisation.as_mut().unwrap().cuboid_side_m = [0.005, 0.06],
        "randomisation.cuboid_side_m",
        "ee_angle_max_rad",
    );
    // A start out of the arm's reach.
    refused(
        &|c| c.randomisation.as_mut().unwrap().start_offset_x_m = [-0.03, 0.45],
        "randomisation.start_offset_x_m",
        "reach",
    );
    // The 58 mm collar cannot hold the robust preset's 60 mm cuboids.
    refused(
        &|c| c.scene.end_effector_urdf = common::repo().join("assets/urdf/collar_58mm.urdf"),
        "randomisation.cuboid_side_m",
        "collar_58mm.urdf",
    );
}

/// Regression (reset panicked on a drawn start out of IK reach: only the
/// ranges' corners were checked): 100,000 starts over robust.toml's ranges,
/// every one served, each a draw of the range's own values; unservable
/// draws are counted and drawn again, not fatal.
#[test]
fn a_hundred_thousand_drawn_starts_are_served_without_a_crash() {
    let config = robust();
    let r = config.randomisation.clone().expect("robust.toml randomises");
    let mut env = Environment::new(&config).unwrap();
    let seeds = SeedSet::study(21);
    const STARTS: u64 = 100_000;
    for i in 0..STARTS {
        env.reset(seeds.episode_seed(i));
        let d = env.draw();
        let u = env.unservable_draws();
        if d.randomised {
            within(d.cuboid_size_m[2], r.cuboid_length_m, "cuboid length");
            within(d.end_effector_friction, r.end_effector_friction, "collar friction");
        } else {
            assert!(u.fixed_scene_fallbacks > 0, "start {i}: the fixed scene only as a counted fallback");
        }
        assert!(env.observation().iter().all(|v| v.is_finite()), "start {i}: {:?}", env.observation());
    }
    let u = env.unservable_draws();
    eprintln!("{STARTS} starts: {} redraws, {} fixed-scene fallbacks", u.redraws, u.fixed_scene_fallbacks);
    assert!(u.redraws <= STARTS / 100, "more than 1 % of robust.toml's draws are out of reach: {u:?}");
}

/// The value network's privileged entries are the draw's hidden physics
/// and the hold timer; no observation field of any preset is the hidden
/// physics, and only `robust_motion` (the lever that observes the hold)
/// holds the timer.
#[test]
fn the_privileged_entries_are_the_draws_friction_and_mass_and_no_observation_holds_them() {
    let config = robust();
    let mut env = Environment::new(&config).unwrap();
    let seeds = SeedSet::study(11);
    for i in 0..20 {
        env.reset(seeds.episode_seed(i));
        let d = env.draw().clone();
        let expected = [d.end_effector_friction, d.desk_friction, d.cuboid_mass_kg, 0.0].map(|v| v as f32);
        assert_eq!(env.privileged(), expected, "episode {i} at its start");
    }
    let privileged: Vec<&str> = grasp_protocol::config::PRIVILEGED_FIELDS.iter().map(|(name, _)| *name).collect();
    assert_eq!(privileged, ["end_effector_friction", "desk_friction", "cuboid_mass_kg", "hold_progress"]);
    for preset in ObservationPreset::ALL {
        for field in preset.fields() {
            let allowed = matches!(
                preset,
                ObservationPreset::RobustMotion | ObservationPreset::RobustMirrored | ObservationPreset::RobustHistory
            ) && *field == ObservationField::HoldProgress;
            assert!(allowed || !privileged.contains(&field.name()), "{preset:?} observes {}", field.name());
        }
    }
}
