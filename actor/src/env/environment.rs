//! One environment: a scene, a controller and the task's bookkeeping.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use grasp_protocol::config::{Config, RewardConfig, MAX_OBSERVATION_DIM, PRIVILEGED_DIM};

use super::draw::{self, check_ranges, draw, Drawn, EpisodeDraw, RangeError};
use super::history::{repeat_previous, repeated_entries};
use super::noise::ObservationNoise;
use super::observation::{observe, ObservationInputs};
use super::peaks::{JointPeaks, PeakWatch};
use super::reward::{action_change_penalty, horizontal_potential, table1_reward, Verdict};
use super::task::{assess, CuboidStatus};
use crate::control::{Action, ActionDelay, JointSpeedRamp, PlannedPath, ResolvedRateController};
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
    /// `[randomisation]`'s ranges allow draws the collar cannot hold or the arm cannot reach.
    #[error(transparent)]
    Range(#[from] RangeError),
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
    /// The step's action, clipped to `[control]`'s limits.
    pub action: Action,
    /// The action in effect at the step's end: the step's own, or an earlier
    /// one while `control.action_delay_s` holds it back.
    pub action_in_effect: Action,
    /// The cuboid's status after the step.
    pub status: CuboidStatus,
    /// The cuboid's contacts after the step.
    pub contacts: ContactFlags,
}

/// The result of one control step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepOutcome {
    /// The reward of the step: Table 1, plus the shaping term when
    /// `reward.horizontal_potential` > 0 and the action-change term when
    /// `reward.action_change_penalty` > 0.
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
    /// The fixed scene's start: joint angles and the end effector's rotation.
    start_q_rad: [f64; NUM_JOINTS],
    start_rotation: UnitQuaternion<f64>,
    end_effector_to_tool_point: Isometry3<f64>,
    /// What this episode's reset drew.
    drawn: Drawn,
    /// `[reward]` for this episode's cuboid: the distances that define "on
    /// the end effector" and "fallen" are the config's for the nominal
    /// cuboid, lengthened by half the drawn cuboid's extra length.
    reward: RewardConfig,
    scene: Scene,
    controller: ResolvedRateController,
    rng: ChaCha8Rng,
    steps: u32,
    z0_m: f64,
    /// The tool point's s along the path at the start (m).
    start_s_m: f64,
    stable_for_s: f64,
    /// The shaping potential Φ of the current state (see [`horizontal_potential`]).
    potential: f64,
    /// The last step's clipped action, zero at an episode's start (see [`action_change_penalty`]).
    previous_action: Action,
    /// Whether the cuboid was on the end effector after the last step (the
    /// state the next action is chosen from), false at an episode's start.
    carried: bool,
    observation: [f32; MAX_OBSERVATION_DIM],
    /// The observation's entries of the previous step, as (entry, base)
    /// indices (`robust_history`; empty for the other presets).
    repeated: Vec<(usize, usize)>,
    servo: ServoGains,
    servo_reference_rad: [f64; NUM_JOINTS],
    /// The arm's joint limits (rad), from the robot description.
    joint_limits_rad: [(f64, f64); NUM_JOINTS],
    /// `config` without `[randomisation]`: the fixed scene an episode falls
    /// back to when no draw of its seed is reachable.
    fixed_scene: Config,
    /// The share of episodes drawn at the nominal geometry: 0, or
    /// `randomisation.training_nominal_scene_share` in a training
    /// environment ([`Environment::for_training`]).
    nominal_scene_share: f64,
    /// Draws the arm could not serve, over this environment's life.
    unservable: UnservableDraws,
    /// Actions given and not yet in effect (`control.action_delay_s`).
    delay: ActionDelay,
    /// The joint speeds the servos follow (`control.joint_acceleration_limit_rad_s2`).
    ramp: JointSpeedRamp,
    /// This episode's observation noise (`observation.noise_std`).
    noise: ObservationNoise,
    /// This episode's peak joint speeds and accelerations.
    peaks: PeakWatch,
}

