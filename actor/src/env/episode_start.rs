//! An episode's start: the draw of its seed ([`EpisodeDraw`](crate::env::EpisodeDraw)), redrawn
//! while the arm cannot serve it ([`UnservableDraws`]), and the scene, the
//! controller and the bookkeeping set to it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Environment, Follows};
use crate::control::{Action, ActionDelay, JointSpeedRamp};
use crate::env::draw::{draw, start_pose};
use crate::env::noise::ObservationNoise;
use crate::env::reward::horizontal_potential;
use crate::robot::{solve_ik, IkSettings, NUM_JOINTS};
use crate::scene::Scene;

/// Drawn starts the arm could not serve (out of the IK's reach, or a joint
/// past its limit), counted over an environment's life. Each is drawn
/// again from the same episode seed's stream, so the episode stays a
/// function of its seed; after `randomisation.max_redraws` redraws the
/// episode is the fixed scene instead.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct UnservableDraws {
    /// Draws thrown away and drawn again.
    pub redraws: u64,
    /// Episodes that ran the fixed scene because every redraw was unservable too.
    pub fixed_scene_fallbacks: u64,
}

impl UnservableDraws {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &UnservableDraws) {
        self.redraws += other.redraws;
        self.fixed_scene_fallbacks += other.fixed_scene_fallbacks;
    }
}

impl Environment {
    /// Starts a new episode. The same `seed` gives the same episode, bit for
    /// bit: its draw ([`EpisodeDraw`](crate::env::EpisodeDraw): the scene's parameters, the cuboid's
    /// start and the planned path) comes from the seed alone.
    pub fn reset(&mut self, seed: u64) -> &[f32] {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.scene = Scene::from_template(&self.template);
        let start_q = self.draw_servable_start(seed);
        let d = &self.drawn.draw;
        self.reward = self.config.reward.clone();
        if d.randomised {
            let extra = 0.5 * (d.cuboid_size_m[2] - self.config.scene.cuboid_size_m[2]);
            self.reward.on_end_effector_max_distance_m += extra;
            self.reward.fall_max_distance_m += extra;
            self.scene.set_cuboid_size_and_mass(d.cuboid_size_m, d.cuboid_mass_kg);
            self.scene.set_pair_frictions(d.end_effector_friction, d.desk_friction);
        }
        self.scene.set_joint_angles(&start_q);
        self.servo_reference_rad = start_q;
        self.scene.drive_joints(&self.servo_reference_rad, &[0.0; NUM_JOINTS], &self.servo);
        self.controller.reset(&self.scene.joint_angles(), self.drawn.path.clone());

        let cuboid = if d.randomised {
            self.drawn.cuboid_pose(self.config.scene.desk_top_height_m)
        } else {
            // The fixed scene as it always was: the template's spot plus the noise.
            let nominal = self.scene.cuboid().pose;
            Isometry3::from_parts(
                Translation3::from(
                    nominal.translation.vector + Vector3::new(d.cuboid_offset_m[0], d.cuboid_offset_m[1], 0.0),
                ),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), d.cuboid_yaw_offset_rad),
            )
        };
        self.scene.place_cuboid(&cuboid);
        self.steps = 0;
        self.delay = ActionDelay::new(d.action_delay_s, self.config.dt_s());
        self.ramp = JointSpeedRamp::new(d.joint_acceleration_limit_rad_s2);
        self.peaks.reset();
        self.noise = ObservationNoise::new(d.observation_noise_std, seed);
        self.stable_for_s = 0.0;
        self.previous_action = Action::default();
        self.z0_m = cuboid.translation.z;
        let moment = self.read_moment();
        let status = self.assess(&moment);
        self.potential = horizontal_potential(&status, &self.reward);
        self.carried = status.on_end_effector;
        self.start_s_m = self.drawn.path.s_of(&moment.tool_point);
        self.update_observation(&moment, Follows::Reset);
        self.observation()
    }

    /// Draws this episode (into `self.drawn`) from `self.rng` and returns
    /// the planner's start joint angles: the fixed scene's, or for a drawn
    /// scene the collar centred on the planned cuboid and turned to its
    /// yaw. A drawn start the arm cannot serve is drawn again from the same
    /// stream (counted), at most `randomisation.max_redraws` times; then the
    /// episode is the fixed scene (counted, and logged).
    fn draw_servable_start(&mut self, seed: u64) -> [f64; NUM_JOINTS] {
        let max_redraws = self.config.randomisation.as_ref().map_or(0, |r| r.max_redraws);
        let mut redraws = 0;
        loop {
            self.drawn = draw(&self.config, self.nominal_scene_share, &mut self.rng);
            if !self.drawn.draw.randomised {
                return self.start_q_rad;
            }
            let start = start_pose(&self.drawn.path, &self.start_rotation);
            let target = self.template.base_pose.inverse() * start;
            let why = match solve_ik(&self.kinematics, &target, &self.start_q_rad, &IkSettings::default()) {
                Ok(q) => match (0..NUM_JOINTS).find(|&i| {
                    let (lo, hi) = self.joint_limits_rad[i];
                    !(lo..=hi).contains(&q[i])
                }) {
                    None => return q,
                    Some(i) => format!("joint {} would be at {:.3} rad, past its limits", i + 1, q[i]),
                },
                Err(e) => e.to_string(),
            };
            if redraws < max_redraws {
                redraws += 1;
                self.unservable.redraws += 1;
                tracing::debug!(seed, redraws, draw = ?self.drawn.draw, why, "a drawn start out of the arm's reach: drawn again");
                continue;
            }
            self.unservable.fixed_scene_fallbacks += 1;
            tracing::warn!(
                seed,
                redraws,
                why,
                "no drawn start of this episode seed is in the arm's reach after randomisation.max_redraws \
                 redraws: the episode is the fixed scene; narrow [randomisation] if this recurs"
            );
            self.drawn = draw(&self.fixed_scene, 0.0, &mut self.rng);
            return self.start_q_rad;
        }
    }

    /// The draws the arm could not serve so far (see [`UnservableDraws`]).
    pub fn unservable_draws(&self) -> UnservableDraws {
        self.unservable
    }
}
