//! `[reward]`: the report's Table 1 and the precise definitions of its words.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{finite, in_range, positive, Validate};

/// Rewards (the report's Table 1) and the thresholds that define
/// "on the end effector", "falls", "horizontal" and "stable".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// Paid every step (the report: −1).
    pub every_step: f64,
    /// Paid once when the cuboid falls; the episode ends (the report: −20).
    pub fall: f64,
    /// While the cuboid is on the end effector but not horizontal:
    /// (z − z0) · this, z the cuboid centre's height (the report: 100 per m).
    pub height_gain_per_m: f64,
    /// While the cuboid is on the end effector but not horizontal: plus this (the report: 20).
    pub on_end_effector_bonus: f64,
    /// Paid once when the cuboid lies horizontal and stable on the end
    /// effector; the episode ends as a success (the report: 1000).
    pub success: f64,
    /// "Touching": two shapes have a contact point at most this far apart (m).
    pub touching_distance_m: f64,
    /// "On the end effector": touching it and not the desk (the end effector
    /// alone carries it), with its centre at most this far from the tool point (m).
    pub on_end_effector_max_distance_m: f64,
    /// "Falls": the cuboid's centre drops below this height above the desk top (m)...
    pub fall_min_height_above_desk_m: f64,
    /// ... or gets farther than this from the tool point (m).
    pub fall_max_distance_m: f64,
    /// "Horizontal": the cuboid's long axis within this angle of the horizontal plane (deg).
    pub horizontal_tolerance_deg: f64,
    /// "Stable": the cuboid's speed relative to the end effector (at the
    /// cuboid's centre) under this (m/s) ...
    pub stable_max_relative_speed_m_s: f64,
    /// ... and its angular speed relative to the end effector under this (rad/s) ...
    pub stable_max_relative_angular_speed_rad_s: f64,
    /// ... without a break for this long, while on the end effector, off the
    /// desk and horizontal (s).
    pub stable_hold_s: f64,
    /// Not in Table 1: shaping by a potential difference. Every step adds the
    /// undiscounted Φ(s′) − Φ(s), with Φ = −this · (the cuboid's tilt from
    /// horizontal / 90°): turning the cuboid toward horizontal pays, turning
    /// it past or back costs, and an episode's undiscounted shaping sums to
    /// Φ(last) − Φ(first). Under the discounted objective (`ppo.discount` γ)
    /// that is Ng, Harada & Russell's (1999) γΦ(s′) − Φ(s) plus
    /// (1 − γ)·Φ(s′) ≤ 0 per step, a dense tilt penalty, so it is not
    /// policy-invariant (see `grasp_actor::env::horizontal_potential`).
    /// Reward units; 0 is Table 1 alone.
    pub horizontal_potential: f64,
    /// Not Table 1 when true: the on-end-effector terms ((z − z0) ·
    /// `height_gain_per_m` + `on_end_effector_bonus`) are paid while the cuboid
    /// is held horizontal too, not only while it is not, so that lying
    /// horizontal during the stable hold costs nothing. Table 1: false.
    pub shaping_while_horizontal: bool,
    /// Not in Table 1: each step (each carried one, as
    /// `action_change_penalty_scope` says) adds −this · Σ ((a − a_prev) / limit)² over
    /// the action's two entries (v_y over `control.max_tool_speed_y_m_s`, ω
    /// over `control.max_angular_speed_rad_s`), a_prev the previous step's
    /// clipped action, 0 at an episode's start (the arm starts at rest). A
    /// full-range turn from rest costs this once; a policy that reverses its
    /// turn every step pays up to 4 · this a step. Reward units; 0 is none.
    pub action_change_penalty: f64,
    /// When `action_change_penalty` is paid: every step, or only while the
    /// cuboid is carried (the step's action was chosen with the cuboid on
    /// the end effector, off the desk), so that the approach and the turn
    /// that lifts it stay free.
    pub action_change_penalty_scope: ActionChangeScope,
}

/// When the action-change penalty (`reward.action_change_penalty`) is paid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionChangeScope {
    /// Every control step, from the episode's first.
    EveryStep,
    /// Only on a step whose action was chosen while the cuboid was on the
    /// end effector (touching it, off the desk, near the tool point: the
    /// status the observation was made from). The action a step compares
    /// with is still the previous step's, carried or not.
    WhileCarried,
}

impl Validate for RewardConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        finite(p, "every_step", &[self.every_step])?;
        finite(p, "fall", &[self.fall])?;
        finite(p, "height_gain_per_m", &[self.height_gain_per_m])?;
        finite(p, "on_end_effector_bonus", &[self.on_end_effector_bonus])?;
        finite(p, "success", &[self.success])?;
        in_range(p, "touching_distance_m", self.touching_distance_m, 0.0, 0.01)?;
        positive(p, "on_end_effector_max_distance_m", self.on_end_effector_max_distance_m)?;
        in_range(p, "fall_min_height_above_desk_m", self.fall_min_height_above_desk_m, 0.0, 1.0)?;
        // Written negated on purpose: a NaN fails the check too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(self.fall_max_distance_m > self.on_end_effector_max_distance_m) {
            return Err(InvalidValue::new(
                format!("{p}.fall_max_distance_m"),
                self.fall_max_distance_m,
                "must be greater than reward.on_end_effector_max_distance_m",
            ));
        }
        in_range(p, "horizontal_tolerance_deg", self.horizontal_tolerance_deg, 0.0, 45.0)?;
        positive(p, "stable_max_relative_speed_m_s", self.stable_max_relative_speed_m_s)?;
        positive(p, "stable_max_relative_angular_speed_rad_s", self.stable_max_relative_angular_speed_rad_s)?;
        in_range(p, "stable_hold_s", self.stable_hold_s, 0.0, 60.0)?;
        in_range(p, "horizontal_potential", self.horizontal_potential, 0.0, 1e6)?;
        in_range(p, "action_change_penalty", self.action_change_penalty, 0.0, 1e6)?;
        Ok(())
    }
}
