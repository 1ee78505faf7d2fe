//! The ceiling: which draws of an evaluation any controller picks at all.
//!
//! A learned policy's success rate on drawn scenes means little until it is
//! held against what can be picked: some draws (a slippery collar, a heavy
//! cuboid) may defeat every controller. For each draw of an evaluation
//! (the final evaluation's, [`EvaluationRequest::final_evaluation`]), the
//! search tries, in order, until one picks the cuboid:
//! 1. the scripted controller of `[scripted]`;
//! 2. the policies it is given (e.g. the committed robust policy);
//! 3. up to `ceiling.tries_per_draw` open-loop schedules of the scripted kind
//!    ([`schedule_of_try`]), each drawn from `[ceiling]`'s ranges with a
//!    generator seeded by the draw's episode seed and the try's index.
//!
//! Episodes are deterministic from their seed, so a draw that something
//! picked is pickable, and the fraction of pickable draws, C, is a lower
//! bound on the ceiling: a search with more tries or a richer family of
//! controllers can only raise it. Each draw's verdict ([`DrawVerdict`]) says
//! what picked it and after how many tries; [`slices`](mod@slices) cuts the
//! verdicts by the drawn parameters.

pub mod slices;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use grasp_protocol::config::{CeilingConfig, Config, PathDirections, ScriptedConfig};
use grasp_protocol::evaluation::EvaluationRequest;

use crate::env::{EnvError, Environment, EpisodeDraw, EpisodeEnd};
use crate::policy::{Policy, ScriptedPolicy};

/// One open-loop schedule: the scripted controller's turn and travel, the
/// turn starting `turn_delay_s` late.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Schedule {
    /// Signed speeds and amounts, as `[scripted]` holds them.
    pub scripted: ScriptedConfig,
    /// How long the collar waits before it turns (s).
    pub turn_delay_s: f64,
}

/// What picked a draw.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Picker {
    /// The scripted controller of `[scripted]`.
    Scripted,
    /// Given policy number `index` (in the order given), named `name`.
    Policy {
        /// Its place among the given policies.
        index: usize,
        /// Its name (the file it came from).
        name: String,
    },
    /// Try `try_index` of the search (0-based), with this schedule.
    Search {
        /// Which try.
        try_index: u32,
        /// The schedule that picked it.
        schedule: Schedule,
    },
}

/// One draw's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrawVerdict {
    /// The episode's index in the evaluation's seed set.
    pub episode: u64,
    /// Its seed.
    pub seed: u64,
    /// What it drew.
    pub draw: EpisodeDraw,
    /// What picked it first; `None`: nothing did.
    pub picked_by: Option<Picker>,
    /// Episodes run on it: the scripted controller, the policies and the schedules tried.
    pub episodes_run: u32,
    /// Whether the judged policy (if one was given) picked it, on its own.
    pub judged: Option<bool>,
}

/// The search failed.
#[derive(Debug, thiserror::Error)]
pub enum CeilingError {
    /// The config has no `[ceiling]` section.
    #[error("the config has no [ceiling] section: add one (assets/config/robust.toml has one) to say what to search")]
    NoSearch,
    /// The environment could not be built.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A policy to try or judge could not be made.
    #[error("{0}")]
    Policy(String),
}

/// The policies one search thread tries and judges: made once per thread.
pub type PolicyMaker<'a> = dyn Fn() -> Result<(Vec<NamedPolicy>, Option<NamedPolicy>), CeilingError> + Sync + 'a;

/// Schedule `try_index` of the draw with episode seed `episode_seed`: each
/// quantity uniform in its `[ceiling]` range, from a generator seeded by the
/// two alone (so a verdict can be replayed from its line).
pub fn schedule_of_try(ceiling: &CeilingConfig, episode_seed: u64, try_index: u32) -> Schedule {
    let mut rng = ChaCha8Rng::seed_from_u64(episode_seed ^ 0xce11_1a6e_5ea2_c400);
    rng.set_stream(u64::from(try_index));
    let mut uniform = |[lo, hi]: [f64; 2]| lo + (hi - lo) * rng.random::<f64>();
    let angular_speed = uniform(ceiling.angular_speed_rad_s);
    let turn_angle = uniform(ceiling.turn_angle_rad);
    let turn_delay_s = uniform(ceiling.turn_delay_s);
    let tool_speed = uniform(ceiling.tool_speed_y_m_s);
    let travel = uniform(ceiling.travel_y_m);
    let sign = match ceiling.turn_directions {
        PathDirections::Positive => 1.0,
        PathDirections::Negative => -1.0,
        PathDirections::Either => {
            if try_index % 2 == 0 {
                1.0
            } else {
                -1.0
            }
        }
    };
    Schedule {
        scripted: ScriptedConfig {
            angular_speed_rad_s: sign * angular_speed,
            turn_angle_rad: sign * turn_angle,
            tool_speed_y_m_s: if travel < 0.0 { -tool_speed } else { tool_speed },
            travel_y_m: travel,
        },
        turn_delay_s,
    }
}