impl Environment {
    /// Reads the robot description named by `config`, builds the scene and
    /// finds the joint angles that put the tool point at the path's start.
    pub fn new(config: &Config) -> Result<Self, EnvError> {
        let robot = RobotDescription::load(&config.scene.robot_urdf, &config.scene.end_effector_urdf)?;
        let template = SceneTemplate::build(config, &robot)?;
        let kinematics = Kinematics::new(&robot);
        // The fixed scene's start: tool point at the path's vertex (the
        // cuboid's centre), collar horizontal (its hole axis, the tool frame's
        // x, along world z) and its stem along world +x, the path plane's normal.
        let start_y = config.path.vertex_y_m();
        let start_rotation = UnitQuaternion::from_basis_unchecked(&[Vector3::z(), -Vector3::y(), Vector3::x()]);
        let start_world = Isometry3::from_parts(
            Translation3::new(config.path.plane_x_m, start_y, config.path.z_at(start_y)),
            start_rotation,
        );
        let target = template.base_pose.inverse() * start_world;
        let start_q_rad = solve_ik(&kinematics, &target, &config.scene.ik_seed_rad, &IkSettings::default())?;
        let limits = std::array::from_fn(|i| (robot.joints[i].lower_rad, robot.joints[i].upper_rad));
        check_ranges(
            config,
            robot.collar().as_ref(),
            &kinematics,
            &template.base_pose,
            &start_rotation,
            &start_q_rad,
            &limits,
        )?;
        let end_effector_to_tool_point = robot.flange_to_end_effector.inverse() * robot.flange_to_tool_point;
        let fixed_scene = Config { randomisation: None, ..config.clone() };
        let fixed = PlannedPath::fixed(&config.path);
        let controller = ResolvedRateController::new(&robot, &config.control, fixed, template.base_pose);
        let scene = Scene::from_template(&template);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let drawn = draw(config, 0.0, &mut rng);
        let mut env = Self {
            config: config.clone(),
            template,
            kinematics,
            start_q_rad,
            start_rotation,
            end_effector_to_tool_point,
            drawn,
            reward: config.reward.clone(),
            scene,
            controller,
            rng,
            steps: 0,
            z0_m: 0.0,
            start_s_m: start_y,
            stable_for_s: 0.0,
            potential: 0.0,
            previous_action: Action::default(),
            carried: false,
            observation: [0.0; MAX_OBSERVATION_DIM],
            repeated: repeated_entries(config.observation.preset),
            servo: ServoGains {
                stiffness_per_s2: config.control.servo_stiffness_per_s2,
                damping_per_s: config.control.servo_damping_per_s,
            },
            servo_reference_rad: start_q_rad,
            joint_limits_rad: limits,
            fixed_scene,
            nominal_scene_share: 0.0,
            unservable: UnservableDraws::default(),
            delay: ActionDelay::new(config.control.action_delay_s, config.dt_s()),
            ramp: JointSpeedRamp::new(config.control.joint_acceleration_limit_rad_s2),
            noise: ObservationNoise::new(config.observation.noise_std, 0),
            peaks: PeakWatch::default(),
        };
        env.reset(0);
        Ok(env)
    }

    /// The environment training episodes run in: `config` as training draws
    /// it ([`Config::for_training`]: the training range of the collar's
    /// friction), with `randomisation.training_nominal_scene_share` of the
    /// episodes at the nominal geometry. Evaluations use [`Environment::new`].
    pub fn for_training(config: &Config) -> Result<Self, EnvError> {
        let mut env = Self::new(&config.for_training())?;
        env.nominal_scene_share = config.randomisation.as_ref().map_or(0.0, |r| r.training_nominal_scene_share);
        Ok(env)
    }

    /// What this episode's reset drew.
    pub fn draw(&self) -> &EpisodeDraw {
        &self.drawn.draw
    }

