//! The final animation: one live actor draws episodes of the deterministic
//! policy as a GIF (`plots/final.gif`); every actor is asked once that one
//! is gone or silent.

use std::time::{Duration, Instant};

use grasp_protocol::evaluation::EvaluationRequest;
use grasp_protocol::transport::ControlMessage;

use super::IpcSource;
use crate::rollout::SourceError;

/// An animation an actor drew and sent ([`IpcSource::render`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenderedAnimation {
    /// The GIF file's bytes.
    pub gif: Vec<u8>,
    /// Frames in it.
    pub frames: u32,
    /// The actor that drew it.
    pub actor_id: u32,
    /// The weights version it drew.
    pub policy_version: u64,
}

impl IpcSource {
    /// Asks for `request`'s episodes drawn as one animation with the
    /// current weights' deterministic policy: from one live actor, then from
    /// every actor once that one is gone, or silent for
    /// `training.collect_retry_s` while other actors live. Returns the first animation that answers
    /// the request, or `None` if none arrived within `timeout`; an error on
    /// SIGINT/SIGTERM or a transport failure.
    pub fn render(
        &mut self,
        request: &EvaluationRequest,
        timeout: Duration,
    ) -> Result<Option<RenderedAnimation>, SourceError> {
        let version = self.current()?;
        let every = ControlMessage::EVERY_ACTOR;
        let id = self.next_request_id;
        self.next_request_id += 1;
        let deadline = Instant::now() + timeout;
        let retry_after = Duration::from_secs_f64(self.config.training.collect_retry_s);
        let mut asked = self.live_actors(true).first().copied().unwrap_or(every);
        let send_error = |s: &Self, e| s.error(format!("cannot send the render request: {e}"));
        self.port.send_render(asked, id, version, request).map_err(|e| send_error(self, e))?;
        let mut sent = Instant::now();
        loop {
            while let Some(r) =
                self.port.receive_render().map_err(|e| self.error(format!("receiving an animation failed: {e}")))?
            {
                let h = *r.header();
                if h.request_id != id {
                    tracing::debug!(
                        request_id = h.request_id,
                        actor_id = h.actor_id,
                        "an animation for an older request"
                    );
                    continue;
                }
                return Ok(Some(RenderedAnimation {
                    gif: r.gif().to_vec(),
                    frames: h.frames,
                    actor_id: h.actor_id,
                    policy_version: h.policy_version,
                }));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            // A busy actor is silent too: others are asked after the retry
            // time only if there are others; a dead one's request goes at once.
            let live = self.live_actors(false);
            let gone = !live.contains(&asked);
            let others = live.iter().any(|a| *a != asked);
            if asked != every && (gone || (others && sent.elapsed() > retry_after)) {
                tracing::warn!(actor_id = asked, gone, "no animation from the actor asked; asking every actor");
                asked = every;
                self.port.send_render(asked, id, version, request).map_err(|e| send_error(self, e))?;
                sent = Instant::now();
            }
            // Batches that arrive meanwhile (lag > 0) wait in `pending`.
            self.drain_batches()?;
            self.drop_late_eval_results()?;
            self.wait_at_most(deadline - now)?;
        }
    }
}
