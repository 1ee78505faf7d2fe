//! The report's Table 1.
//!
//! | scenario                                   | reward              |
//! |--------------------------------------------|---------------------|
//! | every step                                 | −1                  |
//! | cuboid falls (episode ends)                | −20                 |
//! | cuboid stays on but not horizontal         | (z − z0)·100 + 20   |
//! | cuboid horizontal and stable (success, end)| +1000               |
//!
//! The numbers are `[reward]` config values; the words are defined in [`super::task`].
//! Two optional shaping changes, both off in `report.toml`:
//! [`horizontal_potential`] on top of Table 1 (`reward.horizontal_potential`,
//! a potential difference that also penalises tilt every step: not
//! policy-invariant), and `reward.shaping_while_horizontal`, which pays the
//! on-end-effector terms while the cuboid is horizontal too. A third, off
//! in every preset: [`action_change_penalty`] (`reward.action_change_penalty`),
//! a cost on how much the action changes from one step to the next, paid
//! every step or only while the cuboid is carried
//! (`reward.action_change_penalty_scope`).

use grasp_protocol::config::{ActionChangeScope, ControlConfig, RewardConfig};

use super::task::CuboidStatus;
use crate::control::Action;

/// What a step's outcome means for the episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Verdict {
    /// The episode goes on.
    Continue,
    /// The cuboid fell: terminal, a failure.
    Fell,
    /// The cuboid lies horizontal and stable on the end effector: terminal, a success.
    Success,
}

/// The reward of one control step and its verdict. `z0_m` is the cuboid
/// centre's height at the start; `stable_for_s` how long the cuboid has been
/// [held horizontal and still](CuboidStatus::held_horizontal_and_still) up to now.
pub fn table1_reward(status: &CuboidStatus, z0_m: f64, stable_for_s: f64, reward: &RewardConfig) -> (f64, Verdict) {
    let mut r = reward.every_step;
    if status.fallen {
        r += reward.fall;
        return (r, Verdict::Fell);
    }
    if status.held_horizontal_and_still() && stable_for_s >= reward.stable_hold_s {
        r += reward.success;
        return (r, Verdict::Success);
    }
    if status.on_end_effector && (!status.horizontal || reward.shaping_while_horizontal) {
        r += (status.centre_height_m - z0_m) * reward.height_gain_per_m + reward.on_end_effector_bonus;
    }
    (r, Verdict::Continue)
}

/// The shaping potential Φ(s) = −`reward.horizontal_potential` · tilt / 90°
/// of a state: 0 with the cuboid horizontal, −`horizontal_potential` with it
/// upright. A step from s to s′ adds the undiscounted Φ(s′) − Φ(s) to
/// Table 1's reward; over an episode the undiscounted sum is
/// Φ(last) − Φ(first).
///
/// This is not potential-based shaping in the sense of Ng, Harada & Russell
/// (1999) and not policy-invariant: the learner maximises the return
/// discounted by γ (`ppo.discount`, 0.95 in fast.toml and robust.toml), and
/// Φ(s′) − Φ(s) = [γ·Φ(s′) − Φ(s)] + (1 − γ)·Φ(s′), the invariant term plus
/// (1 − γ)·Φ(s′) every step. With Φ ≤ 0 that is a dense penalty on tilt, up
/// to (1 − γ)·`horizontal_potential` a step upright (30 at γ = 0.95 and 600).
/// Chosen on purpose: with the invariant γ·Φ(s′) − Φ(s) a step that stays
/// upright earns (1 − γ)·|Φ|, and the fast preset's policy learned to keep
/// the cuboid upright, leaning on the desk (docs/training.md, "How the fast
/// preset got its settings").
///
/// A fallen cuboid has no potential: Φ(fall) = −`horizontal_potential`, the
/// upright start's value, so a fall takes back whatever the tilt toward
/// horizontal paid on the way down, and an episode that ends in a fall sums
/// to no shaping at all (a cuboid knocked flat onto the desk used to collect
/// up to the whole potential against the −20 of the fall).
pub fn horizontal_potential(status: &CuboidStatus, reward: &RewardConfig) -> f64 {
    if status.fallen {
        return -reward.horizontal_potential;
    }
    -reward.horizontal_potential * status.tilt_from_horizontal_deg / 90.0
}

/// The action-change term of one step (reward units, ≤ 0):
/// −`reward.action_change_penalty` · (((v_y − v_y,prev) / `control.max_tool_speed_y_m_s`)²
/// + ((ω − ω_prev) / `control.max_angular_speed_rad_s`)²), with `action` and
/// `previous` clipped actions (`previous` is zero at an episode's start).
/// A damping term: a policy that chases a rocking cuboid's tilt, turning
/// one way and back step after step, pays for every reversal.
///
/// `carried_when_chosen` is whether the cuboid was on the end effector in
/// the state `action` was chosen from; with `reward.action_change_penalty_scope`
/// = `while_carried` the term is 0 on every other step.
pub fn action_change_penalty(
    action: &Action,
    previous: &Action,
    carried_when_chosen: bool,
    control: &ControlConfig,
    reward: &RewardConfig,
) -> f64 {
    if reward.action_change_penalty == 0.0 {
        return 0.0;
    }
    if reward.action_change_penalty_scope == ActionChangeScope::WhileCarried && !carried_when_chosen {
        return 0.0;
    }
    let dv = (action.v_y_m_s - previous.v_y_m_s) / control.max_tool_speed_y_m_s;
    let dw = (action.omega_rad_s - previous.omega_rad_s) / control.max_angular_speed_rad_s;
    -reward.action_change_penalty * (dv * dv + dw * dw)
}
