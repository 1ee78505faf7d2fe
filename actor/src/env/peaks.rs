//! The arm's peak joint speeds and accelerations over an episode, sampled
//! every physics step from the simulated joints: what a real UR-10 would
//! have to do, against its published limits (`actor eval`'s `joint_peaks`).

use serde::Serialize;

use crate::robot::NUM_JOINTS;

/// Per joint, base to wrist 3: the largest |speed| and |acceleration| seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct JointPeaks {
    /// Largest |joint speed| (rad/s).
    pub speed_rad_s: [f64; NUM_JOINTS],
    /// Largest |joint acceleration| (rad/s²): the change of speed over one physics step.
    pub acceleration_rad_s2: [f64; NUM_JOINTS],
}

impl JointPeaks {
    /// The larger of each entry of `self` and `other`.
    pub fn merge(&mut self, other: &JointPeaks) {
        for i in 0..NUM_JOINTS {
            self.speed_rad_s[i] = self.speed_rad_s[i].max(other.speed_rad_s[i]);
            self.acceleration_rad_s2[i] = self.acceleration_rad_s2[i].max(other.acceleration_rad_s2[i]);
        }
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

    /// The peaks so far.
    pub fn peaks(&self) -> &JointPeaks {
        &self.peaks
    }
}
