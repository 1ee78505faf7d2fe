//! What an episode's reset draws: the scene's physical parameters, the
//! cuboid's start, and the planned path ([`EpisodeDraw`]), from the
//! episode's seed, uniformly from `[randomisation]`'s ranges, or the fixed
//! scene's values when the config has no such section. Also the check that
//! the ranges suit the robot ([`check_ranges`]): the actor refuses ranges
//! whose draws the collar could not hold or the arm could not reach, before
//! any episode runs.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use grasp_protocol::config::{Config, PathDirections, RandomisationConfig};

use crate::control::{PathSummary, PlannedPath};
use crate::robot::{solve_ik, Collar, IkSettings, Kinematics, NUM_JOINTS};

/// Everything one episode starts from, as drawn (written to traces).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeDraw {
    /// Friction coefficient of the cuboid–end-effector pair.
    pub end_effector_friction: f64,
    /// Friction coefficient of the cuboid–desk pair.
    pub desk_friction: f64,
    /// The cuboid's edges (m): side, side, length (the long axis upright).
    pub cuboid_size_m: [f64; 3],
    /// The cuboid's mass (kg).
    pub cuboid_mass_kg: f64,
    /// The planned path.
    pub path: PathSummary,
    /// Where the cuboid stands relative to the path's vertex, in world x
    /// and y (m): the start noise (`episode.cuboid_position_noise_m`).
    pub cuboid_offset_m: [f64; 2],
    /// The cuboid's yaw relative to the path's plane (rad): the start noise
    /// (`episode.cuboid_yaw_noise_deg`).
    pub cuboid_yaw_offset_rad: f64,
    /// True when drawn from `[randomisation]`; false for the fixed scene.
    pub randomised: bool,
    /// The episode's action delay (s): `[randomisation]`'s draw, else
    /// `control.action_delay_s`.
    pub action_delay_s: f64,
    /// The episode's observation noise (std, the observation's units):
    /// `[randomisation]`'s draw, else `observation.noise_std`.
    pub observation_noise_std: f64,
    /// The episode's bound on the joint speeds' change (rad/s², 0 = none):
    /// `[randomisation]`'s draw, else `control.joint_acceleration_limit_rad_s2`.
    pub joint_acceleration_limit_rad_s2: f64,
}

/// An episode's draw with the path it plans.
#[derive(Debug, Clone)]
pub struct Drawn {
    /// The values.
    pub draw: EpisodeDraw,
    /// The planned path.
    pub path: PlannedPath,
}

impl Drawn {
    /// The cuboid's start pose (world).
    pub fn cuboid_pose(&self, desk_top_height_m: f64) -> Isometry3<f64> {
        let d = &self.draw;
        let v = d.path.vertex_m;
        Isometry3::from_parts(
            Translation3::new(
                v[0] + d.cuboid_offset_m[0],
                v[1] + d.cuboid_offset_m[1],
                desk_top_height_m + 0.5 * d.cuboid_size_m[2],
            ),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), d.path.yaw_rad + d.cuboid_yaw_offset_rad),
        )
    }
}

/// A uniform draw from `[lo, hi]` (exactly `lo` when `lo == hi`).
fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// `lo` for a range `[lo, lo]` (without a draw), else a uniform draw from it.
fn fixed_or_uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if lo == hi {
        lo
    } else {
        uniform(rng, [lo, hi])
    }
}

/// The fixed scene's spot: where `[path]`'s vertex is.
pub fn nominal_vertex(config: &Config) -> Point3<f64> {
    let y = config.path.vertex_y_m();
    Point3::new(config.path.plane_x_m, y, config.path.z_at(y))
}

/// What shapes a randomised draw's path.
#[derive(Debug, Clone, Copy)]
struct PathChoice {
    /// The vertex's offset from the fixed scene's in world x and y (m).
    offset_m: [f64; 2],
    /// The cuboid's length (m): the vertex is its standing centre.
    length_m: f64,
    /// The plane's yaw (rad).
    yaw_rad: f64,
    /// a of z = a·s² + z_v (1/m).
    curvature_per_m: f64,
    /// ±1.
    direction: f64,
}

