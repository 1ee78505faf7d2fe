//! Every case of the report's Table 1, and the definitions behind its words,
//! on constructed states.

mod common;

use grasp_actor::control::Action;
use grasp_actor::env::{
    action_change_penalty, assess, horizontal_potential, table1_reward, CuboidStatus, Environment, Verdict,
};
use grasp_actor::scene::{BodyState, ContactFlags};
use grasp_protocol::config::ActionChangeScope;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn status() -> CuboidStatus {
    CuboidStatus {
        on_end_effector: false,
        fallen: false,
        horizontal: false,
        still_relative_to_end_effector: false,
        touching_desk: true,
        centre_height_m: 1.0,
        tilt_from_horizontal_deg: 90.0,
        distance_to_tool_point_m: 0.0,
    }
}

#[test]
fn every_step_costs_one() {
    let reward = common::report_config().reward;
    let (r, v) = table1_reward(&status(), 1.0, 0.0, &reward);
    assert_eq!((r, v), (-1.0, Verdict::Continue));
}

#[test]
fn on_the_end_effector_but_not_horizontal_pays_height_gain_plus_twenty() {
    let reward = common::report_config().reward;
    let s = CuboidStatus { on_end_effector: true, centre_height_m: 1.05, tilt_from_horizontal_deg: 40.0, ..status() };
    let (r, v) = table1_reward(&s, 1.0, 0.0, &reward);
    assert!((r - (-1.0 + 0.05 * 100.0 + 20.0)).abs() < 1e-9, "reward {r}");
    assert_eq!(v, Verdict::Continue);
    // Below the start height the gain is negative.
    let s = CuboidStatus { centre_height_m: 0.98, ..s };
    let (r, _) = table1_reward(&s, 1.0, 0.0, &reward);
    assert!((r - (-1.0 - 2.0 + 20.0)).abs() < 1e-9, "reward {r}");
}

#[test]
fn a_fall_costs_twenty_and_ends_the_episode() {
    let reward = common::report_config().reward;
    let s = CuboidStatus { fallen: true, on_end_effector: true, ..status() };
    assert_eq!(table1_reward(&s, 1.0, 0.0, &reward), (-21.0, Verdict::Fell));
}

#[test]
fn horizontal_and_stable_for_the_hold_time_pays_a_thousand_and_succeeds() {
    let reward = common::report_config().reward;
    let held = CuboidStatus {
        on_end_effector: true,
        horizontal: true,
        still_relative_to_end_effector: true,
        touching_desk: false,
        tilt_from_horizontal_deg: 2.0,
        ..status()
    };
    assert_eq!(table1_reward(&held, 1.0, reward.stable_hold_s, &reward), (999.0, Verdict::Success));
    // Not yet held long enough: only the step cost (it is horizontal, so no shaping).
    assert_eq!(table1_reward(&held, 1.0, reward.stable_hold_s - 0.05, &reward), (-1.0, Verdict::Continue));
    // Horizontal and still but resting on the desk is not a pick.
    let on_desk = CuboidStatus { touching_desk: true, ..held };
    assert_eq!(table1_reward(&on_desk, 1.0, 10.0, &reward).1, Verdict::Continue);
}

fn body(position: [f64; 3], rotation: UnitQuaternion<f64>, v: [f64; 3]) -> BodyState {
    BodyState {
        pose: Isometry3::from_parts(Translation3::new(position[0], position[1], position[2]), rotation),
        linear_velocity_m_s: Vector3::from(v),
        angular_velocity_rad_s: Vector3::zeros(),
        centre_of_mass: Point3::new(position[0], position[1], position[2]),
    }
}

