//! A drawn start the arm cannot serve is drawn again from the same
//! episode seed (counted), and past `randomisation.max_redraws` the episode
//! is the fixed scene (counted): never a panic. robust.toml's ranges are
//! all in reach, so these tests narrow the arm's joint limits in place to
//! make draws unservable.

use std::path::Path;

use grasp_protocol::config::Config;
use grasp_protocol::seeds::SeedSet;

use super::{Environment, UnservableDraws};

fn robust_env() -> Environment {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml");
    Environment::new(&Config::load(&path).expect("robust.toml loads")).expect("its environment builds")
}

#[test]
fn an_unservable_draw_is_drawn_again_from_the_same_seed_and_counted() {
    let mut env = robust_env();
    // The base joint may no longer turn below the fixed scene's start:
    // about half of the drawn starts (turned one way) are now unservable.
    let q0 = env.start_q_rad[0];
    env.joint_limits_rad[0] = (q0, q0 + 1.0);
    let seeds = SeedSet::study(3);
    let mut draws = Vec::new();
    for i in 0..40 {
        env.reset(seeds.episode_seed(i));
        assert!(env.draw().randomised, "episode {i}: a servable redraw, not the fixed scene");
        assert!(env.scene().joint_angles()[0] >= q0 - 1e-9, "episode {i} starts within the limits");
        draws.push(env.draw().clone());
    }
    let u = env.unservable_draws();
    assert!(u.redraws >= 5, "about half the draws were redrawn: {u:?}");
    assert_eq!(u.fixed_scene_fallbacks, 0, "{u:?}");
    // The redraws come from the episode's seed alone: the same episodes again.
    for (i, d) in draws.iter().enumerate() {
        env.reset(seeds.episode_seed(i as u64));
        assert_eq!(env.draw(), d, "episode {i}");
    }
    assert_eq!(env.unservable_draws().redraws, 2 * u.redraws, "each replay redraws as often");
}

#[test]
fn past_max_redraws_the_episode_is_the_fixed_scene_and_counted() {
    let mut env = robust_env();
    // No start is servable: every draw fails, then the fixed scene runs.
    env.joint_limits_rad[0] = (1.0, -1.0);
    let max_redraws = env.config.randomisation.as_ref().unwrap().max_redraws;
    for i in 0..3 {
        let obs = env.reset(SeedSet::study(4).episode_seed(i)).to_vec();
        assert!(obs.iter().all(|v| v.is_finite()));
        assert!(!env.draw().randomised, "the fixed scene");
        let q = env.scene().joint_angles();
        // rapier keeps the angles in f32.
        assert!((0..6).all(|j| (q[j] - env.start_q_rad[j]).abs() < 1e-6), "from the fixed scene's start: {q:?}");
        env.step([0.0, 0.0]);
    }
    assert_eq!(
        env.unservable_draws(),
        UnservableDraws { redraws: 3 * u64::from(max_redraws), fixed_scene_fallbacks: 3 }
    );
}
