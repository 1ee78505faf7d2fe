//! `[randomisation]`: what every episode draws anew (the robust preset).
//!
//! Each key is a closed range `[lo, hi]` from which a uniform draw is taken
//! at every reset (a range with `lo == hi` is a fixed value). A config
//! without this section is the fixed scene of `[scene]` and `[path]`, bit
//! for bit. With it, each episode draws the friction of the two contact
//! pairs the task depends on, the cuboid's size and mass, where it stands
//! (around the fixed scene's spot) and how it is turned, and the planned
//! path: a parabola z = a·s² + z_v in the vertical plane through the
//! cuboid's centre, turned with the cuboid's yaw, its vertex at the standing
//! cuboid's centre (so z_v follows the cuboid's length), running `path_travel_m`
//! toward one side of the vertex. The planner places the collar around the
//! cuboid at the vertex; the policy observes the path's parameters and the
//! cuboid's nominal size (the `robust` observation preset), never the
//! friction or the mass.
//!
//! The checks here are those the config alone can make. The actor checks
//! the rest against the robot when it builds its environment: that the
//! collar holds every drawn cuboid with `min_collar_clearance_m` to spare
//! and can turn far enough to level the smallest, and that the arm reaches
//! every start and path end the ranges allow.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{join, Validate};

/// Which way the planned path runs from its vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathDirections {
    /// Always toward +s (the fixed scene's +y when the yaw is 0).
    Positive,
    /// Always toward −s.
    Negative,
    /// Either, half of the episodes each.
    Either,
}

/// The ranges every episode draws from (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomisationConfig {
    /// Friction coefficient of the cuboid–end-effector pair: what
    /// evaluations (and `actor eval`, `sweep`, `ceiling`) draw.
    pub end_effector_friction: [f64; 2],
    /// The same pair's range for training episodes only (`actor run`'s
    /// collection; [`Config::for_training`](super::Config::for_training)):
    /// wider than `end_effector_friction`, the judged range's ends lie
    /// inside what the policy practised on; equal to it, training draws what
    /// it is judged on. Friction alone has such a range: it changes no
    /// geometry the actor checks against the robot.
    pub training_end_effector_friction: [f64; 2],
    /// The share of training episodes (`actor run`'s collection only, as the
    /// key above) that stand at the nominal scene: `[scene]`'s cuboid
    /// (size, mass) on its spot, unturned, under `[path]`'s parabola run
    /// toward +s (the geometry of
    /// [`Config::at_fixed_scene`](super::Config::at_fixed_scene)), with both
    /// frictions and the control loop still drawn. The report's scene is a
    /// single point of the drawn ranges, which the rest of training almost
    /// never visits. In [0, 1]; 0 draws what it drew without the key.
    pub training_nominal_scene_share: f64,
    /// The share of training episodes (`actor run`'s collection only) that
    /// replay an earlier training episode's seed which ended without a
    /// success, while one waits: the same draw and start, the policy's
    /// sampled actions anew. In [0, 1]; 0 replays nothing and draws what it
    /// drew without the key.
    pub training_failed_draw_share: f64,
    /// The most times one failed draw is replayed (at most 100).
    pub training_failed_draw_replays: u32,
    /// The most failed draws an actor keeps waiting (1 to 100,000); past
    /// it the oldest is dropped.
    pub training_failed_draw_memory: u32,
    /// Friction coefficient of the cuboid–desk pair.
    pub desk_friction: [f64; 2],
    /// Edge of the cuboid's square cross-section (m).
    pub cuboid_side_m: [f64; 2],
    /// The cuboid's length, its long axis standing upright (m).
    pub cuboid_length_m: [f64; 2],
    /// The cuboid's mass (kg).
    pub cuboid_mass_kg: [f64; 2],
    /// The cuboid's (and the path vertex's) offset in world x from the fixed
    /// scene's spot (m).
    pub start_offset_x_m: [f64; 2],
    /// The same in world y (m).
    pub start_offset_y_m: [f64; 2],
    /// The cuboid's yaw about world z, which turns the path's plane with it (deg).
    pub start_yaw_deg: [f64; 2],
    /// The path's curvature a in z = a·s² + z_v (1/m).
    pub path_curvature_per_m: [f64; 2],
    /// Which way the path runs from its vertex.
    pub path_directions: PathDirections,
    /// How far the path runs from the vertex, along s (m): the reference
    /// moves within [0, this] in the path's direction.
    pub path_travel_m: f64,
    /// The collar must leave at least this gap on each side of the widest
    /// drawn cuboid (m): the design clearance.
    pub min_collar_clearance_m: f64,
    /// A drawn start the arm cannot serve (out of its reach, or a joint past
    /// its limit: the actor checks the ranges' corners, which does not prove
    /// every inside point) is drawn again from the same episode seed's
    /// stream, counted, at most this many times; then that episode is the
    /// fixed scene (counted and logged). Never a crash.
    pub max_redraws: u32,
    /// The robot's control loop, drawn per episode in place of
    /// `control.action_delay_s`: the time from an observation to its
    /// action's effect (s). `[x, x]` draws nothing (the draws' stream stays
    /// what it was without the key).
    pub action_delay_s: [f64; 2],
    /// The same for `observation.noise_std`: the std of the noise on the
    /// measured entries (the observation's units).
    pub observation_noise_std: [f64; 2],
    /// The same for `control.joint_acceleration_limit_rad_s2`: speedj's
    /// bound on the commanded joint speeds (rad/s²). `[0, 0]` is no bound;
    /// a range that draws starts above 0 (0 means no bound, not the
    /// tightest one).
    pub joint_acceleration_limit_rad_s2: [f64; 2],
}