#[test]
fn the_definitions_apply_their_thresholds() {
    let reward = common::report_config().reward;
    let desk = 0.8;
    let tool = Point3::new(0.7, 0.3, 1.05);
    let ee = body([0.7, 0.3, 1.05], UnitQuaternion::identity(), [0.0; 3]);
    let lying = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let touching = ContactFlags { cuboid_end_effector: true, cuboid_desk: false, cuboid_arm: false };

    // Held in the collar, lying 2 degrees off horizontal, still.
    let tilt2 = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), (90.0f64 - 2.0).to_radians());
    let s = assess(&body([0.7, 0.35, 1.05], tilt2, [0.0; 3]), &ee, &tool, touching, desk, &reward);
    assert!(s.on_end_effector && s.horizontal && s.still_relative_to_end_effector && !s.fallen);
    assert!((s.tilt_from_horizontal_deg - 2.0).abs() < 1e-9);

    // 11 degrees is not horizontal with a 10 degree tolerance.
    let tilt11 = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), (90.0f64 - 11.0).to_radians());
    assert!(!assess(&body([0.7, 0.35, 1.05], tilt11, [0.0; 3]), &ee, &tool, touching, desk, &reward).horizontal);

    // Sliding relative to the end effector is not still.
    let sliding = body([0.7, 0.35, 1.05], lying, [0.0, 0.05, 0.0]);
    assert!(!assess(&sliding, &ee, &tool, touching, desk, &reward).still_relative_to_end_effector);
    // Moving with the end effector is still.
    let ee_moving = body([0.7, 0.3, 1.05], UnitQuaternion::identity(), [0.0, 0.05, 0.0]);
    assert!(assess(&sliding, &ee_moving, &tool, touching, desk, &reward).still_relative_to_end_effector);

    // Touching but too far from the tool point is not on the end effector.
    let far = body([0.7, 0.3 + reward.on_end_effector_max_distance_m + 0.01, 1.05], lying, [0.0; 3]);
    assert!(!assess(&far, &ee, &tool, touching, desk, &reward).on_end_effector);

    // Falls: low over the desk, or far from the tool point.
    let low = body([0.7, 0.3, desk + reward.fall_min_height_above_desk_m - 0.01], lying, [0.0; 3]);
    assert!(assess(&low, &ee, &tool, ContactFlags::default(), desk, &reward).fallen);
    let away = body([0.7, 0.3 + reward.fall_max_distance_m + 0.01, 1.05], lying, [0.0; 3]);
    assert!(assess(&away, &ee, &tool, ContactFlags::default(), desk, &reward).fallen);
    // Standing on the desk at the start is not a fall.
    let standing = body([0.7, 0.3, 1.0], UnitQuaternion::identity(), [0.0; 3]);
    let desk_only = ContactFlags { cuboid_desk: true, ..ContactFlags::default() };
    let s = assess(&standing, &ee, &Point3::new(0.7, 0.3, 1.0), desk_only, desk, &reward);
    assert!(!s.fallen && !s.on_end_effector && !s.horizontal);
    // Standing on the desk and leaning on the collar is not on the end effector either.
    let leaning = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 5f64.to_radians());
    let both = ContactFlags { cuboid_end_effector: true, cuboid_desk: true, cuboid_arm: false };
    let s = assess(&body([0.7, 0.3, 1.0], leaning, [0.0; 3]), &ee, &Point3::new(0.7, 0.3, 1.0), both, desk, &reward);
    assert!(!s.on_end_effector && s.touching_desk && !s.fallen);
}

#[test]
fn the_horizontal_potential_is_zero_when_horizontal_and_off_in_report_toml() {
    let mut reward = common::report_config().reward;
    assert_eq!(reward.horizontal_potential, 0.0, "report.toml is Table 1 alone");
    assert_eq!(horizontal_potential(&status(), &reward), 0.0);
    reward.horizontal_potential = 300.0;
    assert_eq!(horizontal_potential(&status(), &reward), -300.0, "upright");
    let lying = CuboidStatus { tilt_from_horizontal_deg: 0.0, ..status() };
    assert_eq!(horizontal_potential(&lying, &reward), 0.0);
    let half = CuboidStatus { tilt_from_horizontal_deg: 45.0, ..status() };
    assert_eq!(horizontal_potential(&half, &reward), -150.0);
}

