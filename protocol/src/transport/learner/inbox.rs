//! What reaches the learner: batches (checked, sequence numbers tracked
//! per actor port, held zero-copy), evaluation results and animations.

use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use super::{ActorTrack, LearnerPort};
use crate::transport::clock::{monotonic_ns, realtime_ns};
use crate::transport::error::ReceiveMessageError;
use crate::transport::messages::{BatchHeader, EvalResult, RenderHeader, Transition};
use crate::transport::services::name;
use crate::transport::validate::{check_batch, check_render, Reject, RejectKind};

/// A batch that passed every check, held zero-copy in shared memory until
/// dropped (at most `transport.learner_max_held_batches` at once).
#[derive(Debug)]
pub struct ReceivedBatch {
    sample: Sample<ipc::Service, [Transition], BatchHeader>,
}

impl ReceivedBatch {
    /// The header.
    pub fn header(&self) -> &BatchHeader {
        self.sample.user_header()
    }

    /// The transitions in use (`header().transitions` of them).
    pub fn transitions(&self) -> &[Transition] {
        &self.sample.payload()[..self.header().transitions as usize]
    }

    /// The sending actor port ([`BatchHeader::port_id`], hex): unique per
    /// actor process, also through a tunnel, so (port id,
    /// [`BatchHeader::sequence`]) names a batch across actor restarts (a
    /// restarted actor starts its sequence over).
    pub fn port_id(&self) -> String {
        format!("{:016x}", self.header().port_id)
    }

    /// Milliseconds from the actor's send to now ([`BatchHeader::send_time_ns`]).
    pub fn latency_ms(&self) -> f64 {
        realtime_ns().saturating_sub(self.header().send_time_ns) as f64 / 1e6
    }

    /// The actor's host (checked on arrival).
    pub fn host(&self) -> &str {
        self.header().host.as_str()
    }

    /// Nanoseconds since the actor loaned the batch (same-host monotonic clock).
    pub fn age_ns(&self) -> u64 {
        monotonic_ns().saturating_sub(self.header().loan_time_ns)
    }
}

/// An animation as received, checked ([`check_render`]): held zero-copy in
/// shared memory until dropped (one at a time).
#[derive(Debug)]
pub struct ReceivedRender {
    sample: Sample<ipc::Service, [u8], RenderHeader>,
}

impl ReceivedRender {
    /// The header: request id, weights version, byte count, frames, actor.
    pub fn header(&self) -> &RenderHeader {
        self.sample.user_header()
    }

    /// The GIF file's bytes.
    pub fn gif(&self) -> &[u8] {
        self.sample.payload()
    }
}

impl LearnerPort {
    /// The next batch that passes every check, if any; rejected ones are
    /// logged with their reason and counted in [`stats`](Self::stats).
    /// Non-blocking.
    pub fn receive(&mut self) -> Result<Option<ReceivedBatch>, ReceiveMessageError> {
        loop {
            let sample = self.batches.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::BATCHES,
                limit_hint: "transport.learner_max_held_batches",
                cause,
            })?;
            let Some(sample) = sample else {
                // All taken: now the wake-ups (joins), off the path from an
                // actor's notify to the learner holding its batch.
                self.handle_events();
                return Ok(None);
            };
            match self.check(&sample) {
                Ok(()) => {
                    self.stats.accepted += 1;
                    return Ok(Some(ReceivedBatch { sample }));
                }
                Err(reject) => {
                    let h = sample.user_header();
                    tracing::warn!(
                        actor_id = h.actor_id,
                        sequence = h.sequence,
                        publisher = %sample.origin(),
                        %reject,
                        "rejected a batch"
                    );
                    self.stats.rejected.add(reject.kind);
                }
            }
        }
    }

    fn check(&mut self, sample: &Sample<ipc::Service, [Transition], BatchHeader>) -> Result<(), Reject> {
        let header = sample.user_header();
        check_batch(header, sample.payload(), &self.rules, self.current_version)?;
        self.track_sequence(header)
    }

    /// Sequence numbers per actor port: a repeat is rejected, a gap counted
    /// as lost; a new publisher for an actor id (a restart) starts over.
    fn track_sequence(&mut self, header: &BatchHeader) -> Result<(), Reject> {
        let origin = header.port_id;
        let track = self.actors.entry(header.actor_id).or_insert(ActorTrack { origin, next_sequence: 0 });
        if track.origin != origin {
            tracing::info!(actor_id = header.actor_id, host = %header.host, "actor restarted: a new port publishes under its id");
            self.stats.actor_restarts += 1;
            *track = ActorTrack { origin, next_sequence: 0 };
        }
        if header.sequence < track.next_sequence {
            return Err(Reject {
                kind: RejectKind::Duplicate,
                detail: format!("sequence {} again (expected {})", header.sequence, track.next_sequence),
            });
        }
        if header.sequence > track.next_sequence {
            let missing = header.sequence - track.next_sequence;
            tracing::warn!(actor_id = header.actor_id, missing, "batches missing from the sequence");
            self.stats.lost += missing;
        }
        track.next_sequence = header.sequence + 1;
        Ok(())
    }

    /// The next animation from any actor that passes [`check_render`], if
    /// one arrived; rejected ones are logged with their reason and counted
    /// in [`stats`](Self::stats). Drop it before the next call. Non-blocking.
    pub fn receive_render(&mut self) -> Result<Option<ReceivedRender>, ReceiveMessageError> {
        loop {
            let sample = self.renders.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::RENDERS,
                limit_hint: "one ReceivedRender",
                cause,
            })?;
            let Some(sample) = sample else { return Ok(None) };
            let t = &self.contract.transport;
            match check_render(
                sample.user_header(),
                sample.payload(),
                self.contract.fingerprint,
                t.max_actors,
                t.max_render_bytes,
            ) {
                Ok(()) => return Ok(Some(ReceivedRender { sample })),
                Err(reject) => {
                    let h = sample.user_header();
                    tracing::warn!(actor_id = h.actor_id, request_id = h.request_id, %reject, "rejected an animation");
                    self.stats.rejected.add(reject.kind);
                }
            }
        }
    }

    /// The next evaluation result from any actor, if one arrived. Results
    /// of another protocol are dropped and counted. Non-blocking.
    pub fn receive_eval_result(&mut self) -> Result<Option<EvalResult>, ReceiveMessageError> {
        loop {
            let sample = self.eval_results.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::EVAL_RESULTS,
                limit_hint: "one evaluation result",
                cause,
            })?;
            let Some(sample) = sample else { return Ok(None) };
            let r = *sample.payload();
            if r.fingerprint != self.contract.fingerprint {
                tracing::warn!(actor_id = r.actor_id, "rejected a foreign evaluation result");
                self.stats.rejected.add(RejectKind::Fingerprint);
                continue;
            }
            if !r.totals.is_consistent() || r.reserved != 0 {
                tracing::warn!(actor_id = r.actor_id, totals = ?r.totals, "rejected a malformed evaluation result");
                self.stats.rejected.add(RejectKind::Malformed);
                continue;
            }
            return Ok(Some(r));
        }
    }
}
