//! Where an actor's steps and evaluation answers come from
//! ([`StepSource`]): the physics of `actor run`
//! ([`Physics`](super::physics::Physics)) or the recording of `actor replay`
//! ([`crate::replay::Replay`]). Everything else an actor does (the
//! protocol) is the same for both.

use std::time::Duration;

use grasp_protocol::evaluation::{EvaluationRequest, EvaluationTotals};
use grasp_protocol::policy::PolicySnapshot;
use grasp_protocol::transport::BatchWriter;

use super::error::ActorRunError;
use super::failed_draws::ReplayedDraws;
use crate::env::UnservableDraws;
use crate::render::Animation;

/// What one [`StepSource::fill`] pushed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Filled {
    /// Control steps pushed.
    pub steps: u64,
    /// Episodes that ended among them.
    pub episodes: u64,
}

/// A source of an actor's transitions and evaluation answers.
pub trait StepSource {
    /// Pushes steps (chosen by `policy`, or recorded) into `batch` until it is full.
    fn fill(&mut self, batch: &mut BatchWriter<'_>, policy: &PolicySnapshot) -> Result<Filled, ActorRunError>;

    /// The observation after the last step pushed: the batch's final observation.
    fn final_observation(&self) -> &[f32];

    /// Runs the evaluation `request` with the deterministic `policy` (or
    /// answers it from recorded outcomes).
    fn evaluate(
        &mut self,
        policy: PolicySnapshot,
        request: &EvaluationRequest,
    ) -> Result<EvaluationTotals, ActorRunError>;

    /// Draws the request's episodes of the deterministic `policy` as an
    /// animation; `None` when it cannot (said in the log): the learner
    /// then ends its run without one.
    fn render(
        &mut self,
        policy: PolicySnapshot,
        request: &EvaluationRequest,
    ) -> Result<Option<Animation>, ActorRunError>;

    /// How long until the next fragment is due (a replay at a chosen rate);
    /// zero: at once.
    fn next_fragment_in(&self) -> Duration {
        Duration::ZERO
    }

    /// True if the steps come from a recording: the actor's batches then
    /// say so (`BatchHeader::replayed`).
    fn replayed(&self) -> bool {
        false
    }

    /// Training episodes that replayed a failed draw (physics only).
    fn replayed_draws(&self) -> ReplayedDraws {
        ReplayedDraws::default()
    }

    /// Drawn starts the arm could not serve (physics only).
    fn unservable_draws(&self) -> UnservableDraws {
        UnservableDraws::default()
    }
}
