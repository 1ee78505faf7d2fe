//! What an actor sends back besides batches: evaluation results and
//! animations, each followed by the learner's wake-up.

use iceoryx2::port::update_connections::UpdateConnections;

use super::ActorPort;
use crate::transport::error::{PublishEvalResultError, PublishRenderError};
use crate::transport::messages::{EvalResult, RenderHeader};
use crate::transport::services::event;

impl ActorPort {
    /// Sends the answer to an evaluation request (its `fingerprint` and
    /// `actor_id` are filled in) and wakes the learner.
    pub fn publish_eval_result(&mut self, mut result: EvalResult) -> Result<(), PublishEvalResultError> {
        result.fingerprint = self.contract.fingerprint;
        result.actor_id = self.actor_id;
        result.reserved = 0;
        if let Err(e) = self.eval_results.update_connections() {
            tracing::debug!(actor_id = self.actor_id, error = ?e, "connecting to the learner's result subscriber failed");
        }
        self.eval_results.send_copy(result).map_err(|cause| PublishEvalResultError::Send {
            actor_id: self.actor_id,
            request_id: result.request_id,
            cause,
        })?;
        if let Err(e) = self.learner_notifier.notify_with_custom_event_id(event::EVAL_RESULT) {
            tracing::warn!(actor_id = self.actor_id, error = ?e, "evaluation result sent but the learner's wake-up failed");
        }
        Ok(())
    }

    /// Sends the animation answering render request `request_id`: `gif`
    /// (a GIF89a file of `frames` frames, at most `transport.max_render_bytes`)
    /// drawn with the weights `policy_version`, copied into shared memory
    /// once; then wakes the learner.
    pub fn publish_render(
        &mut self,
        request_id: u64,
        policy_version: u64,
        frames: u32,
        gif: &[u8],
    ) -> Result<(), PublishRenderError> {
        let actor_id = self.actor_id;
        let max = self.contract.transport.max_render_bytes;
        if gif.len() as u64 > max {
            return Err(PublishRenderError::TooLarge { actor_id, request_id, bytes: gif.len(), max });
        }
        if let Err(e) = self.renders.update_connections() {
            tracing::debug!(actor_id, error = ?e, "connecting to the learner's render subscriber failed");
        }
        let mut sample = self.renders.loan_slice_uninit(gif.len()).map_err(|cause| PublishRenderError::Loan {
            actor_id,
            bytes: gif.len(),
            cause,
        })?;
        *sample.user_header_mut() = RenderHeader {
            fingerprint: self.contract.fingerprint,
            request_id,
            policy_version,
            byte_count: gif.len() as u64,
            actor_id,
            frames,
        };
        let sample = sample.write_from_slice(gif);
        let delivered = sample.send().map_err(|cause| PublishRenderError::Send { actor_id, request_id, cause })?;
        if delivered == 0 {
            return Err(PublishRenderError::NoLearner { actor_id, request_id });
        }
        if let Err(e) = self.learner_notifier.notify_with_custom_event_id(event::RENDER) {
            tracing::warn!(actor_id, error = ?e, "animation sent but the learner's wake-up failed");
        }
        Ok(())
    }
}
