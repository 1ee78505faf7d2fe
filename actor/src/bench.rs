//! The simulation's benchmark lines for `deploy/bench.sh`, and the held
//! state they are measured in (`actor bench --hold-state FILE.json`, read by
//! `deploy/peer/mujoco_step.py` to step MuJoCo from the same state).

use std::time::Instant;

use nalgebra::Isometry3;
use serde::Serialize;

use crate::env::Environment;
use crate::policy::{Policy, ScriptedPolicy};
use crate::scene::{BodyState, ContactFlags};
use grasp_protocol::config::ArmModel;
use grasp_protocol::seeds::SeedSet;

/// One benchmark line: `{"name": ..., "value": ..., "unit": ...}`.
#[derive(Debug, Clone, Serialize)]
pub struct BenchLine {
    /// The line's name.
    pub name: &'static str,
    /// The measured number.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
}

/// A pose in the world frame, as `--hold-state` writes it.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct WorldPose {
    /// Position (m).
    pub position_m: [f64; 3],
    /// Orientation as a unit quaternion (w, x, y, z: MuJoCo's order).
    pub quaternion_wxyz: [f64; 4],
}

impl From<&Isometry3<f64>> for WorldPose {
    fn from(p: &Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.coords;
        Self { position_m: [t.x, t.y, t.z], quaternion_wxyz: [q.w, q.x, q.y, q.z] }
    }
}

/// A body's pose and velocity in the world frame, as `--hold-state` writes it.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct WorldBodyState {
    /// The body frame's pose.
    pub pose: WorldPose,
    /// Linear velocity of the centre of mass (m/s).
    pub linear_velocity_m_s: [f64; 3],
    /// Angular velocity (rad/s).
    pub angular_velocity_rad_s: [f64; 3],
}

impl From<&BodyState> for WorldBodyState {
    fn from(b: &BodyState) -> Self {
        let (v, w) = (b.linear_velocity_m_s, b.angular_velocity_rad_s);
        Self { pose: (&b.pose).into(), linear_velocity_m_s: [v.x, v.y, v.z], angular_velocity_rad_s: [w.x, w.y, w.z] }
    }
}

/// The state `physics_step_us` is measured in, at the moment measuring
/// starts (and whether it lasted): what `actor bench --hold-state
/// FILE.json` writes once the physics lines are measured.
#[derive(Debug, Clone, Serialize)]
pub struct HoldState {
    /// Whether the scripted policy lifted the cuboid (held in the collar, off
    /// the desk); when false the lines are measured with the cuboid where it is.
    pub held: bool,
    /// Simulated time since the episode started (s).
    pub time_s: f64,
    /// The physics step (s).
    pub dt_s: f64,
    /// The six joint angles, base to wrist 3 (rad).
    pub joint_angles_rad: [f64; 6],
    /// The six joint speeds (rad/s).
    pub joint_velocities_rad_s: [f64; 6],
    /// The cuboid (its body frame is its centre).
    pub cuboid: WorldBodyState,
    /// The end effector link's frame and its body's velocities.
    pub end_effector: WorldBodyState,
    /// The tool point (the collar's centre, m).
    pub tool_point_m: [f64; 3],
    /// The cuboid's contacts (`reward.touching_distance_m`).
    pub contacts: ContactFlags,
    /// Of the control steps measured for `control_step_us` (physics steps
    /// interleaved), the fraction that ended with the cuboid on the end
    /// effector and off the desk: whether the lines were measured in this
    /// state throughout. Filled in when measuring ends.
    pub held_fraction_while_measuring: f64,
    /// The cuboid's centre when measuring ends (m).
    pub cuboid_position_after_measuring_m: [f64; 3],
}