/// A checked `[lo, hi]` range inside `[min, max]`.
fn range(p: &str, key: &str, r: [f64; 2], min: f64, max: f64) -> Result<(), InvalidValue> {
    let [lo, hi] = r;
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return Err(InvalidValue::new(
            join(p, key),
            r,
            "must be a range [lo, hi] of finite numbers with lo <= hi (lo = hi draws a fixed value)",
        ));
    }
    if lo < min || hi > max {
        return Err(InvalidValue::new(join(p, key), r, format!("must lie within [{min}, {max}]")));
    }
    Ok(())
}

impl Validate for RandomisationConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        range(p, "end_effector_friction", self.end_effector_friction, 0.0, 2.0)?;
        range(p, "training_end_effector_friction", self.training_end_effector_friction, 0.0, 2.0)?;
        super::validate::in_range(p, "training_nominal_scene_share", self.training_nominal_scene_share, 0.0, 1.0)?;
        super::validate::in_range(p, "training_failed_draw_share", self.training_failed_draw_share, 0.0, 1.0)?;
        if self.training_failed_draw_replays > 100 {
            return Err(InvalidValue::new(
                join(p, "training_failed_draw_replays"),
                self.training_failed_draw_replays,
                "must be at most 100 (a draw failed that often is likely out of reach: see deploy/ceiling.sh)",
            ));
        }
        if !(1..=100_000).contains(&self.training_failed_draw_memory) {
            return Err(InvalidValue::new(
                join(p, "training_failed_draw_memory"),
                self.training_failed_draw_memory,
                "must be in [1, 100000] failed draws per actor",
            ));
        }
        range(p, "desk_friction", self.desk_friction, 0.0, 2.0)?;
        range(p, "cuboid_side_m", self.cuboid_side_m, 0.005, 0.5)?;
        range(p, "cuboid_length_m", self.cuboid_length_m, 0.05, 2.0)?;
        range(p, "cuboid_mass_kg", self.cuboid_mass_kg, 0.001, 10.0)?;
        range(p, "start_offset_x_m", self.start_offset_x_m, -0.5, 0.5)?;
        range(p, "start_offset_y_m", self.start_offset_y_m, -0.5, 0.5)?;
        range(p, "start_yaw_deg", self.start_yaw_deg, -90.0, 90.0)?;
        range(p, "path_curvature_per_m", self.path_curvature_per_m, 1e-3, 100.0)?;
        super::validate::in_range(p, "path_travel_m", self.path_travel_m, 0.01, 2.0)?;
        super::validate::in_range(p, "min_collar_clearance_m", self.min_collar_clearance_m, 0.0, 0.1)?;
        range(p, "action_delay_s", self.action_delay_s, 0.0, 1.0)?;
        range(p, "observation_noise_std", self.observation_noise_std, 0.0, 1.0)?;
        range(p, "joint_acceleration_limit_rad_s2", self.joint_acceleration_limit_rad_s2, 0.0, 1000.0)?;
        let [lo, hi] = self.joint_acceleration_limit_rad_s2;
        if lo == 0.0 && hi > 0.0 {
            return Err(InvalidValue::new(
                join(p, "joint_acceleration_limit_rad_s2"),
                self.joint_acceleration_limit_rad_s2,
                "draws 0 (no bound) beside bounds: start the range above 0, or give [0, 0] for none",
            ));
        }
        if self.max_redraws > 1000 {
            return Err(InvalidValue::new(
                join(p, "max_redraws"),
                self.max_redraws,
                "must be at most 1000 (draws the arm cannot serve should be rare: narrow the ranges instead)",
            ));
        }
        // A cuboid longer than it is wide stands on its end and lies in the collar.
        if self.cuboid_length_m[0] < 2.0 * self.cuboid_side_m[1] {
            return Err(InvalidValue::new(
                join(p, "cuboid_length_m"),
                self.cuboid_length_m,
                format!(
                    "the shortest cuboid must be at least twice as long as the widest is wide ({} m): it stands \
                     on its end and is picked lying across the collar",
                    self.cuboid_side_m[1]
                ),
            ));
        }
        Ok(())
    }
}

