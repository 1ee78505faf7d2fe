//! One environment: a scene, a controller and the task's bookkeeping.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use grasp_protocol::config::{Config, MAX_OBSERVATION_DIM};

use super::observation::{observe, ObservationInputs};
use super::reward::{horizontal_potential, table1_reward, Verdict};
use super::task::{assess, CuboidStatus};
use crate::control::{ee_angle_about_x_rad, Action, ResolvedRateController};
use crate::robot::{solve_ik, DescriptionError, IkError, IkSettings, Kinematics, RobotDescription, NUM_JOINTS};
use crate::scene::{BodyState, ContactFlags, Scene, SceneError, SceneTemplate, ServoGains};

/// Building an environment failed.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The robot description could not be read.
    #[error(transparent)]
    Description(#[from] DescriptionError),
    /// The scene could not be built from it.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The start of the path is out of the arm's reach from the seed.
    #[error("the start of the path cannot be reached (scene.ik_seed_rad, path, scene.robot_base_position_m): {0}")]
    Unreachable(#[from] IkError),
}

/// Why an episode ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeEnd {
    /// The cuboid lay horizontal and stable on the end effector (terminal).
    Success,
    /// The cuboid fell (terminal).
    Fell,
    /// The time limit was reached (truncated, not terminal).
    TimeLimit,
    /// The physics produced a non-finite state (terminal, a failure).
    PhysicsBlowUp {
        /// What was found.
        reason: String,
    },
    /// The policy's action was not a finite number (aborted; truncated).
    InvalidAction,
}

/// What a step reports besides reward and flags: enough for a trace line.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepInfo {
    /// The action as applied, after clipping.
    pub action: Action,
    /// The cuboid's status after the step.
    pub status: CuboidStatus,
    /// The cuboid's contacts after the step.
    pub contacts: ContactFlags,
}

/// The result of one control step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepOutcome {
    /// The reward of the step: Table 1, plus the shaping term when `reward.horizontal_potential` > 0.
    pub reward: f64,
    /// The episode ended in a terminal state (success, fall, blow-up).
    pub terminal: bool,
    /// The episode was cut off (time limit, invalid action): bootstrap from here.
    pub truncated: bool,
    /// Why it ended, when it did.
    pub end: Option<EpisodeEnd>,
    /// Details for traces.
    pub info: StepInfo,
}

/// The picking task in rapier.
pub struct Environment {
    config: Config,
    template: SceneTemplate,
    kinematics: Kinematics,
    start_q_rad: [f64; NUM_JOINTS],
    end_effector_to_tool_point: Isometry3<f64>,
    scene: Scene,
    controller: ResolvedRateController,
    rng: ChaCha8Rng,
    steps: u32,
    z0_m: f64,
    start_y_m: f64,
    stable_for_s: f64,
    /// The shaping potential Φ of the current state (see [`horizontal_potential`]).
    potential: f64,
    observation: [f32; MAX_OBSERVATION_DIM],
    servo: ServoGains,
    servo_reference_rad: [f64; NUM_JOINTS],
}

impl Environment {
    /// Reads the robot description named by `config`, builds the scene and
    /// finds the joint angles that put the tool point at the path's start.
    pub fn new(config: &Config) -> Result<Self, EnvError> {
        let robot = RobotDescription::load(&config.scene.robot_urdf)?;
        let template = SceneTemplate::build(config, &robot)?;
        let kinematics = Kinematics::new(&robot);
        // The start: tool point at the path's vertex (the cuboid's centre),
        // collar horizontal (its hole axis, the tool frame's x, along world z)
        // and its stem along world +x, the path plane's normal.
        let start_y = config.path.vertex_y_m();
        let start_world = Isometry3::from_parts(
            Translation3::new(config.path.plane_x_m, start_y, config.path.z_at(start_y)),
            UnitQuaternion::from_basis_unchecked(&[Vector3::z(), -Vector3::y(), Vector3::x()]),
        );
        let target = template.base_pose.inverse() * start_world;
        let start_q_rad = solve_ik(&kinematics, &target, &config.scene.ik_seed_rad, &IkSettings::default())?;
        let end_effector_to_tool_point = robot.flange_to_end_effector.inverse() * robot.flange_to_tool_point;
        let controller = ResolvedRateController::new(&robot, &config.control, &config.path, template.base_pose);
        let scene = Scene::from_template(&template);
        let mut env = Self {
            config: config.clone(),
            template,
            kinematics,
            start_q_rad,
            end_effector_to_tool_point,
            scene,
            controller,
            rng: ChaCha8Rng::seed_from_u64(0),
            steps: 0,
            z0_m: 0.0,
            start_y_m: start_y,
            stable_for_s: 0.0,
            potential: 0.0,
            observation: [0.0; MAX_OBSERVATION_DIM],
            servo: ServoGains {
                stiffness_per_s2: config.control.servo_stiffness_per_s2,
                damping_per_s: config.control.servo_damping_per_s,
            },
            servo_reference_rad: start_q_rad,
        };
        env.reset(0);
        Ok(env)
    }