/// The path of a randomised draw.
fn drawn_path(config: &Config, r: &RandomisationConfig, c: &PathChoice) -> PlannedPath {
    let nominal = nominal_vertex(config);
    let vertex = Point3::new(
        nominal.x + c.offset_m[0],
        nominal.y + c.offset_m[1],
        config.scene.desk_top_height_m + 0.5 * c.length_m,
    );
    PlannedPath::drawn(vertex, c.yaw_rad, c.curvature_per_m, c.direction, r.path_travel_m)
}

/// The nominal scene's geometry in the drawn scenes' terms: `[scene]`'s
/// cuboid on its spot, unturned, under `[path]`'s parabola run toward +s
/// (what [`Config::at_fixed_scene`] collapses the ranges to).
fn nominal_geometry(config: &Config) -> ([f64; 3], f64, PathChoice) {
    let s = &config.scene;
    let length = s.cuboid_size_m[2];
    let choice = PathChoice {
        offset_m: [0.0, 0.0],
        length_m: length,
        yaw_rad: 0.0,
        curvature_per_m: config.path.a_per_m,
        direction: 1.0,
    };
    ([s.cuboid_size_m[0], s.cuboid_size_m[0], length], s.cuboid_mass_kg, choice)
}

/// The drawn scene's geometry: the cuboid's size and mass and the path,
/// drawn from `r` in the order they always were.
fn drawn_geometry(r: &RandomisationConfig, rng: &mut ChaCha8Rng) -> ([f64; 3], f64, PathChoice) {
    let side = uniform(rng, r.cuboid_side_m);
    let length = uniform(rng, r.cuboid_length_m);
    let mass = uniform(rng, r.cuboid_mass_kg);
    let x = uniform(rng, r.start_offset_x_m);
    let y = uniform(rng, r.start_offset_y_m);
    let yaw = uniform(rng, r.start_yaw_deg).to_radians();
    let a = uniform(rng, r.path_curvature_per_m);
    let direction = match r.path_directions {
        PathDirections::Positive => 1.0,
        PathDirections::Negative => -1.0,
        PathDirections::Either => {
            if rng.random_bool(0.5) {
                1.0
            } else {
                -1.0
            }
        }
    };
    let choice = PathChoice { offset_m: [x, y], length_m: length, yaw_rad: yaw, curvature_per_m: a, direction };
    ([side, side, length], mass, choice)
}