impl super::Config {
    /// This config with `[randomisation]`'s ranges collapsed to the fixed
    /// scene of `[scene]` and `[path]` (the report's: its friction, its
    /// cuboid where the path's vertex is, turned as the path, and its
    /// parabola, run toward +s), keeping the start noise of `[episode]` and
    /// every other section; a config without `[randomisation]` is returned
    /// as it is. A policy trained on drawn scenes is judged on the report's
    /// own scene this way (`actor eval --fixed-scene`).
    pub fn at_fixed_scene(&self) -> super::Config {
        let mut config = self.clone();
        let s = &self.scene;
        if let Some(r) = config.randomisation.as_mut() {
            let fixed = |v: f64| [v, v];
            r.end_effector_friction = fixed(s.end_effector_friction.min(s.cuboid_friction));
            r.training_end_effector_friction = r.end_effector_friction;
            r.desk_friction = fixed(s.desk_friction.min(s.cuboid_friction));
            r.cuboid_side_m = fixed(s.cuboid_size_m[0]);
            r.cuboid_length_m = fixed(s.cuboid_size_m[2]);
            r.cuboid_mass_kg = fixed(s.cuboid_mass_kg);
            r.start_offset_x_m = fixed(0.0);
            r.start_offset_y_m = fixed(0.0);
            r.start_yaw_deg = fixed(0.0);
            r.path_curvature_per_m = fixed(self.path.a_per_m);
            r.path_directions = PathDirections::Positive;
        }
        config
    }

    /// This config as training episodes draw it: `[randomisation]`'s
    /// cuboid–end-effector friction from `training_end_effector_friction`
    /// instead of the judged `end_effector_friction`, every other key as it
    /// is; a config without `[randomisation]` is returned as it is. Only
    /// `actor run`'s training environment is built from it: evaluations,
    /// the final evaluation, `actor eval`, `sweep` and `ceiling` draw the
    /// judged ranges.
    pub fn for_training(&self) -> super::Config {
        let mut config = self.clone();
        if let Some(r) = config.randomisation.as_mut() {
            r.end_effector_friction = r.training_end_effector_friction;
        }
        config
    }
}