    /// Starts a new episode. The same `seed` gives the same episode, bit for bit.
    pub fn reset(&mut self, seed: u64) -> &[f32] {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.scene = Scene::from_template(&self.template);
        self.scene.set_joint_angles(&self.start_q_rad);
        self.servo_reference_rad = self.start_q_rad;
        self.scene.drive_joints(&self.servo_reference_rad, &[0.0; NUM_JOINTS], &self.servo);
        self.controller.reset(&self.scene.joint_angles());

        let noise = self.config.episode.cuboid_position_noise_m;
        let yaw_noise = self.config.episode.cuboid_yaw_noise_deg.to_radians();
        let (dx, dy, yaw) = (
            self.rng.random_range(-1.0..=1.0) * noise,
            self.rng.random_range(-1.0..=1.0) * noise,
            self.rng.random_range(-1.0..=1.0) * yaw_noise,
        );
        let nominal = self.scene.cuboid().pose;
        let cuboid = Isometry3::from_parts(
            Translation3::from(nominal.translation.vector + Vector3::new(dx, dy, 0.0)),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        self.scene.place_cuboid(&cuboid);
        self.steps = 0;
        self.stable_for_s = 0.0;
        self.z0_m = cuboid.translation.z;
        let moment = self.read_moment();
        self.potential = horizontal_potential(&self.assess(&moment), &self.config.reward);
        self.start_y_m = moment.tool_point.y;
        self.update_observation(&moment);
        self.observation()
    }

    /// The current observation (its length is the preset's).
    pub fn observation(&self) -> &[f32] {
        &self.observation[..self.config.observation.preset.dim()]
    }

    /// The configuration this environment was built from.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The live scene (read-only).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The live scene, for tests that construct states.
    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// The arm's kinematics.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    /// Joint angles at the start of every episode (rad).
    pub fn start_joint_angles(&self) -> [f64; NUM_JOINTS] {
        self.start_q_rad
    }

    /// Time since the episode started (s).
    pub fn time_s(&self) -> f64 {
        f64::from(self.steps) * self.config.physics.control_period_s
    }

    /// Control steps since the episode started.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The tool point's position in the world, from the simulated end effector (m).
    pub fn tool_point(&self) -> Point3<f64> {
        let tool = self.scene.end_effector().pose * self.end_effector_to_tool_point;
        Point3::from(tool.translation.vector)
    }

    /// The end effector's angle about world x since the start (rad).
    pub fn ee_angle_rad(&self) -> f64 {
        ee_angle_about_x_rad(&self.scene.end_effector().pose.rotation, &self.controller.start_orientation())
    }

    /// The cuboid's height at the start of the episode (m).
    pub fn z0_m(&self) -> f64 {
        self.z0_m
    }

    /// One control step: clip the action, command the joints, run the
    /// physics substeps, then judge the outcome.
    pub fn step(&mut self, raw_action: [f64; 2]) -> StepOutcome {
        let period = self.config.physics.control_period_s;
        if !raw_action.iter().all(|a| a.is_finite()) {
            tracing::warn!(?raw_action, step = self.steps, "the policy's action is not finite; episode aborted");
            return self.finish_early(
                EpisodeEnd::InvalidAction,
                false,
                Action { v_y_m_s: raw_action[0], omega_rad_s: raw_action[1] },
            );
        }
        let action = self.controller.clip(raw_action);
        let q = self.scene.joint_angles();
        let qd = self.controller.command(&q, action, period);
        // The joint servos' reference moves at the commanded speed, substep by
        // substep, never more than servo_max_lag_rad from the joint itself.
        let dt = self.config.dt_s();
        let lag = self.config.control.servo_max_lag_rad;
        for _ in 0..self.config.physics.substeps_per_control_step {
            let q = self.scene.joint_angles();
            for i in 0..NUM_JOINTS {
                self.servo_reference_rad[i] = (self.servo_reference_rad[i] + qd[i] * dt).clamp(q[i] - lag, q[i] + lag);
            }
            self.scene.drive_joints(&self.servo_reference_rad, &qd, &self.servo);
            self.scene.step();
            if self.scene.quarantined() {
                let reason = "rapier quarantined a body whose state went non-finite".to_owned();
                tracing::warn!(step = self.steps, %reason, "physics blow-up; episode ends as a failure");
                return self.finish_early(EpisodeEnd::PhysicsBlowUp { reason }, true, action);
            }
        }
        if !self.scene.all_finite() {
            let reason = "a body's pose or velocity is not finite".to_owned();
            tracing::warn!(step = self.steps, %reason, "physics blow-up; episode ends as a failure");
            return self.finish_early(EpisodeEnd::PhysicsBlowUp { reason }, true, action);
        }
        self.steps += 1;

        let moment = self.read_moment();
        let status = self.assess(&moment);
        if status.held_horizontal_and_still() {
            self.stable_for_s += period;
        } else {
            self.stable_for_s = 0.0;
        }
        let (table1, verdict) = table1_reward(&status, self.z0_m, self.stable_for_s, &self.config.reward);
        let potential = horizontal_potential(&status, &self.config.reward);
        let reward = table1 + potential - self.potential;
        self.potential = potential;
        self.update_observation(&moment);
        let (terminal, end) = match verdict {
            Verdict::Fell => (true, Some(EpisodeEnd::Fell)),
            Verdict::Success => (true, Some(EpisodeEnd::Success)),
            Verdict::Continue => (false, None),
        };
        let time_up = !terminal && self.time_s() >= self.config.episode.time_limit_s - 1e-9;
        let end = if time_up { Some(EpisodeEnd::TimeLimit) } else { end };
        StepOutcome {
            reward,
            terminal,
            truncated: time_up,
            end,
            info: StepInfo { action, status, contacts: moment.contacts },
        }
    }

    /// The definitions applied to the current state.
    pub fn status(&self) -> CuboidStatus {
        self.assess(&self.read_moment())
    }

    /// Everything judging and observing need, read from the scene once.
    fn read_moment(&self) -> Moment {
        let end_effector = self.scene.end_effector();
        let tool = end_effector.pose * self.end_effector_to_tool_point;
        Moment {
            cuboid: self.scene.cuboid(),
            end_effector,
            tool_point: Point3::from(tool.translation.vector),
            contacts: self.scene.contacts(self.config.reward.touching_distance_m),
        }
    }

    fn assess(&self, m: &Moment) -> CuboidStatus {
        assess(
            &m.cuboid,
            &m.end_effector,
            &m.tool_point,
            m.contacts,
            self.config.scene.desk_top_height_m,
            &self.config.reward,
        )
    }

    fn finish_early(&mut self, end: EpisodeEnd, terminal: bool, action: Action) -> StepOutcome {
        self.steps += 1;
        let reward = self.config.reward.every_step + if terminal { self.config.reward.fall } else { 0.0 };
        let status = if self.scene.all_finite() { self.status() } else { blank_status() };
        StepOutcome {
            reward,
            terminal,
            truncated: !terminal,
            end: Some(end),
            info: StepInfo { action, status, contacts: ContactFlags::default() },
        }
    }

    fn update_observation(&mut self, m: &Moment) {
        let inputs = ObservationInputs {
            tool_point: &m.tool_point,
            start_y_m: self.start_y_m,
            ee_angle_rad: ee_angle_about_x_rad(&m.end_effector.pose.rotation, &self.controller.start_orientation()),
            end_effector: &m.end_effector,
            cuboid: &m.cuboid,
            contacts: m.contacts,
        };
        observe(&self.config.observation, &inputs, &mut self.observation);
    }
}

/// The scene's state at one moment, as judging and observing read it.
struct Moment {
    cuboid: BodyState,
    end_effector: BodyState,
    tool_point: Point3<f64>,
    contacts: ContactFlags,
}

fn blank_status() -> CuboidStatus {
    CuboidStatus {
        on_end_effector: false,
        fallen: true,
        horizontal: false,
        still_relative_to_end_effector: false,
        touching_desk: false,
        centre_height_m: f64::NAN,
        tilt_from_horizontal_deg: f64::NAN,
        distance_to_tool_point_m: f64::NAN,
    }
}
