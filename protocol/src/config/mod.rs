//! The configuration schema both sides read, and its one loader.
//!
//! A config file is TOML; `assets/config/report.toml` holds the report's
//! settings and documents every key. Every key is required (no value is
//! hidden in code), unknown keys are errors, and every value is range-checked
//! by [`Config::load`], so a typo fails loudly and names the key.

mod ceiling;
mod control;
mod episode;
mod error;
mod observation;
mod overrides;
mod path;
mod physics;
mod ppo;
mod randomisation;
mod render;
mod reward;
mod scene;
mod scripted;
mod training;
mod transport;
mod tunnel;
mod validate;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use ceiling::CeilingConfig;
pub use control::ControlConfig;
pub use episode::EpisodeConfig;
pub use error::{ConfigLoadError, InvalidValue};
pub use observation::{
    ObservationConfig, ObservationField, ObservationPreset, ACTION_DIM, MAX_OBSERVATION_DIM, PRIVILEGED_DIM,
    PRIVILEGED_FIELDS,
};
pub use overrides::{OverrideError, Overrides};
pub use path::PathConfig;
pub use physics::{ArmModel, PhysicsConfig, MAX_PHYSICS_DT_S};
pub use ppo::{
    InitialisationConfig, NormalisationConfig, OffPolicyCorrection, PolicyNetworkConfig, PpoConfig, RunConfig,
    StdParameterisationName, ValueNetworkConfig,
};
pub use randomisation::{PathDirections, RandomisationConfig};
pub use render::RenderConfig;
pub use reward::{ActionChangeScope, RewardConfig};
pub use scene::SceneConfig;
pub use scripted::ScriptedConfig;
pub use training::TrainingConfig;
pub use transport::TransportConfig;
pub use tunnel::{check_endpoint, TunnelConfig, TUNNEL_PROTOCOLS};
pub use validate::Validate;

/// One whole configuration: the scene, the task, the controller, the learner
/// and the transport between them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The world: desk, cuboid, robot placement, friction.
    pub scene: SceneConfig,
    /// The planned picking path.
    pub path: PathConfig,
    /// Time stepping.
    pub physics: PhysicsConfig,
    /// Action limits and the resolved-rate controller.
    pub control: ControlConfig,
    /// What the policy sees.
    pub observation: ObservationConfig,
    /// Rewards and the definitions behind them.
    pub reward: RewardConfig,
    /// Time limit and start perturbations.
    pub episode: EpisodeConfig,
    /// The hand-designed controller (`actor eval --policy scripted`).
    pub scripted: ScriptedConfig,
    /// The PPO learner.
    pub ppo: PpoConfig,
    /// Messages between actors and learner.
    pub transport: TransportConfig,
    /// The distributed run: lag policy, evaluations, stopping.
    pub training: TrainingConfig,
    /// Animations of episodes (`actor eval --render`, `plots/final.gif`).
    pub render: RenderConfig,
    /// The cross-host tunnel (`grasp-tunnel`) and remote actors.
    pub tunnel: TunnelConfig,
    /// What every episode draws anew; absent: the fixed scene of `[scene]`
    /// and `[path]` (see [`RandomisationConfig`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub randomisation: Option<RandomisationConfig>,
    /// The search for what can be picked at all (`actor ceiling`); absent:
    /// the preset does not define one (see [`CeilingConfig`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<CeilingConfig>,
}

impl Config {
    /// Reads, parses and validates the file at `path`; relative paths inside
    /// it (`scene.robot_urdf`, `scene.end_effector_urdf`) are resolved against
    /// its folder and made canonical (the same file, however `path` is spelled).
    pub fn load(path: &Path) -> Result<Self, ConfigLoadError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigLoadError::Read { path: path.to_owned(), source })?;
        let mut config = Self::from_toml_str(&text, path)?;
        let folder = path.parent().unwrap_or(Path::new("."));
        config.scene.robot_urdf = resolve(folder, &config.scene.robot_urdf);
        config.scene.end_effector_urdf = resolve(folder, &config.scene.end_effector_urdf);
        Ok(config)
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    /// Relative paths are left as written.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ConfigLoadError> {
        let parse_error =
            |key: String, message: String| ConfigLoadError::Parse { path: origin.to_owned(), key, message };
        let deserializer =
            toml::Deserializer::parse(text).map_err(|e| parse_error(".".into(), one_line(&e.to_string())))?;
        let config: Config = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let key = e.path().to_string();
            parse_error(key, one_line(&e.into_inner().to_string()))
        })?;
        config.validate("").map_err(|error| ConfigLoadError::Invalid { path: origin.to_owned(), error })?;
        Ok(config)
    }

    /// The value at the dotted `key` (`training.eval_seed`,
    /// `ppo.policy_network.hidden_sizes`), or `None` if there is no such
    /// key. What `learner config get` prints, so scripts never parse TOML.
    pub fn get(&self, key: &str) -> Option<toml::Value> {
        let mut value = toml::Value::try_from(self).expect("a config is representable in TOML");
        for part in key.split('.') {
            value = match value {
                toml::Value::Table(mut table) => table.remove(part)?,
                // A list's items by index: `tunnel.listen.0`.
                toml::Value::Array(mut items) => {
                    let i: usize = part.parse().ok()?;
                    (i < items.len()).then(|| items.swap_remove(i))?
                }
                _ => return None,
            };
        }
        Some(value)
    }

    /// The physics time step (s).
    pub fn dt_s(&self) -> f64 {
        self.physics.dt_s()
    }
}

