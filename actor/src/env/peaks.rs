//! The arm's peak joint speeds and accelerations over an episode, sampled
//! every physics step from the simulated joints: what a real UR-10 would
//! have to do, against its published limits (`actor eval`'s `joint_peaks`);
//! with the velocity-driven arm also the torques its motion needs.

use serde::Serialize;

use crate::robot::NUM_JOINTS;

/// Per joint, base to wrist 3: the largest |speed| and |acceleration| seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct JointPeaks {
    /// Largest |joint speed| (rad/s).
    pub speed_rad_s: [f64; NUM_JOINTS],
    /// Largest |joint acceleration| (rad/s²): the change of speed over one physics step.
    pub acceleration_rad_s2: [f64; NUM_JOINTS],
    /// Largest |torque| the motion needed (N·m; inverse dynamics with the
    /// contact forces): the velocity-driven arm only, `None` for the torque
    /// servos (bounded by the effort limits, and not reported by rapier).
    pub torque_nm: Option<[f64; NUM_JOINTS]>,
    /// Physics steps in which some joint needed more than its URDF effort
    /// limit (the velocity-driven arm; a UR-10 would stop there).
    pub steps_over_effort_limit: u64,
}

impl JointPeaks {
    /// The larger of each entry of `self` and `other`.
    pub fn merge(&mut self, other: &JointPeaks) {
        for i in 0..NUM_JOINTS {
            self.speed_rad_s[i] = self.speed_rad_s[i].max(other.speed_rad_s[i]);
            self.acceleration_rad_s2[i] = self.acceleration_rad_s2[i].max(other.acceleration_rad_s2[i]);
        }
        if let Some(theirs) = other.torque_nm {
            let ours = self.torque_nm.get_or_insert([0.0; NUM_JOINTS]);
            for i in 0..NUM_JOINTS {
                ours[i] = ours[i].max(theirs[i]);
            }
        }
        self.steps_over_effort_limit += other.steps_over_effort_limit;
    }
}

/// Follows one episode's joint speeds, physics step by physics step.
#[derive(Debug, Clone, Default)]
pub struct PeakWatch {
    peaks: JointPeaks,
    last_rad_s: [f64; NUM_JOINTS],
}

impl PeakWatch {
    /// A new episode, the arm at rest.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The joints' speeds after a physics step of `dt_s`.
    pub fn record(&mut self, speeds_rad_s: &[f64; NUM_JOINTS], dt_s: f64) {
        for i in 0..NUM_JOINTS {
            let p = &mut self.peaks;
            p.speed_rad_s[i] = p.speed_rad_s[i].max(speeds_rad_s[i].abs());
            p.acceleration_rad_s2[i] =
                p.acceleration_rad_s2[i].max((speeds_rad_s[i] - self.last_rad_s[i]).abs() / dt_s);
        }
        self.last_rad_s = *speeds_rad_s;
    }

    /// The torques a physics step needed (N·m), against the effort limits (N·m).
    pub fn record_torques(&mut self, torques_nm: &[f64; NUM_JOINTS], limits_nm: &[f64; NUM_JOINTS]) {
        let peak = self.peaks.torque_nm.get_or_insert([0.0; NUM_JOINTS]);
        for i in 0..NUM_JOINTS {
            peak[i] = peak[i].max(torques_nm[i].abs());
        }
        if torques_nm.iter().zip(limits_nm).any(|(t, l)| t.abs() > *l) {
            self.peaks.steps_over_effort_limit += 1;
        }
    }

    /// The peaks so far.
    pub fn peaks(&self) -> &JointPeaks {
        &self.peaks
    }
}
