//! One environment and its episode bookkeeping, shared by the single
//! environment ([`crate::env`]) and the vector environment ([`crate::vector`]).

use std::path::Path;

use grasp_actor::env::{Environment, EpisodeEnd, StepOutcome};
use grasp_actor::eval::outcome_of;
use grasp_protocol::config::Config;
use grasp_protocol::evaluation::EpisodeOutcome;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;
use serde_json::json;

use grasp_protocol::seeds::SeedPurpose;

use crate::seeds::{EpisodeChoice, EpisodeSeeds};

/// Reads and checks the config at `path` (as the binaries do), as a Python error on failure.
pub fn load_config(path: &str) -> Result<Config, PyErr> {
    Config::load(Path::new(path)).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Builds an environment of `config`, as a Python error on failure.
pub fn build_environment(config: &Config) -> Result<Environment, PyErr> {
    Environment::new(config).map_err(|e| PyRuntimeError::new_err(format!("building the environment failed: {e}")))
}

/// The seed purpose named `name` (its name in summaries and on the wire:
/// `SeedPurpose`'s serde names), or a Python error naming the choices.
pub fn seed_purpose(name: &str) -> Result<SeedPurpose, PyErr> {
    serde_json::from_value(serde_json::Value::from(name)).map_err(|_| {
        let names: Vec<String> = SeedPurpose::ALL.iter().map(|p| json!(p).to_string()).collect();
        PyValueError::new_err(format!("seed_purpose = {name:?} is not one of {}", names.join(", ")))
    })
}

/// The outcome's name as `actor eval`'s totals count it (the keys of its
/// `ends`: "success", "fell", "time_limit", "physics_blow_up", "invalid_action").
pub fn outcome_name(end: &EpisodeEnd) -> &'static str {
    match outcome_of(end) {
        EpisodeOutcome::Success => "success",
        EpisodeOutcome::Fell => "fell",
        EpisodeOutcome::TimeLimit => "time_limit",
        EpisodeOutcome::PhysicsBlowUp => "physics_blow_up",
        EpisodeOutcome::InvalidAction => "invalid_action",
    }
}

/// An environment running its episodes.
pub struct Episode {
    /// The environment.
    pub env: Environment,
    /// Which episode it runs next.
    pub seeds: EpisodeSeeds,
    /// The current episode.
    pub choice: EpisodeChoice,
    /// Its return so far.
    pub episode_return: f64,
    /// Whether it has ended (a step is refused until the next reset).
    pub ended: bool,
}

impl Episode {
    /// `env` (which `Environment::new` left reset from seed 0), before its
    /// first reset: a step is refused until then, and the first reset
    /// without a seed runs the set's first episode.
    pub fn new(env: Environment, seeds: EpisodeSeeds) -> Self {
        let choice = EpisodeChoice { seed: 0, place: None };
        Self { env, seeds, choice, episode_return: 0.0, ended: true }
    }

    /// Starts the next episode: of base seed `seed` when given (see
    /// [`EpisodeSeeds::next`]), or exactly `episode_seed`.
    pub fn reset(&mut self, seed: Option<u64>, episode_seed: Option<u64>) {
        self.choice = match episode_seed {
            Some(seed) => EpisodeChoice { seed, place: None },
            None => self.seeds.next(seed),
        };
        self.env.reset(self.choice.seed);
        self.episode_return = 0.0;
        self.ended = false;
    }

    /// One control step with `action` = (v_y m/s, ω rad/s), unclipped.
    pub fn step(&mut self, action: [f64; 2]) -> StepOutcome {
        let outcome = self.env.step(action);
        self.episode_return += outcome.reward;
        self.ended = outcome.end.is_some();
        outcome
    }

    /// What a reset's `info` holds, as JSON: the episode's seed, its set
    /// and index, and the draw.
    pub fn reset_info(&self) -> String {
        let (set, index) = match self.choice.place {
            Some((set, index)) => (serde_json::to_value(set).ok(), Some(index)),
            None => (None, None),
        };
        json!({
            "episode_seed": self.choice.seed,
            "seed_set": set,
            "episode_index": index,
            "draw": self.env.draw(),
        })
        .to_string()
    }

    /// What a step's `info` holds, as JSON: the step's clipped action and the one in effect, the task's
    /// status and contacts, and at the end the outcome, return and length.
    pub fn step_info(&self, outcome: &StepOutcome) -> String {
        let mut info = json!({
            "episode_seed": self.choice.seed,
            "action": outcome.info.action,
            "action_in_effect": outcome.info.action_in_effect,
            "status": outcome.info.status,
            "contacts": outcome.info.contacts,
        });
        if let Some(end) = &outcome.end {
            info["outcome"] = json!(outcome_name(end));
            info["end"] = json!(end);
            info["episode_return"] = json!(self.episode_return);
            info["episode_length"] = json!(self.env.steps());
            info["draw"] = json!(self.env.draw());
        }
        info.to_string()
    }
}
