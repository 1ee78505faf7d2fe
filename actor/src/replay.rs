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
    /// When fragments are due.
    pace: Pace,
}

/// When a replay's fragments are due at a chosen rate: a period after the
/// last one was due, or at once if that has passed; one late fragment, then
/// the pace again (no burst to catch up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pace {
    /// Time between fragments (zero: as fast as it can).
    period: Duration,
    /// When the next fragment is due.
    next_due: Instant,
}

impl Pace {
    /// Fragments of `steps_per_fragment` steps at `steps_per_s` (0: no pace), the first due at `now`.
    pub fn new(steps_per_fragment: u64, steps_per_s: f64, now: Instant) -> Self {
        let period = if steps_per_s > 0.0 {
            Duration::from_secs_f64(steps_per_fragment as f64 / steps_per_s)
        } else {
            Duration::ZERO
        };
        Self { period, next_due: now }
    }

    /// A fragment was made at `now`: the next is due a period after the
    /// last due time, or at `now` if that has passed.
    pub fn fragment_made(&mut self, now: Instant) {
        self.next_due = self.next_due.max(now.checked_sub(self.period).unwrap_or(now)) + self.period;
    }

    /// How long after `now` the next fragment is due (zero: now).
    pub fn due_in(&self, now: Instant) -> Duration {
        self.next_due.saturating_duration_since(now)
    }
}

impl Replay {
    /// Actor `actor_id`'s replay of `recording`, at `steps_per_s` control
    /// steps per second (0: as fast as it can) in fragments of
    /// `config.transport.transitions_per_batch`.
    pub fn new(config: &Config, actor_id: u32, recording: Recording, steps_per_s: f64) -> Self {
        let starts = &recording.episode_starts;
        let cursor = starts[actor_id as usize % starts.len()];
        let pace = Pace::new(config.transport.transitions_per_batch, steps_per_s, Instant::now());
        Self { actor_id, recording, cursor, pace }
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
        self.pace.fragment_made(Instant::now());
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
        self.pace.due_in(Instant::now())
    }

    fn replayed(&self) -> bool {
        true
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
    run_with(config, settings, Replay::new(config, settings.actor_id, recording, steps_per_s), started)
}

#[cfg(test)]
mod tests {
    use super::{Duration, Instant, Pace};

    #[test]
    fn a_paced_replay_makes_a_fragment_a_period_apart_and_never_bursts_to_catch_up() {
        let t0 = Instant::now();
        // 256 steps at 2,560 steps/s: a fragment every 100 ms.
        let mut pace = Pace::new(256, 2560.0, t0);
        assert_eq!(pace.due_in(t0), Duration::ZERO, "the first is due at once");
        pace.fragment_made(t0);
        assert_eq!(pace.due_in(t0), Duration::from_millis(100));
        assert_eq!(pace.due_in(t0 + Duration::from_millis(40)), Duration::from_millis(60));
        // On time: the next a period after the last due time.
        pace.fragment_made(t0 + Duration::from_millis(100));
        assert_eq!(pace.due_in(t0 + Duration::from_millis(100)), Duration::from_millis(100));
        // A second late: one fragment at once, then the pace again, not
        // ten at once to catch up.
        let late = t0 + Duration::from_millis(1200);
        pace.fragment_made(late);
        assert_eq!(pace.due_in(late), Duration::ZERO);
        pace.fragment_made(late);
        assert_eq!(pace.due_in(late), Duration::from_millis(100));
        // Unpaced: always now.
        let mut free = Pace::new(256, 0.0, t0);
        free.fragment_made(t0);
        assert_eq!(free.due_in(t0), Duration::ZERO);
    }
}
