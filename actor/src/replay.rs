//! `actor replay`: an actor that speaks the whole protocol (joins, takes
//! weights, answers collect requests with batches that pass every check,
//! answers evaluations, stops) but takes its transitions from a recording
//! (`actor run --record FILE`, [`crate::recording`]) instead of physics. No
//! physics cost, so a hundred of them fit on two cores: a load test of one
//! learner, its transport and its update, at as many actors as a cluster
//! would have.
//!
//! - Steps are replayed in the recorded order, in a loop (the recording
//!   ends at an episode's end, so the loop starts a new one); actor a
//!   starts at recorded episode a (mod their number), so actors do not send
//!   the same batches at the same time. Each batch is written in place into
//!   shared memory as a real actor's, stamped with the current weights'
//!   version, and marked replayed in its header (`BatchHeader::replayed`),
//!   which the learner counts; nothing else tells it apart.
//! - The recorded log-probabilities are the recording policy's, so the
//!   learner's importance ratios are not those of a real run: a replay
//!   measures throughput, not learning.
//! - `--steps-per-s R` paces it at R control steps per second (a fragment
//!   every `transitions_per_batch / R` seconds, as a real actor of that speed
//!   would deliver); 0 (the default) is as fast as it can.
//! - An evaluation of n episodes is answered from the recorded episodes'
//!   outcomes (episode i of the request: recorded episode (first + i) mod
//!   their number), at once; the request's seeds are not run.
//! - A render request gets no animation (the log says so): the learner
//!   ends its run without `plots/final.gif` after `training.render_timeout_s`.

use std::path::Path;
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals};
use grasp_protocol::policy::PolicySnapshot;
use grasp_protocol::transport::{BatchWriter, EpisodeSummary, StepEnd};

use crate::recording::{RecordedEnd, RecordedEpisode, Recording};
use crate::render::Animation;
use crate::run::source::{Filled, StepSource};
use crate::run::{run_with, ActorReport, ActorRunError, ActorSettings};

/// Replays a recording, in a loop.
#[derive(Debug)]
pub struct Replay {
    actor_id: u32,
    recording: Recording,
    /// The next step to push.
    cursor: usize,
    /// Seconds per fragment at the chosen rate (0: as fast as it can).
    fragment_period_s: f64,
    /// When the next fragment is due.
    next_due: Instant,
}

impl Replay {
    /// Actor `actor_id`'s replay of `recording`, at `steps_per_s` control
    /// steps per second (0: as fast as it can) in fragments of
    /// `config.transport.transitions_per_batch`.
    pub fn new(config: &Config, actor_id: u32, recording: Recording, steps_per_s: f64) -> Self {
        let starts = &recording.episode_starts;
        let cursor = starts[actor_id as usize % starts.len()];
        let fragment_period_s =
            if steps_per_s > 0.0 { config.transport.transitions_per_batch as f64 / steps_per_s } else { 0.0 };
        Self { actor_id, recording, cursor, fragment_period_s, next_due: Instant::now() }
    }
}

/// `EpisodeSummary` of a recorded episode.
fn summary(e: &RecordedEpisode) -> EpisodeSummary {
    EpisodeSummary {
        episode_return: e.episode_return,
        length_steps: e.length_steps,
        success: e.outcome == grasp_protocol::evaluation::EpisodeOutcome::Success,
    }
}

impl StepSource for Replay {
    fn fill(&mut self, batch: &mut BatchWriter<'_>, _policy: &PolicySnapshot) -> Result<Filled, ActorRunError> {
        let steps = &self.recording.steps;
        let mut filled = Filled::default();
        while !batch.is_full() {
            let s = &steps[self.cursor];
            let end = match &s.end {
                RecordedEnd::Continues => StepEnd::Continues,
                RecordedEnd::Terminal(e) => StepEnd::Terminal(summary(e)),
                RecordedEnd::Truncated { next_observation, episode } => {
                    StepEnd::Truncated { next_observation, episode: summary(episode) }
                }
            };
            batch.push(&s.observation, s.privileged, s.action, s.log_prob, s.reward, end)?;
            filled.steps += 1;
            filled.episodes += u64::from(s.end.episode().is_some());
            self.cursor = (self.cursor + 1) % steps.len();
        }
        if self.fragment_period_s > 0.0 {
            // Due a period after the last one, or after now if it fell
            // behind (no burst to catch up).
            let period = Duration::from_secs_f64(self.fragment_period_s);
            let now = Instant::now();
            self.next_due = self.next_due.max(now.checked_sub(period).unwrap_or(now)) + period;
        }
        Ok(filled)
    }

    fn final_observation(&self) -> &[f32] {
        // The step after the batch's last: its next state (the recording
        // ends at an episode's end, so the loop's wrap starts a new one).
        &self.recording.steps[self.cursor].observation
    }

    fn evaluate(
        &mut self,
        _policy: PolicySnapshot,
        request: &EvaluationRequest,
    ) -> Result<EvaluationTotals, ActorRunError> {
        let episodes = &self.recording.episodes;
        let mut totals = EvaluationTotals::default();
        for i in 0..request.episodes {
            let e = &episodes[((request.first_episode + i) % episodes.len() as u64) as usize];
            totals.record(e.outcome, e.episode_return, e.length_steps);
        }
        Ok(totals)
    }

    fn render(
        &mut self,
        _policy: PolicySnapshot,
        _request: &EvaluationRequest,
    ) -> Result<Option<Animation>, ActorRunError> {
        tracing::warn!(actor_id = self.actor_id, "a replay actor draws no animation; the learner goes without");
        Ok(None)
    }

    fn next_fragment_in(&self) -> Duration {
        self.next_due.saturating_duration_since(Instant::now())
    }
}

/// Runs a replay actor of `recording_path` until stop, a signal or the
/// learner's absence, as `actor run` does.
pub fn replay(
    config: &Config,
    settings: &ActorSettings,
    recording_path: &Path,
    steps_per_s: f64,
) -> Result<ActorReport, ActorRunError> {
    let started = Instant::now();
    let recording = Recording::load(recording_path, config)?;
    tracing::info!(
        actor_id = settings.actor_id,
        recording = %recording_path.display(),
        steps = recording.steps.len(),
        episodes = recording.episodes.len(),
        fragments = recording.fragments,
        steps_dropped = recording.steps_dropped,
        cut_frame = recording.cut_frame,
        steps_per_s,
        "replaying"
    );
    let settings = ActorSettings { replayed: true, ..settings.clone() };
    run_with(config, &settings, Replay::new(config, settings.actor_id, recording, steps_per_s), started)
}
