//! The robot's control loop around the policy (`[control]`'s
//! `action_delay_s` and `joint_acceleration_limit_rad_s2`, `[observation]`'s
//! `noise_std`). At 0 every episode is what it was before the keys existed:
//! `fixed_scene.rs`'s pinned hashes hold them.

mod common;

use grasp_actor::env::{Environment, StepOutcome};
use grasp_protocol::config::Config;

/// Actions that change every step (m/s, rad/s), within the fast preset's limits.
fn actions(steps: usize) -> Vec<[f64; 2]> {
    (0..steps).map(|k| [0.1 + 0.02 * (k % 5) as f64, 2.0 - 0.3 * (k % 7) as f64]).collect()
}

/// Runs `actions` from the reset of `seed`; every step's outcome and joint
/// angles (stopping early at an episode's end).
fn run(config: &Config, seed: u64, actions: &[[f64; 2]]) -> Vec<(StepOutcome, [f64; 6], Vec<f32>)> {
    let mut env = Environment::new(config).unwrap();
    env.reset(seed);
    let mut out = Vec::new();
    for a in actions {
        let o = env.step(*a);
        let end = o.end.is_some();
        out.push((o, env.scene().joint_angles(), env.observation().to_vec()));
        if end {
            break;
        }
    }
    out
}

#[test]
fn a_delay_of_one_control_period_shifts_every_action_by_one_step() {
    let base = common::fast_config();
    let mut delayed = base.clone();
    delayed.control.action_delay_s = base.physics.control_period_s;
    let given = actions(12);
    let late = run(&delayed, 3, &given);
    // The same episode without a delay, each action one step later (standing still first).
    let shifted: Vec<[f64; 2]> = std::iter::once([0.0, 0.0]).chain(given.iter().copied()).take(given.len()).collect();
    let at_once = run(&base, 3, &shifted);
    assert_eq!(late.len(), at_once.len());
    for (k, ((l, lq, lobs), (n, nq, nobs))) in late.iter().zip(&at_once).enumerate() {
        assert_eq!(lq, nq, "step {k}: the joints differ");
        assert_eq!(lobs, nobs, "step {k}: the observations differ");
        assert_eq!(l.reward, n.reward, "step {k}");
        // The trace shows it: the action in effect is the previous step's.
        assert_eq!(l.info.action_in_effect, n.info.action, "step {k}");
        assert_eq!(l.info.action.v_y_m_s, given[k][0], "step {k}: the step's own action is still reported");
    }
}

#[test]
fn a_delay_inside_the_period_takes_effect_mid_step() {
    let base = common::fast_config();
    let mut half = base.clone();
    half.control.action_delay_s = 0.5 * base.physics.control_period_s;
    let given = actions(6);
    let mid = run(&half, 3, &given);
    let at_once = run(&base, 3, &given);
    let mut whole = base.clone();
    whole.control.action_delay_s = base.physics.control_period_s;
    let late = run(&whole, 3, &given);
    for (k, step) in mid.iter().enumerate() {
        assert_eq!(
            step.0.info.action_in_effect, step.0.info.action,
            "step {k}: by the step's end its action is in effect"
        );
    }
    assert_ne!(mid[2].1, at_once[2].1, "half a period's delay changed nothing");
    assert_ne!(mid[2].1, late[2].1, "half a period's delay is a whole period's");
}

#[test]
fn the_acceleration_bound_ramps_the_joints_from_standing_still() {
    let base = common::fast_config();
    let mut bounded = base.clone();
    bounded.control.joint_acceleration_limit_rad_s2 = 1.0;
    let mut env = Environment::new(&bounded).unwrap();
    env.reset(3);
    let mut free = Environment::new(&base).unwrap();
    free.reset(3);
    // Full turn speed for one control step (50 ms): the free wrist turns at
    // once; the bounded joints reach at most 1 rad/s² × 50 ms = 0.05 rad/s.
    env.step([0.0, 3.0]);
    free.step([0.0, 3.0]);
    let speed = |e: &Environment| e.scene().joint_velocities().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(speed(&free) > 1.0, "the free arm turns at {} rad/s", speed(&free));
    assert!(speed(&env) < 0.06, "a bounded joint reached {} rad/s in 50 ms at 1 rad/s²", speed(&env));
}

#[test]
fn noise_touches_only_measured_entries_leaves_the_physics_alone_and_follows_the_seed() {
    let base = Config::load(&common::repo().join("assets/config/robust.toml")).unwrap();
    let mut noisy = base.clone();
    noisy.randomisation.as_mut().unwrap().observation_noise_std = [0.05, 0.05];
    let given = actions(8);
    let exact = run(&base, 11, &given);
    let a = run(&noisy, 11, &given);
    let b = run(&noisy, 11, &given);
    assert_eq!(
        a.iter().map(|s| &s.2).collect::<Vec<_>>(),
        b.iter().map(|s| &s.2).collect::<Vec<_>>(),
        "not a function of the seed"
    );
    let other = run(&noisy, 12, &given);
    assert_ne!(a[0].2, other[0].2);
    let fields = base.observation.preset.fields();
    let mut noisy_entries = 0;
    for (k, (n, e)) in a.iter().zip(&exact).enumerate() {
        assert_eq!(n.1, e.1, "step {k}: noise moved the arm (only the policy's view may change)");
        for (i, field) in fields.iter().enumerate() {
            if field.is_measured() {
                noisy_entries += usize::from(n.2[i] != e.2[i]);
            } else {
                assert_eq!(n.2[i], e.2[i], "step {k}: {} is not measured but was noisy", field.name());
            }
        }
    }
    assert!(noisy_entries > 8 * 10, "only {noisy_entries} measured entries differed");
}