/// Whether `policy` picks the cuboid in the episode of `seed`.
pub fn picks(env: &mut Environment, policy: &mut dyn Policy, seed: u64) -> bool {
    env.reset(seed);
    policy.reset(seed);
    loop {
        let outcome = env.step(policy.act(env.observation()));
        if let Some(end) = outcome.end {
            return end == EpisodeEnd::Success;
        }
    }
}

/// A policy the search tries, with its name.
pub struct NamedPolicy {
    /// Its name in the verdicts (e.g. its file).
    pub name: String,
    /// The policy.
    pub policy: Box<dyn Policy>,
}

/// The search over the episodes of `request`, one verdict per draw, in
/// order. `policies` are tried after the scripted controller; `judged`, if
/// given, is run on every draw on its own. Runs on `threads` threads (each
/// its own environment and copies of the policies, made by `make_policies`).
pub fn search(
    config: &Config,
    request: &EvaluationRequest,
    threads: usize,
    make_policies: &PolicyMaker<'_>,
) -> Result<Vec<DrawVerdict>, CeilingError> {
    let ceiling = config.ceiling.as_ref().ok_or(CeilingError::NoSearch)?;
    let threads = threads.clamp(1, request.episodes.max(1) as usize);
    let episodes: Vec<u64> = (0..request.episodes).collect();
    let chunk = episodes.len().div_ceil(threads).max(1);
    let results: Vec<Result<Vec<DrawVerdict>, CeilingError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = episodes
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    let mut env = Environment::new(config)?;
                    let (mut policies, mut judged) = make_policies()?;
                    let mut out = Vec::with_capacity(part.len());
                    for &i in part {
                        out.push(verdict(&mut env, config, ceiling, request, i, &mut policies, judged.as_mut()));
                    }
                    Ok(out)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a search thread panicked")).collect()
    });
    let mut verdicts = Vec::with_capacity(episodes.len());
    for r in results {
        verdicts.extend(r?);
    }
    Ok(verdicts)
}

/// The verdict of episode `i` of `request`.
fn verdict(
    env: &mut Environment,
    config: &Config,
    ceiling: &CeilingConfig,
    request: &EvaluationRequest,
    i: u64,
    policies: &mut [NamedPolicy],
    judged: Option<&mut NamedPolicy>,
) -> DrawVerdict {
    let seed = request.episode_seed(i);
    let period = config.physics.control_period_s;
    let judged = judged.map(|p| picks(env, p.policy.as_mut(), seed));
    let mut episodes_run = 1;
    let mut picked_by =
        picks(env, &mut ScriptedPolicy::new(&config.scripted, period), seed).then_some(Picker::Scripted);
    for (index, p) in policies.iter_mut().enumerate() {
        if picked_by.is_some() {
            break;
        }
        episodes_run += 1;
        if picks(env, p.policy.as_mut(), seed) {
            picked_by = Some(Picker::Policy { index, name: p.name.clone() });
        }
    }
    let mut try_index = 0;
    while picked_by.is_none() && try_index < ceiling.tries_per_draw {
        let schedule = schedule_of_try(ceiling, seed, try_index);
        episodes_run += 1;
        let mut policy = ScriptedPolicy::with_turn_delay(&schedule.scripted, period, schedule.turn_delay_s);
        if picks(env, &mut policy, seed) {
            picked_by = Some(Picker::Search { try_index, schedule });
        }
        try_index += 1;
    }
    // The draw as the episode saw it (the last reset was of this seed).
    DrawVerdict { episode: request.first_episode + i, seed, draw: env.draw().clone(), picked_by, episodes_run, judged }
}
