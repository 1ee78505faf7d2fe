//! The commanded joint speeds as the robot's own controller follows them:
//! each moves toward its target at a bounded acceleration, as UR's
//! `speedj(qd, a, t)` ramps to `qd` at `a` (`control.joint_acceleration_limit_rad_s2`).

use crate::robot::NUM_JOINTS;

/// Joint speeds ramped toward their targets.
#[derive(Debug, Clone)]
pub struct JointSpeedRamp {
    /// rad/s²; 0 = no bound.
    limit_rad_s2: f64,
    speeds_rad_s: [f64; NUM_JOINTS],
}

impl JointSpeedRamp {
    /// Speeds that change at most `limit_rad_s2` (0: at once), from standing still.
    pub fn new(limit_rad_s2: f64) -> Self {
        Self { limit_rad_s2, speeds_rad_s: [0.0; NUM_JOINTS] }
    }

    /// One physics step of `dt_s` toward `target_rad_s`: the speeds to hold
    /// in it. Without a bound, the target itself.
    pub fn follow(&mut self, target_rad_s: &[f64; NUM_JOINTS], dt_s: f64) -> [f64; NUM_JOINTS] {
        if self.limit_rad_s2 == 0.0 {
            self.speeds_rad_s = *target_rad_s;
        } else {
            let max_change = self.limit_rad_s2 * dt_s;
            for (s, t) in self.speeds_rad_s.iter_mut().zip(target_rad_s) {
                *s += (t - *s).clamp(-max_change, max_change);
            }
        }
        self.speeds_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_reach_their_target_at_the_bounded_acceleration_and_at_once_without_one() {
        let target = [1.0, -2.0, 0.5, 0.0, 3.0, -0.1];
        let mut free = JointSpeedRamp::new(0.0);
        assert_eq!(free.follow(&target, 0.01), target);
        let mut ramp = JointSpeedRamp::new(10.0);
        let first = ramp.follow(&target, 0.01);
        assert_eq!(first, [0.1, -0.1, 0.1, 0.0, 0.1, -0.1]);
        for _ in 0..29 {
            ramp.follow(&target, 0.01);
        }
        let later = ramp.follow(&target, 0.01);
        assert!((later[4] - 3.0).abs() < 1e-12 && (later[1] + 2.0).abs() < 1e-12, "{later:?}");
        let mut again = JointSpeedRamp::new(10.0);
        assert_eq!(again.follow(&[0.0; NUM_JOINTS], 0.01), [0.0; NUM_JOINTS], "a new ramp stands still");
    }
}