/// Draws episode values from `rng` (seeded from the episode seed). Without
/// `[randomisation]` this is the fixed scene with its start noise, drawn
/// exactly as it always was (the same three draws in the same order).
/// With it, a share `nominal_scene_share` of the draws (training's
/// `randomisation.training_nominal_scene_share`; 0 for evaluations, which
/// then draw exactly what they drew before the share existed) keep the two
/// frictions and the control loop drawn but stand at the nominal geometry.
pub fn draw(config: &Config, nominal_scene_share: f64, rng: &mut ChaCha8Rng) -> Drawn {
    let s = &config.scene;
    let (path, ee, desk, size, mass, randomised) = match &config.randomisation {
        None => (
            PlannedPath::fixed(&config.path),
            s.end_effector_friction.min(s.cuboid_friction),
            s.desk_friction.min(s.cuboid_friction),
            s.cuboid_size_m,
            s.cuboid_mass_kg,
            false,
        ),
        Some(r) => {
            let ee = uniform(rng, r.end_effector_friction);
            let desk = uniform(rng, r.desk_friction);
            // Drawn only when there is a share, so that evaluations' streams stay as they were.
            let at_nominal = nominal_scene_share > 0.0 && rng.random::<f64>() < nominal_scene_share;
            let (size, mass, choice) = if at_nominal { nominal_geometry(config) } else { drawn_geometry(r, rng) };
            (drawn_path(config, r, &choice), ee, desk, size, mass, true)
        }
    };
    // The start noise: the cuboid stands a little off the planned spot.
    let noise = config.episode.cuboid_position_noise_m;
    let yaw_noise = config.episode.cuboid_yaw_noise_deg.to_radians();
    let (dx, dy, yaw) = (
        rng.random_range(-1.0..=1.0) * noise,
        rng.random_range(-1.0..=1.0) * noise,
        rng.random_range(-1.0..=1.0) * yaw_noise,
    );
    // The control loop, drawn last so that the draws above stay what they
    // were; a fixed range draws nothing.
    let (action_delay_s, observation_noise_std, joint_acceleration_limit_rad_s2) =
        match (&config.randomisation, randomised) {
            (Some(r), true) => (
                fixed_or_uniform(rng, r.action_delay_s),
                fixed_or_uniform(rng, r.observation_noise_std),
                fixed_or_uniform(rng, r.joint_acceleration_limit_rad_s2),
            ),
            _ => (
                config.control.action_delay_s,
                config.observation.noise_std,
                config.control.joint_acceleration_limit_rad_s2,
            ),
        };
    let draw = EpisodeDraw {
        end_effector_friction: ee,
        desk_friction: desk,
        cuboid_size_m: size,
        cuboid_mass_kg: mass,
        path: path.summary(),
        cuboid_offset_m: [dx, dy],
        cuboid_yaw_offset_rad: yaw,
        randomised,
        action_delay_s,
        observation_noise_std,
        joint_acceleration_limit_rad_s2,
    };
    Drawn { draw, path }
}

/// The ranges do not suit the robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value}: {message}")]
pub struct RangeError {
    /// The dotted key of the range at fault.
    pub key: String,
    /// Its value as written.
    pub value: String,
    /// What is wrong, and the fix.
    pub message: String,
}

/// The angle at which a cuboid of `side` jams in a collar (rad): where it
/// touches two opposite walls, `(side + 2c)·cos α − depth·sin α = side`.
pub fn jam_angle_rad(collar: &Collar, side_m: f64) -> f64 {
    let (w, d) = (collar.inner_width_m, collar.depth_m);
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if w * mid.cos() - d * mid.sin() > side_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The start the planner would give a draw: the tool point at the path's
/// vertex, the collar horizontal around the cuboid and turned to the
/// path's yaw (the fixed scene's start orientation, turned about world z).
pub fn start_pose(path: &PlannedPath, fixed_start_rotation: &UnitQuaternion<f64>) -> Isometry3<f64> {
    let s = path.summary();
    let v = s.vertex_m;
    Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.yaw_rad) * fixed_start_rotation,
    )
}