#[test]
fn shaping_while_horizontal_pays_the_on_end_effector_terms_during_the_hold() {
    let mut reward = common::report_config().reward;
    let held = CuboidStatus {
        on_end_effector: true,
        horizontal: true,
        still_relative_to_end_effector: true,
        touching_desk: false,
        centre_height_m: 1.1,
        tilt_from_horizontal_deg: 3.0,
        ..status()
    };
    assert_eq!(table1_reward(&held, 1.0, 0.0, &reward), (-1.0, Verdict::Continue), "Table 1 pays nothing yet");
    reward.shaping_while_horizontal = true;
    let (r, v) = table1_reward(&held, 1.0, 0.0, &reward);
    assert_eq!(v, Verdict::Continue);
    assert!((r - (-1.0 + 0.1 * 100.0 + 20.0)).abs() < 1e-9, "{r}");
}

/// Regression: the horizontal potential was paid on fall states, so a
/// cuboid knocked flat onto the desk (tilt 0, fallen) earned the whole
/// potential, up to +600 in fast.toml against the −20 of the fall. A fall
/// now has the upright start's potential: the shaping of an episode that
/// ends in a fall sums to zero, however flat the cuboid lies.
#[test]
fn a_cuboid_knocked_flat_collects_no_horizontal_potential() {
    let reward = common::fast_config().reward;
    assert!(reward.horizontal_potential > 0.0, "fast.toml shapes toward horizontal");
    let start = status();
    let tipping = CuboidStatus { tilt_from_horizontal_deg: 30.0, touching_desk: true, ..status() };
    let flat_on_desk = CuboidStatus { fallen: true, tilt_from_horizontal_deg: 0.0, centre_height_m: 0.825, ..status() };
    let phi = |s: &CuboidStatus| horizontal_potential(s, &reward);
    // Step by step, the shaping terms of start -> tipping -> fallen flat.
    let shaping = (phi(&tipping) - phi(&start)) + (phi(&flat_on_desk) - phi(&tipping));
    assert!(shaping.abs() < 1e-9, "a fall episode's shaping sums to {shaping}, not 0");
    assert_eq!(phi(&flat_on_desk), phi(&start));
    // A cuboid lying flat in the collar (not fallen) keeps its full potential.
    let held_flat =
        CuboidStatus { on_end_effector: true, tilt_from_horizontal_deg: 0.0, touching_desk: false, ..status() };
    assert_eq!(phi(&held_flat), 0.0);
}

/// The action-change term, by hand: each entry's change over its limit
/// (robust.toml: 0.3 m/s and 3 rad/s), squared, summed, times the penalty.
#[test]
fn the_action_change_penalty_is_the_squared_change_over_the_limits() {
    let config = common::robust_config();
    let mut reward = config.reward.clone();
    assert_eq!((config.control.max_tool_speed_y_m_s, config.control.max_angular_speed_rad_s), (0.3, 3.0));
    let rest = Action::default();
    let full = Action { v_y_m_s: 0.3, omega_rad_s: -3.0 };
    assert_eq!(action_change_penalty(&full, &rest, true, &config.control, &reward), 0.0, "off in robust.toml");
    reward.action_change_penalty = 20.0;
    let cost = |a: &Action, b: &Action| action_change_penalty(a, b, true, &config.control, &reward);
    assert!((cost(&full, &rest) - -40.0).abs() < 1e-9, "full speed and turn from rest: {}", cost(&full, &rest));
    assert_eq!(cost(&full, &full), 0.0, "a held action costs nothing");
    // A reversal of half the turn range each way: (3 / 3)^2 = 1, v_y (0.15 / 0.3)^2 = 0.25.
    let one_way = Action { v_y_m_s: 0.1, omega_rad_s: 1.5 };
    let back = Action { v_y_m_s: -0.05, omega_rad_s: -1.5 };
    assert!((cost(&back, &one_way) - -25.0).abs() < 1e-9, "{}", cost(&back, &one_way));
    assert_eq!(reward.action_change_penalty_scope, ActionChangeScope::EveryStep, "robust.toml's scope");
    assert_eq!(
        action_change_penalty(&full, &rest, false, &config.control, &reward),
        -40.0,
        "every_step pays whether the cuboid is carried or not"
    );
    reward.action_change_penalty_scope = ActionChangeScope::WhileCarried;
    assert_eq!(
        action_change_penalty(&full, &rest, false, &config.control, &reward),
        0.0,
        "while_carried pays nothing while the cuboid is not carried"
    );
}

