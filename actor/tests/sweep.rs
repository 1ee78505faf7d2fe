//! The friction sweep (`grasp_actor::sweep`) and the fixed scene of a drawn
//! preset (`Config::at_fixed_scene`): μ reaches the collar pair only, every
//! point runs the same episodes, and the pick measures say what the
//! scripted controller does.

mod common;

use grasp_actor::env::Environment;
use grasp_actor::eval::evaluate_observed;
use grasp_actor::policy::ScriptedPolicy;
use grasp_actor::sweep::{sweep, with_friction, with_knob, PickRecorder};
use grasp_protocol::config::Config;
use grasp_protocol::evaluation::{EpisodeOutcome, EvaluationRequest};
use grasp_protocol::seeds::SeedSet;
use grasp_protocol::sweep::Knob;

fn robust() -> Config {
    Config::load(&common::repo().join("assets/config/robust.toml")).expect("robust.toml loads")
}

#[test]
fn the_scripted_pick_progresses_along_the_path_before_lift_off_and_turns_at_its_speed() {
    let config = common::fast_config();
    let mut env = Environment::new(&config).unwrap();
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    let mut recorder = PickRecorder::default();
    let request = EvaluationRequest::first(SeedSet::study(3), 3);
    evaluate_observed(&mut env, &mut policy, &request, &mut [&mut recorder]).unwrap();
    assert_eq!(recorder.picks.len(), 3, "one pick per episode");
    for (i, pick) in recorder.picks.iter().enumerate() {
        assert_eq!(pick.outcome, EpisodeOutcome::Success, "episode {i}: {pick:?}");
        let progress = pick.path_progress_before_lift_off_m.expect("a success has left the desk");
        let travel = pick.tool_travel_before_lift_off_m.unwrap();
        // It moves up the path at 0.1 m/s for travel_y_m = 0.1 m while it turns.
        assert!(progress > 0.0 && progress <= config.scripted.travel_y_m + 0.005, "episode {i}: progress {progress}");
        assert!(travel >= progress - 1e-3, "episode {i}: travel {travel} < progress {progress}");
        let omega = config.scripted.angular_speed_rad_s;
        assert!(
            pick.peak_angular_speed_rad_s > 0.9 * omega && pick.peak_angular_speed_rad_s < 3.0 * omega,
            "episode {i}: peak {} rad/s against a commanded {omega}",
            pick.peak_angular_speed_rad_s
        );
    }
}

#[test]
fn every_point_of_a_sweep_runs_the_same_episodes_with_only_the_collar_friction_changed() {
    let config = robust();
    let request = EvaluationRequest::first(SeedSet::study(4), 3);
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    let mut points = Vec::new();
    sweep(&config, &mut policy, "scripted_robust", Knob::Friction, &[0.25, 0.8], &request, |p| points.push(p)).unwrap();
    assert_eq!(
        points.iter().map(|p| (p.label.as_str(), p.knob, p.value)).collect::<Vec<_>>(),
        [("scripted_robust", Knob::Friction, 0.25), ("scripted_robust", Knob::Friction, 0.8)]
    );
    assert!(points.iter().all(|p| p.totals.episodes == 3 && p.totals.is_consistent()));
    // The draws of one episode at two μ: equal but for the collar pair's friction.
    let mut draws = Vec::new();
    for mu in [0.25, 0.8] {
        let mut env = Environment::new(&with_friction(&config, mu)).unwrap();
        env.reset(request.episode_seed(1));
        draws.push(env.draw().clone());
    }
    assert_eq!((draws[0].end_effector_friction, draws[1].end_effector_friction), (0.25, 0.8));
    draws[0].end_effector_friction = 0.8;
    assert_eq!(draws[0], draws[1]);
}

#[test]
fn every_point_of_a_delay_sweep_draws_the_same_scenes_with_only_the_delay_changed() {
    let config = robust();
    let request = EvaluationRequest::first(SeedSet::study(4), 2);
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    let mut points = Vec::new();
    sweep(&config, &mut policy, "scripted_robust", Knob::ActionDelay, &[0.0, 0.025], &request, |p| points.push(p))
        .unwrap();
    assert_eq!(
        points.iter().map(|p| (p.knob, p.value)).collect::<Vec<_>>(),
        [(Knob::ActionDelay, 0.0), (Knob::ActionDelay, 0.025)]
    );
    let mut draws = Vec::new();
    for delay_s in [0.0, 0.025] {
        let mut env = Environment::new(&with_knob(&config, Knob::ActionDelay, delay_s)).unwrap();
        env.reset(request.episode_seed(1));
        draws.push(env.draw().clone());
    }
    assert_eq!((draws[0].action_delay_s, draws[1].action_delay_s), (0.0, 0.025));
    draws[0].action_delay_s = 0.025;
    assert_eq!(draws[0], draws[1]);
}

#[test]
fn the_fixed_scene_of_the_robust_preset_is_the_reports_scene() {
    let config = robust();
    let fixed = config.at_fixed_scene();
    let mut env = Environment::new(&fixed).unwrap();
    let s = &config.scene;
    for i in 0..3 {
        env.reset(SeedSet::study(9).episode_seed(i));
        let d = env.draw();
        assert_eq!(d.end_effector_friction, s.end_effector_friction.min(s.cuboid_friction));
        assert_eq!(d.desk_friction, s.desk_friction.min(s.cuboid_friction));
        assert_eq!((d.cuboid_size_m, d.cuboid_mass_kg), (s.cuboid_size_m, s.cuboid_mass_kg));
        assert_eq!((d.path.curvature_per_m, d.path.direction, d.path.yaw_rad), (config.path.a_per_m, 1.0, 0.0));
        let y = config.path.vertex_y_m();
        let vertex = [config.path.plane_x_m, y, config.path.z_at(y)];
        for k in 0..3 {
            assert!((d.path.vertex_m[k] - vertex[k]).abs() < 1e-12, "vertex {:?} against {vertex:?}", d.path.vertex_m);
        }
        // The start noise of [episode] stays.
        assert!(d.cuboid_offset_m.iter().all(|o| o.abs() <= config.episode.cuboid_position_noise_m));
    }
    // Training on the fixed scene draws it too (its training range collapses).
    assert_eq!(fixed.for_training(), fixed);
    // A preset without [randomisation] is its own fixed scene.
    assert_eq!(common::fast_config().at_fixed_scene(), common::fast_config());
}
