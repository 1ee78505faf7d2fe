//! Evaluation: run a range of episodes of a seed set with a policy and sum
//! up how they went (`grasp_protocol::evaluation::EvaluationTotals`).

use grasp_protocol::evaluation::{EpisodeOutcome, EvaluationRequest, EvaluationTotals};

use crate::env::{Environment, EpisodeEnd, JointPeaks, StepOutcome};
use crate::policy::Policy;
use crate::trace::TraceWriter;

/// How an episode that ended this way counts in an evaluation.
pub fn outcome_of(end: &EpisodeEnd) -> EpisodeOutcome {
    match end {
        EpisodeEnd::Success => EpisodeOutcome::Success,
        EpisodeEnd::Fell => EpisodeOutcome::Fell,
        EpisodeEnd::TimeLimit => EpisodeOutcome::TimeLimit,
        EpisodeEnd::PhysicsBlowUp { .. } => EpisodeOutcome::PhysicsBlowUp,
        EpisodeEnd::InvalidAction => EpisodeOutcome::InvalidAction,
    }
}

/// Sees the episodes of an evaluation as they run: traces
/// ([`TraceWriter`]), animations ([`crate::render::Recorder`]).
pub trait EpisodeObserver {
    /// Episode `episode` (its index in the seed set) was just reset from `seed`.
    fn episode_started(&mut self, episode: u64, seed: u64, env: &Environment) -> std::io::Result<()>;
    /// A step of it ran with `outcome`; `episode_return` sums its rewards so far.
    fn step(
        &mut self,
        episode: u64,
        seed: u64,
        env: &Environment,
        outcome: &StepOutcome,
        episode_return: f64,
    ) -> std::io::Result<()>;
}

impl EpisodeObserver for TraceWriter {
    fn episode_started(&mut self, _episode: u64, _seed: u64, _env: &Environment) -> std::io::Result<()> {
        Ok(())
    }

    fn step(
        &mut self,
        episode: u64,
        seed: u64,
        env: &Environment,
        outcome: &StepOutcome,
        _: f64,
    ) -> std::io::Result<()> {
        self.write_step(episode, seed, env, outcome)
    }
}

/// Gathers the peak joint speeds and accelerations over an evaluation's
/// episodes (`actor eval`'s `joint_peaks`).
#[derive(Debug, Default)]
pub struct PeakGatherer {
    /// The largest of every episode's peaks.
    pub peaks: JointPeaks,
}

impl EpisodeObserver for PeakGatherer {
    fn episode_started(&mut self, _episode: u64, _seed: u64, _env: &Environment) -> std::io::Result<()> {
        Ok(())
    }

    fn step(&mut self, _: u64, _: u64, env: &Environment, outcome: &StepOutcome, _: f64) -> std::io::Result<()> {
        if outcome.end.is_some() {
            self.peaks.merge(env.joint_peaks());
        }
        Ok(())
    }
}

/// Gathers how far the tool point strays from the planned path: at every
/// control step, the distance from the tool point to the path's point at
/// the same s (`PlannedPath::s_of`), so both its height above or below the
/// path and its distance from the path's plane count. The resolved-rate
/// controller holds the tool on the path; what it cannot hold (servos that
/// give way, contact pushing the arm) shows here.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathErrorGatherer {
    /// Control steps seen.
    pub steps: u64,
    /// Sum of the squared distances (m²).
    pub sum_sq_m2: f64,
    /// The largest distance (m).
    pub max_m: f64,
}

impl PathErrorGatherer {
    /// The root mean square of the distances (m); `None` before any step.
    pub fn rms_m(&self) -> Option<f64> {
        (self.steps > 0).then(|| (self.sum_sq_m2 / self.steps as f64).sqrt())
    }

    /// Adds one step's distance (m).
    pub fn add(&mut self, distance_m: f64) {
        self.steps += 1;
        self.sum_sq_m2 += distance_m * distance_m;
        self.max_m = self.max_m.max(distance_m);
    }
}

impl EpisodeObserver for PathErrorGatherer {
    fn episode_started(&mut self, _episode: u64, _seed: u64, _env: &Environment) -> std::io::Result<()> {
        Ok(())
    }

    fn step(&mut self, _: u64, _: u64, env: &Environment, _: &StepOutcome, _: f64) -> std::io::Result<()> {
        let tool = env.tool_point();
        let path = env.path();
        self.add((tool - path.point_at(path.s_of(&tool))).norm());
        Ok(())
    }
}

/// Runs `request`'s episodes of `policy` (episode i of the request starts
/// from [`EvaluationRequest::episode_seed`]`(i)`), writing every step to
/// `trace` if given, and returns their totals. Several actors can split one
/// evaluation into ranges and together run exactly the episodes one would.
pub fn evaluate(
    env: &mut Environment,
    policy: &mut dyn Policy,
    request: &EvaluationRequest,
    trace: Option<&mut TraceWriter>,
) -> std::io::Result<EvaluationTotals> {
    match trace {
        Some(t) => evaluate_observed(env, policy, request, &mut [t]),
        None => evaluate_observed(env, policy, request, &mut []),
    }
}

/// [`evaluate`], with every episode's reset and step shown to each of `observers`.
pub fn evaluate_observed(
    env: &mut Environment,
    policy: &mut dyn Policy,
    request: &EvaluationRequest,
    observers: &mut [&mut dyn EpisodeObserver],
) -> std::io::Result<EvaluationTotals> {
    let mut totals = EvaluationTotals::default();
    for i in 0..request.episodes {
        let seed = request.episode_seed(i);
        let episode = request.first_episode + i;
        env.reset(seed);
        policy.reset(seed);
        for o in observers.iter_mut() {
            o.episode_started(episode, seed, env)?;
        }
        let mut episode_return = 0.0;
        loop {
            let action = policy.act(env.observation());
            let outcome = env.step(action);
            episode_return += outcome.reward;
            for o in observers.iter_mut() {
                o.step(episode, seed, env, &outcome, episode_return)?;
            }
            if let Some(end) = &outcome.end {
                totals.record(outcome_of(end), episode_return, u64::from(env.steps()));
                break;
            }
        }
    }
    Ok(totals)
}

#[cfg(test)]
mod tests {
    use super::PathErrorGatherer;

    #[test]
    fn the_path_error_is_the_root_mean_square_and_the_largest_distance() {
        let mut g = PathErrorGatherer::default();
        assert_eq!(g.rms_m(), None, "no step yet");
        for d in [3e-4, 4e-4, 0.0, 0.0] {
            g.add(d);
        }
        assert!((g.rms_m().unwrap() - 2.5e-4).abs() < 1e-12, "sqrt((9 + 16) / 4) * 1e-4");
        assert_eq!((g.steps, g.max_m), (4, 4e-4));
    }
}
