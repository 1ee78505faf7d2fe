//! The hand-designed controller that proves the task can be solved here.

use grasp_protocol::config::ScriptedConfig;

use super::Policy;

/// Open loop on time: turn the collar by `turn_angle_rad` and move along the
/// path by `travel_y_m`, each at its configured speed, then hold still
/// (`[scripted]` in the config); the turn may wait a while first (the
/// ceiling search's schedules, [`crate::ceiling`]).
#[derive(Debug, Clone)]
pub struct ScriptedPolicy {
    schedule: ScriptedConfig,
    period_s: f64,
    /// Control steps before the turn starts.
    turn_delay_steps: u32,
    step: u32,
}

impl ScriptedPolicy {
    /// The schedule, run at one action every `control_period_s`.
    pub fn new(schedule: &ScriptedConfig, control_period_s: f64) -> Self {
        Self::with_turn_delay(schedule, control_period_s, 0.0)
    }

    /// The schedule with its turn starting `turn_delay_s` late (rounded to
    /// whole control steps); the travel starts at once.
    pub fn with_turn_delay(schedule: &ScriptedConfig, control_period_s: f64, turn_delay_s: f64) -> Self {
        let turn_delay_steps = (turn_delay_s / control_period_s).round().max(0.0) as u32;
        Self { schedule: schedule.clone(), period_s: control_period_s, turn_delay_steps, step: 0 }
    }

    /// The speed that covers what remains of `total` in step `step` of the
    /// motion, at most `speed`.
    fn ramp(&self, speed: f64, total: f64, step: u32) -> f64 {
        if speed == 0.0 {
            return 0.0;
        }
        let done = speed * self.period_s * f64::from(step);
        let left = (total - done) / total.signum();
        if left <= 0.0 {
            0.0
        } else {
            speed.signum() * (left / self.period_s).min(speed.abs())
        }
    }
}

impl Policy for ScriptedPolicy {
    fn reset(&mut self, _episode_seed: u64) {
        self.step = 0;
    }
    fn act(&mut self, _observation: &[f32]) -> [f64; 2] {
        let turn = match self.step.checked_sub(self.turn_delay_steps) {
            Some(turn_step) => self.ramp(self.schedule.angular_speed_rad_s, self.schedule.turn_angle_rad, turn_step),
            None => 0.0,
        };
        let action = [self.ramp(self.schedule.tool_speed_y_m_s, self.schedule.travel_y_m, self.step), turn];
        self.step += 1;
        action
    }
}
