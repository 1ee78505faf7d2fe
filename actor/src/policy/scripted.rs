//! The hand-designed controller that proves the task can be solved here.

use grasp_protocol::config::ScriptedConfig;

use super::Policy;

/// Open loop on time: turn the collar by `turn_angle_rad` and move along the
/// path by `travel_y_m`, each at its configured speed, then hold still
/// (`[scripted]` in the config).
#[derive(Debug, Clone)]
pub struct ScriptedPolicy {
    schedule: ScriptedConfig,
    period_s: f64,
    step: u32,
}

impl ScriptedPolicy {
    /// The schedule, run at one action every `control_period_s`.
    pub fn new(schedule: &ScriptedConfig, control_period_s: f64) -> Self {
        Self { schedule: schedule.clone(), period_s: control_period_s, step: 0 }
    }

    /// The speed that covers what remains of `total` in this step, at most `speed`.
    fn ramp(&self, speed: f64, total: f64) -> f64 {
        if speed == 0.0 {
            return 0.0;
        }
        let done = speed * self.period_s * f64::from(self.step);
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
        let action = [
            self.ramp(self.schedule.tool_speed_y_m_s, self.schedule.travel_y_m),
            self.ramp(self.schedule.angular_speed_rad_s, self.schedule.turn_angle_rad),
        ];
        self.step += 1;
        action
    }
}