#[test]
fn the_joint_peaks_follow_the_physics_steps_and_the_acceleration_bound_lowers_them() {
    let base = common::fast_config();
    let mut bounded = base.clone();
    bounded.control.joint_acceleration_limit_rad_s2 = 5.0;
    let peaks = |config: &Config| {
        let mut env = Environment::new(config).unwrap();
        env.reset(3);
        assert_eq!(env.joint_peaks().speed_rad_s, [0.0; 6], "a reset starts at rest");
        for _ in 0..3 {
            env.step([0.0, 3.0]);
        }
        let speeds = env.scene().joint_velocities();
        let p = *env.joint_peaks();
        for i in 0..6 {
            assert!(p.speed_rad_s[i] >= speeds[i].abs(), "joint {i}: the peak is below the last speed");
        }
        p
    };
    let (free, slow) = (peaks(&base), peaks(&bounded));
    // Unbounded, the wrist reaches its commanded speed within a physics step.
    assert!(free.acceleration_rad_s2[5] > 100.0, "{free:?}");
    assert!(slow.acceleration_rad_s2[5] < free.acceleration_rad_s2[5] / 4.0, "{slow:?} against {free:?}");
    // 150 ms at 5 rad/s² reach 0.75 rad/s; the simulated joint follows its
    // ramped command to within the servo's slack.
    assert!(slow.acceleration_rad_s2[5] < 1.2 * 5.0, "{slow:?}");
    assert!(slow.speed_rad_s[5] < 0.8, "wrist 3 reached {} rad/s in 150 ms at 5 rad/s²", slow.speed_rad_s[5]);
}

#[test]
fn randomisation_draws_the_delay_the_noise_and_the_acceleration_bound_per_episode_after_everything_else() {
    let base = Config::load(&common::repo().join("assets/config/robust.toml")).unwrap();
    let mut drawn = base.clone();
    let r = drawn.randomisation.as_mut().unwrap();
    r.action_delay_s = [0.01, 0.03];
    r.observation_noise_std = [0.0, 0.02];
    r.joint_acceleration_limit_rad_s2 = [10.0, 40.0];
    let mut env = Environment::new(&drawn).unwrap();
    let mut fixed = Environment::new(&base).unwrap();
    let mut delays = Vec::new();
    for seed in 0..20 {
        env.reset(seed);
        fixed.reset(seed);
        let (d, f) = (env.draw().clone(), fixed.draw().clone());
        assert!((0.01..=0.03).contains(&d.action_delay_s) && (0.0..=0.02).contains(&d.observation_noise_std), "{d:?}");
        assert!((10.0..=40.0).contains(&d.joint_acceleration_limit_rad_s2), "{d:?}");
        assert_eq!((f.action_delay_s, f.observation_noise_std, f.joint_acceleration_limit_rad_s2), (0.0, 0.0, 0.0));
        // Drawn last: the scene's own draws are those of the fixed ranges.
        assert_eq!(
            (d.end_effector_friction, d.cuboid_size_m, d.path.clone(), d.cuboid_offset_m),
            (f.end_effector_friction, f.cuboid_size_m, f.path.clone(), f.cuboid_offset_m),
            "seed {seed}"
        );
        delays.push(d.action_delay_s);
    }
    delays.sort_by(f64::total_cmp);
    delays.dedup();
    assert_eq!(delays.len(), 20, "the delay is not drawn anew each episode");
}

/// A drawn bound is the episode's: the wrist ramps up at the drawn rate,
/// not at `control`'s (no bound) nor at another episode's.
#[test]
fn a_drawn_acceleration_bound_ramps_the_joints_of_its_episode() {
    let base = Config::load(&common::repo().join("assets/config/robust.toml")).unwrap();
    let mut drawn = base.clone();
    // Slow enough that 150 ms of ramp stay below the commanded 3 rad/s.
    drawn.randomisation.as_mut().unwrap().joint_acceleration_limit_rad_s2 = [4.0, 8.0];
    let mut env = Environment::new(&drawn).unwrap();
    let ramp_s = 3.0 * drawn.physics.control_period_s;
    let mut bounds = Vec::new();
    for seed in [3, 4, 5] {
        env.reset(seed);
        let bound = env.draw().joint_acceleration_limit_rad_s2;
        for _ in 0..3 {
            env.step([0.0, 3.0]);
        }
        let reached = env.joint_peaks().speed_rad_s[5];
        // The simulated wrist follows its ramped command to within the servo's slack.
        assert!(reached < 1.2 * bound * ramp_s, "seed {seed}: {reached} rad/s in {ramp_s} s at {bound} rad/s²");
        assert!(reached > 0.6 * bound * ramp_s, "seed {seed}: {reached} rad/s in {ramp_s} s at {bound} rad/s²");
        bounds.push(bound);
    }
    bounds.dedup();
    assert_eq!(bounds.len(), 3, "the bound is not drawn anew each episode: {bounds:?}");
}