    /// This episode's planned path.
    pub fn path(&self) -> &PlannedPath {
        &self.drawn.path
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

    /// The end effector's turn about the path's turn axis since the start (rad).
    pub fn ee_angle_rad(&self) -> f64 {
        self.drawn.path.turn_angle_rad(&self.scene.end_effector().pose.rotation, &self.controller.start_orientation())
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
        if let Err(reason) = self.actuate(action) {
            tracing::warn!(step = self.steps, %reason, "physics blow-up; episode ends as a failure");
            return self.finish_early(EpisodeEnd::PhysicsBlowUp { reason }, true, action);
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
        let (table1, verdict) = table1_reward(&status, self.z0_m, self.stable_for_s, &self.reward);
        let potential = horizontal_potential(&status, &self.reward);
        let change =
            action_change_penalty(&action, &self.previous_action, self.carried, &self.config.control, &self.reward);
        let reward = table1 + potential - self.potential + change;
        self.potential = potential;
        self.previous_action = action;
        self.carried = status.on_end_effector;
        self.update_observation(&moment, Follows::Step);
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
            info: StepInfo { action, action_in_effect: self.delay.in_effect(), status, contacts: moment.contacts },
        }
    }

    /// The episode's peak joint speeds and accelerations so far, sampled
    /// every physics step.
    pub fn joint_peaks(&self) -> &JointPeaks {
        self.peaks.peaks()
    }

    /// The robot description's joint speed limits, base to wrist 3 (rad/s).
    pub fn joint_speed_limits_rad_s(&self) -> [f64; NUM_JOINTS] {
        self.controller.max_joint_speed_rad_s()
    }

    /// What only the learner's value network may see of the current state
    /// ([`grasp_protocol::config::PRIVILEGED_FIELDS`], in that order): the
    /// episode's collar and desk friction, the cuboid's mass, and the hold
    /// timer's progress toward `reward.stable_hold_s`. Never part of
    /// [`Self::observation`].
    pub fn privileged(&self) -> [f32; PRIVILEGED_DIM] {
        let draw = self.draw();
        [draw.end_effector_friction, draw.desk_friction, draw.cuboid_mass_kg, self.hold_progress()].map(|v| v as f32)
    }

    /// Time the cuboid has been held horizontal and still / `reward.stable_hold_s`, at most 1.
    fn hold_progress(&self) -> f64 {
        let hold = self.reward.stable_hold_s;
        if hold > 0.0 {
            (self.stable_for_s / hold).min(1.0)
        } else {
            0.0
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
        assess(&m.cuboid, &m.end_effector, &m.tool_point, m.contacts, self.config.scene.desk_top_height_m, &self.reward)
    }

    fn finish_early(&mut self, end: EpisodeEnd, terminal: bool, action: Action) -> StepOutcome {
        self.steps += 1;
        let reward = self.reward.every_step + if terminal { self.reward.fall } else { 0.0 };
        let status = if self.scene.all_finite() { self.status() } else { blank_status() };
        StepOutcome {
            reward,
            terminal,
            truncated: !terminal,
            end: Some(end),
            info: StepInfo {
                action,
                action_in_effect: self.delay.in_effect(),
                status,
                contacts: ContactFlags::default(),
            },
        }
    }

    /// Observes `m` into `self.observation`; `follows` says whether it
    /// follows a control step of the same episode, whose observation
    /// `robust_history` repeats entries of.
    fn update_observation(&mut self, m: &Moment, follows: Follows) {
        let history = !self.repeated.is_empty();
        let previous = (follows == Follows::Step && history).then_some(self.observation);
        let inputs = ObservationInputs {
            tool_point: &m.tool_point,
            path: &self.drawn.path,
            draw: &self.drawn.draw,
            nominal_vertex: draw::nominal_vertex(&self.config),
            start_s_m: self.start_s_m,
            ee_angle_rad: self
                .drawn
                .path
                .turn_angle_rad(&m.end_effector.pose.rotation, &self.controller.start_orientation()),
            end_effector: &m.end_effector,
            cuboid: &m.cuboid,
            contacts: m.contacts,
            hold_progress: self.hold_progress(),
        };
        observe(&self.config.observation, &inputs, &mut self.observation);
        self.noise.apply(&self.config.observation, &mut self.observation);
        if history {
            repeat_previous(&self.repeated, previous.as_ref(), &mut self.observation);
        }
    }
}

/// What an observation follows: a reset or a control step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Follows {
    /// A reset: the episode's first observation, with no earlier one to repeat.
    Reset,
    /// After a control step.
    Step,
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

#[path = "actuation.rs"]
mod actuation;
#[path = "episode_start.rs"]
mod episode_start;

pub use episode_start::UnservableDraws;

#[cfg(test)]
#[path = "redraw_tests.rs"]
mod redraw_tests;
