//! The sweeps' records: one JSON line per policy and value of the swept
//! [`Knob`] (the friction coefficient, the joint acceleration limit or the
//! action delay), written by `actor sweep` (`grasp_actor::sweep`, which
//! measures them) and drawn by `learner plot-sweep` (`deploy/sweep.sh` runs both).

use serde::{Deserialize, Serialize};

use crate::evaluation::EvaluationTotals;

/// What a sweep varies from point to point (`actor sweep`'s `--friction`,
/// `--joint-acceleration-limit` or `--action-delay`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Knob {
    /// The friction coefficient μ of the cuboid–end-effector pair
    /// (dimensionless). Lines written before the other knobs existed carry
    /// no knob and mean this one.
    #[default]
    Friction,
    /// `control.joint_acceleration_limit_rad_s2`: speedj's bound on the
    /// commanded joint speeds (rad/s²; 0 = none).
    JointAccelerationLimit,
    /// `control.action_delay_s` (or `randomisation.action_delay_s` as
    /// `[v, v]` in a preset that draws it): the time from an observation to
    /// its action's effect (s).
    ActionDelay,
}

impl Knob {
    /// Every knob.
    pub const ALL: [Knob; 3] = [Knob::Friction, Knob::JointAccelerationLimit, Knob::ActionDelay];

    /// The knob's name in a sweep line and in `actor sweep`'s flag
    /// (`--friction`, `--joint-acceleration-limit`, `--action-delay`, with `-` for `_`).
    pub fn name(self) -> &'static str {
        match self {
            Knob::Friction => "friction",
            Knob::JointAccelerationLimit => "joint_acceleration_limit",
            Knob::ActionDelay => "action_delay",
        }
    }
}

/// Mean and quantiles of one measure over a point's successful episodes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spread {
    /// The mean.
    pub mean: f64,
    /// The 10th percentile (nearest rank).
    pub p10: f64,
    /// The median (nearest rank).
    pub p50: f64,
    /// The 90th percentile (nearest rank).
    pub p90: f64,
}

impl Spread {
    /// The spread of `values`; `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let rank = |q: f64| nearest_rank(&sorted, q).expect("values is not empty");
        Some(Spread {
            mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
            p10: rank(0.1),
            p50: rank(0.5),
            p90: rank(0.9),
        })
    }
}

/// The `q` quantile (`0..=1`) of the ascending `sorted` by nearest rank:
/// the value at rank ⌈q·n⌉ (at least the first); `None` when empty.
pub fn nearest_rank(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    (n > 0).then(|| sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1])
}

/// One point of a sweep: one policy at one value of the knob (a JSON line of `actor sweep`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPoint {
    /// The series this point belongs to (`--label`).
    pub label: String,
    /// What the sweep varies (absent in lines written before there were
    /// other knobs than friction).
    #[serde(default)]
    pub knob: Knob,
    /// The knob's value at this point, in its unit ([`Knob`]); such lines
    /// called it `friction`.
    #[serde(alias = "friction")]
    pub value: f64,
    /// The study seed (`grasp_protocol::seeds::SeedSet::study`) of the episodes.
    pub seed: u64,
    /// The episodes' ends, returns and lengths (its JSON carries the
    /// success rate and the means too).
    pub totals: EvaluationTotals,
    /// Over the successful episodes: the tool point's progress along the
    /// planned path before the cuboid left the desk (m).
    pub path_progress_before_lift_off_m: Option<Spread>,
    /// Over the successful episodes: the distance the tool point moved
    /// before the cuboid left the desk (m).
    pub tool_travel_before_lift_off_m: Option<Spread>,
    /// Over the successful episodes: the end effector's peak angular speed (rad/s).
    pub peak_angular_speed_rad_s: Option<Spread>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_uses_nearest_ranks_and_is_none_without_values() {
        assert_eq!(Spread::of(&[]), None);
        let s = Spread::of(&[5.0, 1.0, 4.0, 2.0, 3.0, 6.0, 7.0, 8.0, 9.0, 10.0]).unwrap();
        assert_eq!((s.mean, s.p10, s.p50, s.p90), (5.5, 1.0, 5.0, 9.0));
    }

    #[test]
    fn a_knob_is_written_by_its_name_and_a_line_from_before_knobs_reads_as_friction() {
        for knob in Knob::ALL {
            assert_eq!(serde_json::to_string(&knob).unwrap(), format!("\"{}\"", knob.name()));
        }
        let point = SweepPoint {
            label: "fast".into(),
            knob: Knob::ActionDelay,
            value: 0.3,
            seed: 0,
            totals: EvaluationTotals::default(),
            path_progress_before_lift_off_m: None,
            tool_travel_before_lift_off_m: None,
            peak_angular_speed_rad_s: None,
        };
        let mut line = serde_json::to_value(&point).unwrap();
        assert_eq!((&line["knob"], &line["value"]), (&serde_json::json!("action_delay"), &serde_json::json!(0.3)));
        // A line as `actor sweep` wrote it before the knobs: no knob, the value named `friction`.
        let fields = line.as_object_mut().unwrap();
        fields.remove("knob");
        let value = fields.remove("value").unwrap();
        fields.insert("friction".into(), value);
        let old: SweepPoint = serde_json::from_value(line).unwrap();
        assert_eq!((old.knob, old.value), (Knob::Friction, 0.3));
    }
}