impl Validate for Config {
    fn validate(&self, _prefix: &str) -> Result<(), InvalidValue> {
        self.scene.validate("scene")?;
        self.path.validate("path")?;
        self.physics.validate("physics")?;
        self.control.validate("control")?;
        self.observation.validate("observation")?;
        self.reward.validate("reward")?;
        self.episode.validate("episode")?;
        self.scripted.validate("scripted")?;
        self.ppo.validate("ppo")?;
        self.transport.validate("transport")?;
        self.training.validate("training")?;
        self.render.validate("render")?;
        self.tunnel.validate("tunnel")?;
        if let Some(r) = &self.randomisation {
            r.validate("randomisation")?;
            // One source for each: with [randomisation] the episode draws them.
            for (key, value, range) in [
                ("control.action_delay_s", self.control.action_delay_s, "action_delay_s"),
                ("observation.noise_std", self.observation.noise_std, "observation_noise_std"),
                (
                    "control.joint_acceleration_limit_rad_s2",
                    self.control.joint_acceleration_limit_rad_s2,
                    "joint_acceleration_limit_rad_s2",
                ),
            ] {
                if value != 0.0 {
                    return Err(InvalidValue::new(
                        key,
                        value,
                        format!(
                            "is drawn per episode from randomisation.{range} when [randomisation] is present: set \
                             randomisation.{range} = [{value}, {value}] (or a range) and {key} = 0"
                        ),
                    ));
                }
            }
        }
        if let Some(c) = &self.ceiling {
            c.validate("ceiling")?;
        }
        self.check_ceiling()?;
        if self.training.max_policy_lag > self.transport.reject_older_than_versions {
            return Err(InvalidValue::new(
                "training.max_policy_lag",
                self.training.max_policy_lag,
                format!(
                    "must be at most transport.reject_older_than_versions = {} (batches older than that are rejected on arrival)",
                    self.transport.reject_older_than_versions
                ),
            ));
        }
        // A batch header carries the next observation of every time-limit
        // cut-off in the batch; consecutive cut-offs are an episode apart.
        let episode_steps = ((self.episode.time_limit_s - 1e-9) / self.physics.control_period_s).ceil().max(1.0) as u64;
        let per_batch = self.transport.transitions_per_batch.saturating_sub(1) / episode_steps + 1;
        let max = crate::transport::MAX_TRUNCATIONS_PER_BATCH as u64;
        if per_batch > max {
            return Err(InvalidValue::new(
                "episode.time_limit_s",
                self.episode.time_limit_s,
                format!(
                    "episodes of {episode_steps} control steps can end {per_batch} times by the time limit in one batch of \
                     transport.transitions_per_batch = {} steps, but a batch header carries at most {max}: use longer \
                     episodes or smaller batches",
                    self.transport.transitions_per_batch
                ),
            ));
        }
        // The report puts the cuboid's centre at the path's minimum: the tool
        // point starts there.
        let start_z = self.path.z_at(self.path.vertex_y_m());
        let cuboid_centre_z = self.scene.desk_top_height_m + 0.5 * self.scene.cuboid_size_m[2];
        if (start_z - cuboid_centre_z).abs() > 1e-3 {
            return Err(InvalidValue::new(
                "path.c_m",
                self.path.c_m,
                format!(
                    "the path's minimum is at z = {start_z:.4} m but the standing cuboid's centre is at z = {cuboid_centre_z:.4} m \
                     (desk top + half the cuboid's height); they must agree within 1 mm"
                ),
            ));
        }
        Ok(())
    }
}

/// `p` against `folder` when relative, made canonical when the file exists,
/// so that one file reached by two spellings (a relative and an absolute
/// config path, a symlink) gives equal configs: checkpoints compare the
/// config they were written with against the one given to `--resume` and
/// `verify-run`. A missing file keeps the joined path, for its error to name.
fn resolve(folder: &Path, p: &Path) -> PathBuf {
    let joined = if p.is_absolute() { p.to_owned() } else { folder.join(p) };
    std::fs::canonicalize(&joined).unwrap_or(joined)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