impl HoldState {
    /// The environment's state now.
    pub fn read(env: &Environment, held: bool) -> Self {
        let scene = env.scene();
        let tool = env.tool_point();
        Self {
            held,
            time_s: env.time_s(),
            dt_s: env.config().dt_s(),
            joint_angles_rad: scene.joint_angles(),
            joint_velocities_rad_s: scene.joint_velocities(),
            cuboid: (&scene.cuboid()).into(),
            end_effector: (&scene.end_effector()).into(),
            tool_point_m: [tool.x, tool.y, tool.z],
            contacts: scene.contacts(env.config().reward.touching_distance_m),
            held_fraction_while_measuring: f64::NAN,
            cuboid_position_after_measuring_m: [f64::NAN; 3],
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `physics_step_us`: one rapier step of the full scene with the cuboid held
/// on the end effector (median); `control_step_us`: one environment step in
/// the same state (controller, all substeps, judging, observation; median);
/// `env_steps_per_s`: environment steps per second on one core with the
/// scripted policy, resets included (named by [`line_names`] for the
/// config's arm model). The held state is written to
/// `hold_state` (one JSON object, [`HoldState`]) after the first two lines
/// are measured; only writing it can fail.
pub fn run(
    env: &mut Environment,
    seconds_per_line: f64,
    hold_state: Option<&mut dyn std::io::Write>,
) -> std::io::Result<Vec<BenchLine>> {
    let config = env.config().clone();
    let mut scripted = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);

    // Bring the cuboid onto the end effector: run the scripted policy until
    // its turn is over (it then holds still: a zero action) with the cuboid
    // held off the desk. (The first moment the cuboid leaves the desk, mid
    // turn, is no such state: held still from there, the cuboid falls back
    // against the desk within a control step.)
    let mut held_seed = None;
    'search: for i in 0..20 {
        let seed = SeedSet::study(1).episode_seed(i);
        env.reset(seed);
        scripted.reset(seed);
        for _ in 0..200 {
            let action = scripted.act(env.observation());
            let out = env.step(action);
            let s = out.info.status;
            if s.on_end_effector && !s.touching_desk && action == [0.0, 0.0] {
                held_seed = Some(seed);
                break 'search;
            }
            if out.end.is_some() {
                break;
            }
        }
    }
    if held_seed.is_none() {
        tracing::warn!(
            "the scripted policy never lifted the cuboid; physics_step_us is measured with the cuboid where it is"
        );
    }
    let mut state = HoldState::read(env, held_seed.is_some());

    // physics_step_us and control_step_us, in the same state: the cuboid held
    // in the collar, the arm holding still (a zero action). Control steps and
    // single physics steps alternate so that both see the same contacts.
    let substeps = config.physics.substeps_per_control_step;
    let (mut physics, mut control) = (Vec::new(), Vec::new());
    let mut held_steps = 0usize;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds_per_line {
        let t = Instant::now();
        let out = env.step([0.0, 0.0]);
        control.push(t.elapsed().as_secs_f64() * 1e6);
        held_steps += usize::from(out.info.status.on_end_effector && !out.info.status.touching_desk);
        for _ in 0..substeps {
            let t = Instant::now();
            env.scene_mut().step();
            physics.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    if let Some(out) = hold_state {
        state.held_fraction_while_measuring = held_steps as f64 / control.len() as f64;
        let p = env.scene().cuboid().pose.translation.vector;
        state.cuboid_position_after_measuring_m = [p.x, p.y, p.z];
        serde_json::to_writer_pretty(&mut *out, &state)?;
        writeln!(out)?;
        out.flush()?;
    }
    let (physics, control) = (median(physics), median(control));

    // env_steps_per_s: whole scripted episodes, resets included.
    let mut steps = 0u64;
    let start = Instant::now();
    let mut episode = 0;
    while start.elapsed().as_secs_f64() < seconds_per_line {
        let seed = SeedSet::study(2).episode_seed(episode);
        episode += 1;
        env.reset(seed);
        scripted.reset(seed);
        loop {
            let out = env.step(scripted.act(env.observation()));
            steps += 1;
            if out.end.is_some() {
                break;
            }
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    let [physics_name, control_name, steps_name] = line_names(config.physics.arm);
    Ok(vec![
        BenchLine { name: physics_name, value: physics, unit: "us" },
        BenchLine { name: control_name, value: control, unit: "us" },
        BenchLine { name: steps_name, value: steps as f64 / elapsed, unit: "steps/s" },
    ])
}

/// The three lines' names for an arm model: `physics_step_us`,
/// `control_step_us`, `env_steps_per_s` for the torque servos, the same
/// with `velocity_arm_` before them for the velocity-driven arm.
pub fn line_names(arm: ArmModel) -> [&'static str; 3] {
    match arm {
        ArmModel::TorqueServo => ["physics_step_us", "control_step_us", "env_steps_per_s"],
        ArmModel::Velocity => {
            ["velocity_arm_physics_step_us", "velocity_arm_control_step_us", "velocity_arm_env_steps_per_s"]
        }
    }
}
