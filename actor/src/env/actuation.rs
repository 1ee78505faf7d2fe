//! One control step's actuation: the action through the robot's control
//! loop (its delay, the resolved-rate controller, the joint speeds'
//! acceleration bound) into the joint servos, over the physics substeps.

use super::Environment;
use crate::control::Action;
use crate::robot::NUM_JOINTS;

impl Environment {
    /// Runs the physics substeps of one control step with `action` (clipped)
    /// given at its start. An error names a physics blow-up.
    pub(super) fn actuate(&mut self, action: Action) -> Result<(), String> {
        let period = self.config.physics.control_period_s;
        // The action takes effect control.action_delay_s after this step's
        // start; until then the one in effect holds. The controller commands
        // joint speeds for each stretch of constant action (one stretch, the
        // whole period, without a delay).
        let n = u64::from(self.config.physics.substeps_per_control_step);
        let step_start = u64::from(self.steps) * n;
        self.delay.give(step_start, action);
        let mut qd = [0.0; NUM_JOINTS];
        // The joint servos' reference moves at the commanded speed (ramped by
        // control.joint_acceleration_limit_rad_s2), substep by substep, never
        // more than servo_max_lag_rad from the joint itself.
        let dt = self.config.dt_s();
        let lag = self.config.control.servo_max_lag_rad;
        for substep in step_start..step_start + n {
            if self.delay.advance(substep) || substep == step_start {
                let end = self.delay.next_change().filter(|&c| c < step_start + n).unwrap_or(step_start + n);
                let stretch_s = if end - substep == n { period } else { period * (end - substep) as f64 / n as f64 };
                qd = self.controller.command(&self.scene.joint_angles(), self.delay.in_effect(), stretch_s);
            }
            let qd = self.ramp.follow(&qd, dt);
            let q = self.scene.joint_angles();
            for i in 0..NUM_JOINTS {
                self.servo_reference_rad[i] = (self.servo_reference_rad[i] + qd[i] * dt).clamp(q[i] - lag, q[i] + lag);
            }
            self.scene.drive_joints(&self.servo_reference_rad, &qd, &self.servo);
            self.scene.step();
            if self.scene.quarantined() {
                return Err("rapier quarantined a body whose state went non-finite".to_owned());
            }
            self.peaks.record(&self.scene.joint_velocities(), dt);
            if let Some(torques) = self.scene.needed_torques_nm() {
                self.peaks.record_torques(&torques, &self.scene.motor_torque_limits_nm());
            }
        }
        Ok(())
    }
}