/// In whole episodes the term is what the reward gains or loses against
/// the same episode without it, step by step, and every episode starts from
/// rest: a reset forgets the last episode's action.
#[test]
fn the_action_change_penalty_adds_its_term_to_each_step_and_restarts_from_rest() {
    let config = common::robust_config();
    let mut with_penalty = config.clone();
    with_penalty.reward.action_change_penalty = 20.0;
    let mut plain = Environment::new(&config).unwrap();
    let mut damped = Environment::new(&with_penalty).unwrap();
    let actions = [[0.3, -3.0], [0.3, -3.0], [0.0, -1.0], [0.2, 1.0]];
    for seed in [7, 8] {
        plain.reset(seed);
        damped.reset(seed);
        let mut previous = Action::default();
        for raw in actions {
            let a = plain.step(raw);
            let b = damped.step(raw);
            assert_eq!(a.info.action, b.info.action, "both clip the same action");
            let expected =
                action_change_penalty(&a.info.action, &previous, true, &config.control, &with_penalty.reward);
            assert!(
                (b.reward - a.reward - expected).abs() < 1e-9,
                "seed {seed}: {} - {} != {expected}",
                b.reward,
                a.reward
            );
            previous = a.info.action;
        }
    }
}

/// With `reward.action_change_penalty_scope = "while_carried"` the term is
/// paid only on steps whose action was chosen with the cuboid on the end
/// effector (the previous step's status: not on the step that lifts it),
/// and there it is the every-step term. The scripted turn lifts the
/// cuboid; from the step after the lift on, small reversals wiggle it in
/// the collar, the first of them chosen with the cuboid still on the desk.
#[test]
fn the_while_carried_penalty_is_paid_only_on_steps_chosen_with_the_cuboid_carried() {
    let config = common::fast_config();
    let with_scope = |scope| {
        let mut c = config.clone();
        c.reward.action_change_penalty = 20.0;
        c.reward.action_change_penalty_scope = scope;
        Environment::new(&c).unwrap()
    };
    let mut plain = Environment::new(&config).unwrap();
    plain.reset(3);
    let lift = (0..24)
        .find(|&step| plain.step(common::turn_then_hold(step)).info.status.on_end_effector)
        .expect("the scripted turn lifts the cuboid");
    let action = |step: usize| match step {
        _ if step <= lift => common::turn_then_hold(step),
        _ if step % 2 == 0 => [0.05, 0.5],
        _ => [0.0, -0.5],
    };
    let mut every = with_scope(ActionChangeScope::EveryStep);
    let mut carried = with_scope(ActionChangeScope::WhileCarried);
    let (mut paid_carried, mut free_not_carried) = (0, 0);
    plain.reset(3);
    every.reset(3);
    carried.reset(3);
    let mut was_carried = false;
    for step in 0..lift + 12 {
        let a = plain.step(action(step));
        let b = every.step(action(step));
        let c = carried.step(action(step));
        assert_eq!(a.info.status, c.info.status, "step {step}: the scope changes no physics");
        let every_term = b.reward - a.reward;
        let carried_term = c.reward - a.reward;
        if was_carried {
            assert!((carried_term - every_term).abs() < 1e-9, "step {step}: {carried_term} != {every_term}");
            paid_carried += usize::from(carried_term < 0.0);
        } else {
            assert!(carried_term.abs() < 1e-9, "step {step}: paid {carried_term} with the cuboid not carried");
            free_not_carried += usize::from(every_term < 0.0);
        }
        was_carried = a.info.status.on_end_effector;
        if a.end.is_some() {
            break;
        }
    }
    assert!(paid_carried > 0, "no step was paid while the cuboid was carried");
    assert!(free_not_carried > 1, "the start and the step that lifts it: {free_not_carried} free step(s)");
}
