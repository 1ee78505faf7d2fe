//! `grasp_env._core.Env`: one environment, what `grasp_env.GraspEnv` wraps.

use grasp_actor::eval::EpisodeObserver;
use grasp_actor::render::{Recorder, Recording};
use grasp_protocol::config::{Config, ACTION_DIM};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::episode::{build_environment, load_config, seed_purpose, Episode};
use crate::seeds::EpisodeSeeds;

/// One environment of a config (a `Config::load`ed TOML file): reset, step,
/// and the frames of the current episode when recording.
#[pyclass(module = "grasp_env._core")]
pub struct Env {
    config: Config,
    episode: Episode,
    /// The current episode's frames, when recording.
    recorder: Option<Recorder>,
    record: bool,
}

fn observation_bytes<'py>(py: Python<'py>, values: &[f32]) -> Bound<'py, PyBytes> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
    PyBytes::new(py, &bytes)
}

#[pymethods]
impl Env {
    /// Loads the config at `config_path` and builds the environment; its
    /// episodes come from seed sets of `seed_purpose` ("training",
    /// "evaluation", "final_evaluation" or "study") and `stream`. `record`
    /// keeps the current episode's frames (for `render_rgb`, `episode_gif`).
    #[new]
    #[pyo3(signature = (config_path, seed_purpose_name, stream, record))]
    fn new(config_path: &str, seed_purpose_name: &str, stream: u64, record: bool) -> PyResult<Self> {
        let config = load_config(config_path)?;
        let purpose = seed_purpose(seed_purpose_name)?;
        let env = build_environment(&config)?;
        let episode = Episode::new(env, EpisodeSeeds::new(purpose, stream, 0, 1));
        Ok(Self { config, episode, recorder: None, record })
    }

    /// Starts an episode: the first of base seed `seed` when given, else the
    /// next one; or exactly `episode_seed` (a trace's `episode_seed`).
    /// Returns the observation (float32 bytes) and the info as JSON.
    #[pyo3(signature = (seed=None, episode_seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        episode_seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyBytes>, String)> {
        let episode = &mut self.episode;
        py.detach(|| episode.reset(seed, episode_seed));
        if self.record {
            let mut recorder = Recorder::new();
            let (index, seed) = (self.episode.choice.place.map_or(0, |(_, i)| i), self.episode.choice.seed);
            recorder
                .episode_started(index, seed, &self.episode.env)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            self.recorder = Some(recorder);
        }
        Ok((observation_bytes(py, self.episode.env.observation()), self.episode.reset_info()))
    }

    /// One control step with the action (v_y m/s, ω rad/s; clipped to
    /// `[control]`'s limits as the actors clip it). Returns the observation
    /// (float32 bytes), the reward, terminated, truncated and the info as JSON.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        v_y_m_s: f64,
        omega_rad_s: f64,
    ) -> PyResult<(Bound<'py, PyBytes>, f64, bool, bool, String)> {
        if self.episode.ended {
            return Err(PyRuntimeError::new_err(
                "step() after the episode ended (terminated or truncated): call reset() first",
            ));
        }
        let episode = &mut self.episode;
        let outcome = py.detach(|| episode.step([v_y_m_s, omega_rad_s]));
        if let Some(recorder) = self.recorder.as_mut() {
            let (index, seed) = (self.episode.choice.place.map_or(0, |(_, i)| i), self.episode.choice.seed);
            recorder
                .step(index, seed, &self.episode.env, &outcome, self.episode.episode_return)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        }
        let info = self.episode.step_info(&outcome);
        Ok((
            observation_bytes(py, self.episode.env.observation()),
            outcome.reward,
            outcome.terminal,
            outcome.truncated,
            info,
        ))
    }

    /// The current frame as RGB bytes (height × width × 3; `render_size`),
    /// at the scale that fits the episode so far.
    fn render_rgb<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let recording = self.recording()?;
        let rgb = recording.draw_last_frame(&self.config.render).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(PyBytes::new(py, &rgb))
    }

    /// The current episode so far as an animated GIF (the file's bytes),
    /// drawn as `actor eval --render` draws it.
    fn episode_gif<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let recording = self.recording()?;
        let animation = recording
            .render(&self.config.render, self.config.physics.control_period_s)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(PyBytes::new(py, &animation.gif))
    }

    /// (height, width) of a frame (pixels; `[render]`).
    #[getter]
    fn render_size(&self) -> (u64, u64) {
        (self.config.render.height_px, self.config.render.width_px)
    }

    /// What the environment's spaces and docs come from.
    #[getter]
    fn task(&self) -> PyResult<TaskSpec> {
        TaskSpec::of(&self.config)
    }
}

impl Env {
    fn recording(&self) -> PyResult<&Recording> {
        match &self.recorder {
            Some(r) => Ok(r.recording()),
            None => Err(PyRuntimeError::new_err(
                "nothing recorded: make the environment with render_mode=\"rgb_array\" and reset() it first",
            )),
        }
    }
}

/// What a config's environments look like from Python: the observation's
/// entries, the action's limits, and the config itself.
#[pyclass(module = "grasp_env._core", frozen)]
#[derive(Clone)]
pub struct TaskSpec {
    /// The observation's entries: (name, meaning) in order (the preset's,
    /// from `grasp_protocol::config::ObservationField`).
    #[pyo3(get)]
    observation_fields: Vec<(&'static str, &'static str)>,
    /// The action limits: (|v_y| m/s, |ω| rad/s).
    #[pyo3(get)]
    action_limits: [f64; ACTION_DIM],
    /// The whole config as JSON (as loaded, paths resolved).
    #[pyo3(get)]
    config_json: String,
}

impl TaskSpec {
    /// `config`'s spec.
    pub fn of(config: &Config) -> PyResult<Self> {
        Ok(Self {
            observation_fields: config.observation.preset.fields().iter().map(|f| (f.name(), f.meaning())).collect(),
            action_limits: [config.control.max_tool_speed_y_m_s, config.control.max_angular_speed_rad_s],
            config_json: serde_json::to_string(config).map_err(|e| PyValueError::new_err(e.to_string()))?,
        })
    }
}
