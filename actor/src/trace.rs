//! Per-step traces: one JSON object per control step (`actor eval --trace FILE`).
//!
//! Fields of each line (world frame unless named otherwise; poses are
//! `{"position_m": [x, y, z], "quaternion_xyzw": [x, y, z, w]}`):
//!
//! | field | meaning |
//! |---|---|
//! | `episode` | the episode's index in its seed set, from 0 |
//! | `episode_seed` | the seed its start was drawn from (`grasp_protocol::seeds`): the same seed gives the same episode |
//! | `draw` | what the episode's reset drew from that seed (`grasp_actor::env::EpisodeDraw`): frictions, the cuboid's size and mass, the path (vertex, yaw, curvature, direction), the start noise; the fixed scene's values without `[randomisation]` |
//! | `step` | control steps done in the episode, from 1 |
//! | `time_s` | simulated time since the episode started (s) |
//! | `joint_angles_rad` | the six joint angles, base to wrist 3 (rad) |
//! | `flange_pose_base` | the wrist-3 link frame (tool flange, DH frame 6) in the robot's base frame, as simulated |
//! | `tool_point_m` | the tool point (collar centre) |
//! | `end_effector_pose` | the end effector link's frame |
//! | `cuboid_pose` | the cuboid's centre and orientation |
//! | `observation` | the observation after the step, one key per entry in the preset's order (`ObservationPreset::fields`: names and meanings in the observation table of docs/simulation.md) |
//! | `reward` | the step's reward (Table 1) |
//! | `info.action` | `{"v_y_m_s", "omega_rad_s"}`: the step's action, clipped to `[control]`'s limits |
//! | `info.action_in_effect` | the action in effect at the step's end (an earlier one while `control.action_delay_s` holds it back) |
//! | `info.contacts` | `{"cuboid_end_effector", "cuboid_desk", "cuboid_arm"}` |
//! | `info.status` | the task's definitions: `on_end_effector`, `fallen`, `horizontal`, ... |
//! | `terminal`, `truncated`, `end` | whether and why the episode ended here |

use std::io::Write;

use grasp_protocol::config::ObservationField;
use nalgebra::Isometry3;
use serde::Serialize;

use crate::env::{Environment, EpisodeDraw, StepOutcome};

/// A pose as written in traces.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TracePose {
    /// Position (m).
    pub position_m: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w).
    pub quaternion_xyzw: [f64; 4],
}

impl From<&Isometry3<f64>> for TracePose {
    fn from(p: &Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.coords;
        Self { position_m: [t.x, t.y, t.z], quaternion_xyzw: [q.x, q.y, q.z, q.w] }
    }
}

#[derive(Serialize)]
struct TraceLine<'a> {
    episode: u64,
    episode_seed: u64,
    draw: &'a EpisodeDraw,
    step: u32,
    time_s: f64,
    joint_angles_rad: [f64; 6],
    flange_pose_base: TracePose,
    tool_point_m: [f64; 3],
    end_effector_pose: TracePose,
    cuboid_pose: TracePose,
    observation: NamedObservation<'a>,
    #[serde(flatten)]
    outcome: &'a StepOutcome,
}

/// An observation as a JSON object whose keys are its fields' names, in order.
struct NamedObservation<'a> {
    fields: &'static [ObservationField],
    values: &'a [f32],
}

impl Serialize for NamedObservation<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(self.fields.len()))?;
        for (field, value) in self.fields.iter().zip(self.values) {
            map.serialize_entry(field.name(), value)?;
        }
        map.end()
    }
}

/// Writes trace lines to a file (buffered).
pub struct TraceWriter {
    out: std::io::BufWriter<std::fs::File>,
}

impl TraceWriter {
    /// Creates (or truncates) the trace file at `path`.
    pub fn create(path: &std::path::Path) -> std::io::Result<Self> {
        Ok(Self { out: std::io::BufWriter::new(std::fs::File::create(path)?) })
    }

    /// Writes the line of the step that just ran.
    pub fn write_step(
        &mut self,
        episode: u64,
        episode_seed: u64,
        env: &Environment,
        outcome: &StepOutcome,
    ) -> std::io::Result<()> {
        let scene = env.scene();
        let flange_base = scene.base_pose.inverse() * scene.flange().pose;
        let tool = env.tool_point();
        let line = TraceLine {
            episode,
            episode_seed,
            draw: env.draw(),
            step: env.steps(),
            time_s: env.time_s(),
            joint_angles_rad: scene.joint_angles(),
            flange_pose_base: (&flange_base).into(),
            tool_point_m: [tool.x, tool.y, tool.z],
            end_effector_pose: (&scene.end_effector().pose).into(),
            cuboid_pose: (&scene.cuboid().pose).into(),
            observation: NamedObservation {
                fields: env.config().observation.preset.fields(),
                values: env.observation(),
            },
            outcome,
        };
        serde_json::to_writer(&mut self.out, &line)?;
        self.out.write_all(b"\n")
    }

    /// Flushes what is buffered.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
