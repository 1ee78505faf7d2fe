//! `grasp_env._core.VecEnv`: N environments stepped in Rust threads with the
//! GIL released, what `grasp_env.GraspVectorEnv` wraps.
//!
//! Autoreset is Gymnasium's `NEXT_STEP` mode: the step that ends a
//! sub-environment's episode returns its last observation and
//! terminated/truncated; the next `step` resets it (its action is ignored)
//! and returns the new episode's first observation, reward 0 and both flags
//! false. Sub-environment `i` of `n` runs episodes `i`, `i + n`, `i + 2n`, …
//! of its seed set, so together they run exactly the episodes `actor eval`
//! runs from the same set.

use grasp_protocol::config::{Config, ACTION_DIM};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::env::TaskSpec;
use crate::episode::{build_environment, load_config, outcome_name, seed_purpose, Episode};
use crate::seeds::EpisodeSeeds;

/// What one sub-environment's step produced.
#[derive(Debug, Clone, Default)]
struct SlotStep {
    reward: f64,
    terminated: bool,
    truncated: bool,
    /// The episode just reset (NEXT_STEP): its info as JSON.
    reset_info: Option<String>,
    /// The episode just ended: (outcome, return, length, draw as JSON).
    end: Option<(String, f64, u32, String)>,
}

/// N environments of one config.
#[pyclass(module = "grasp_env._core")]
pub struct VecEnv {
    config: Config,
    episodes: Vec<Episode>,
    /// Sub-environments whose episode ended at the last step (reset at the next).
    pending_reset: Vec<bool>,
    threads: usize,
}

impl VecEnv {
    fn observations<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes: Vec<u8> =
            self.episodes.iter().flat_map(|e| e.env.observation().iter().flat_map(|v| v.to_ne_bytes())).collect();
        PyBytes::new(py, &bytes)
    }
}

#[pymethods]
impl VecEnv {
    /// `num_envs` environments of the config at `config_path`, stepped by up
    /// to `threads` threads; their episodes come from one seed set of
    /// `seed_purpose` and `stream`, interleaved (see the module's docs).
    #[new]
    #[pyo3(signature = (config_path, num_envs, seed_purpose_name, stream, threads))]
    fn new(config_path: &str, num_envs: usize, seed_purpose_name: &str, stream: u64, threads: usize) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs = 0: a vector environment needs at least one environment"));
        }
        if threads == 0 {
            return Err(PyValueError::new_err("threads = 0: stepping needs at least one thread"));
        }
        let config = load_config(config_path)?;
        let purpose = seed_purpose(seed_purpose_name)?;
        let n = num_envs as u64;
        let episodes = (0..n)
            .map(|i| Ok(Episode::new(build_environment(&config)?, EpisodeSeeds::new(purpose, stream, i, n))))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Self { config, episodes, pending_reset: vec![false; num_envs], threads: threads.min(num_envs) })
    }

    /// Resets every sub-environment: the first episodes of base seed `seed`
    /// when given, else each one's next. Returns the observations (float32
    /// bytes, num_envs × dim) and each one's reset info as JSON.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> (Bound<'py, PyBytes>, Vec<String>) {
        let threads = self.threads;
        let episodes = &mut self.episodes;
        py.detach(|| parallel(episodes, threads, |e, _| e.reset(seed, None)));
        self.pending_reset.iter_mut().for_each(|p| *p = false);
        (self.observations(py), self.episodes.iter().map(Episode::reset_info).collect())
    }

    /// One step of every sub-environment with `actions` (float64 bytes,
    /// num_envs × 2: v_y m/s, ω rad/s each). Returns the observations
    /// (float32 bytes), rewards (float64 bytes), terminated and truncated
    /// (one byte each), the reset infos of sub-environments this step reset
    /// ((index, JSON)), and the ends of episodes this step ended ((index,
    /// outcome, return, length, draw JSON)).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &[u8],
    ) -> PyResult<(
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Vec<(usize, String)>,
        Vec<(usize, String, f64, u32, String)>,
    )> {
        let n = self.episodes.len();
        let want = n * ACTION_DIM * 8;
        if actions.len() != want {
            return Err(PyValueError::new_err(format!(
                "actions hold {} bytes; {n} environments × {ACTION_DIM} float64 entries are {want}",
                actions.len()
            )));
        }
        let actions: Vec<[f64; ACTION_DIM]> = actions
            .chunks_exact(ACTION_DIM * 8)
            .map(|c| std::array::from_fn(|k| f64::from_ne_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"))))
            .collect();
        let pending = &self.pending_reset;
        let threads = self.threads;
        let episodes = &mut self.episodes;
        let steps: Vec<SlotStep> = py.detach(|| {
            parallel(episodes, threads, |episode, i| {
                if pending[i] {
                    episode.reset(None, None);
                    return SlotStep { reset_info: Some(episode.reset_info()), ..SlotStep::default() };
                }
                let outcome = episode.step(actions[i]);
                let end = outcome.end.as_ref().map(|end| {
                    let draw = serde_json::to_string(episode.env.draw()).unwrap_or_default();
                    (outcome_name(end).to_owned(), episode.episode_return, episode.env.steps(), draw)
                });
                SlotStep {
                    reward: outcome.reward,
                    terminated: outcome.terminal,
                    truncated: outcome.truncated,
                    reset_info: None,
                    end,
                }
            })
        });
        let mut rewards = Vec::with_capacity(8 * n);
        let (mut terminated, mut truncated) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut resets, mut ends) = (Vec::new(), Vec::new());
        for (i, s) in steps.into_iter().enumerate() {
            rewards.extend_from_slice(&s.reward.to_ne_bytes());
            terminated.push(u8::from(s.terminated));
            truncated.push(u8::from(s.truncated));
            self.pending_reset[i] = s.end.is_some();
            if let Some(info) = s.reset_info {
                resets.push((i, info));
            }
            if let Some((outcome, ret, len, draw)) = s.end {
                ends.push((i, outcome, ret, len, draw));
            }
        }
        Ok((
            self.observations(py),
            PyBytes::new(py, &rewards),
            PyBytes::new(py, &terminated),
            PyBytes::new(py, &truncated),
            resets,
            ends,
        ))
    }

    /// How many sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.episodes.len()
    }

    /// What the environment's spaces and docs come from.
    #[getter]
    fn task(&self) -> PyResult<TaskSpec> {
        TaskSpec::of(&self.config)
    }

    /// Each sub-environment's current episode seed.
    #[getter]
    fn episode_seeds(&self) -> Vec<u64> {
        self.episodes.iter().map(|e| e.choice.seed).collect()
    }
}

/// Runs `f(episode, index)` for every episode, split into up to `threads`
/// contiguous groups, one thread each; results in the episodes' order.
fn parallel<T: Send>(episodes: &mut [Episode], threads: usize, f: impl Fn(&mut Episode, usize) -> T + Sync) -> Vec<T> {
    let per = episodes.len().div_ceil(threads.max(1));
    if threads <= 1 {
        return episodes.iter_mut().enumerate().map(|(i, e)| f(e, i)).collect();
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = episodes
            .chunks_mut(per)
            .enumerate()
            .map(|(c, chunk)| {
                let f = &f;
                scope.spawn(move || chunk.iter_mut().enumerate().map(|(k, e)| f(e, c * per + k)).collect::<Vec<T>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a stepping thread panicked")).collect()
    })
}