/// Checks `[randomisation]` against the robot: every drawn cuboid fits the
/// collar with `min_collar_clearance_m` on each side, the collar can turn
/// far enough (`control.ee_angle_max_rad`) to level the smallest cuboid
/// (90° plus its jam angle), and the arm reaches the start and the path's
/// end of every corner of the start, length, curvature and direction ranges
/// within its joint limits. Errors name the key to change.
pub fn check_ranges(
    config: &Config,
    collar: Option<&Collar>,
    kinematics: &Kinematics,
    base_pose: &Isometry3<f64>,
    fixed_start_rotation: &UnitQuaternion<f64>,
    seed_q_rad: &[f64; NUM_JOINTS],
    joint_limits_rad: &[(f64, f64); NUM_JOINTS],
) -> Result<(), RangeError> {
    let Some(r) = &config.randomisation else { return Ok(()) };
    let err =
        |key: &str, value: String, message: String| RangeError { key: format!("randomisation.{key}"), value, message };
    let side = r.cuboid_side_m;
    let collar = collar.ok_or_else(|| {
        err(
            "cuboid_side_m",
            format!("{side:?}"),
            "the end effector has no collar around the tool point to hold a cuboid".into(),
        )
    })?;
    let room = collar.inner_width_m - 2.0 * r.min_collar_clearance_m;
    if side[1] > room + 1e-12 {
        return Err(err(
            "cuboid_side_m",
            format!("{side:?}"),
            format!(
                "the collar's hole is {:.4} m wide ({}); with randomisation.min_collar_clearance_m = {} per side it holds \
                 cuboids up to {:.4} m: lower the range's top or use a wider collar",
                collar.inner_width_m,
                config.scene.end_effector_urdf.display(),
                r.min_collar_clearance_m,
                room
            ),
        ));
    }
    let level = std::f64::consts::FRAC_PI_2 + jam_angle_rad(collar, side[0]);
    if level > config.control.ee_angle_max_rad {
        return Err(err(
            "cuboid_side_m",
            format!("{side:?}"),
            format!(
                "a {:.3} m cuboid jams {:.1}° off the collar's axis, so levelling it takes a {:.1}° turn, more than \
                 control.ee_angle_max_rad = {:.3} rad allows: raise the range's bottom or use a tighter collar",
                side[0],
                jam_angle_rad(collar, side[0]).to_degrees(),
                level.to_degrees(),
                config.control.ee_angle_max_rad
            ),
        ));
    }
    // The arm must reach every corner's start and path end.
    let base_inverse = base_pose.inverse();
    let directions: &[f64] = match r.path_directions {
        PathDirections::Positive => &[1.0],
        PathDirections::Negative => &[-1.0],
        PathDirections::Either => &[1.0, -1.0],
    };
    for &x in &r.start_offset_x_m {
        for &y in &r.start_offset_y_m {
            for &yaw_deg in &r.start_yaw_deg {
                for &length in &r.cuboid_length_m {
                    for &a in &r.path_curvature_per_m {
                        for &d in directions {
                            let choice = PathChoice {
                                offset_m: [x, y],
                                length_m: length,
                                yaw_rad: yaw_deg.to_radians(),
                                curvature_per_m: a,
                                direction: d,
                            };
                            let path = drawn_path(config, r, &choice);
                            let start = start_pose(&path, fixed_start_rotation);
                            let (lo, hi) = path.s_range_m();
                            let end_s = if d > 0.0 { hi } else { lo };
                            let end =
                                Isometry3::from_parts(Translation3::from(path.point_at(end_s).coords), start.rotation);
                            for (what, target) in [("start", start), ("path end", end)] {
                                let corner = format!(
                                    "the {what} of the draw with x offset {x} m, y offset {y} m, yaw {yaw_deg}°, \
                                     length {length} m, curvature {a} 1/m, direction {d:+}"
                                );
                                let q =
                                    solve_ik(kinematics, &(base_inverse * target), seed_q_rad, &IkSettings::default())
                                        .map_err(|e| {
                                            err(
                                                "start_offset_x_m",
                                                format!("{:?}", r.start_offset_x_m),
                                                format!(
                                                "{corner} is out of the arm's reach ({e}); narrow the start, length or \
                                                 curvature ranges (randomisation.start_offset_*, start_yaw_deg, \
                                                 cuboid_length_m, path_curvature_per_m, path_travel_m)"
                                            ),
                                            )
                                        })?;
                                if let Some(i) = (0..NUM_JOINTS)
                                    .find(|&i| !(joint_limits_rad[i].0..=joint_limits_rad[i].1).contains(&q[i]))
                                {
                                    return Err(err(
                                        "start_offset_x_m",
                                        format!("{:?}", r.start_offset_x_m),
                                        format!(
                                            "{corner} is out of the arm's reach within its joint limits (joint {} \
                                             would be at {:.3} rad, outside [{:.3}, {:.3}]); narrow the ranges",
                                            i + 1,
                                            q[i],
                                            joint_limits_rad[i].0,
                                            joint_limits_rad[i].1
                                        ),
                                    ));
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(())
}
