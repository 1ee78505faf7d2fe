//! What the learner sends: weights (copied in and checked in one pass) and
//! control messages (stop, collect, evaluate, render), each followed by the
//! actors' wake-up.

use super::LearnerPort;
use crate::evaluation::EvaluationRequest;
use crate::transport::clock::monotonic_ns;
use crate::transport::error::{PublishWeightsError, SendControlError};
use crate::transport::messages::{ControlKind, ControlMessage, NormaliserStats, WeightsHeader};
use crate::transport::services::event;
use crate::transport::validate::copy_finite;

impl LearnerPort {
    /// Publishes weights `version` (strictly increasing) with their layout
    /// fingerprint and normaliser; every actor, also one that connects
    /// later, gets them. Batches are then checked against this version.
    /// Weights with a NaN or infinity are refused
    /// ([`PublishWeightsError::NotFinite`]).
    pub fn publish_weights(
        &mut self,
        version: u64,
        weight_layout: u64,
        normaliser: &NormaliserStats,
        weights: &[f32],
    ) -> Result<(), PublishWeightsError> {
        let count = weights.len();
        let max = self.contract.transport.max_weights;
        if count as u64 > max {
            return Err(PublishWeightsError::TooMany { count, max });
        }
        if let Some(last) = self.current_version.filter(|last| version <= *last) {
            return Err(PublishWeightsError::VersionNotNewer { version, last });
        }
        // Actors that get these weights may publish at once: be connected.
        self.connect_publishers();
        let loan_time_ns = monotonic_ns();
        let mut sample =
            self.weights.loan_slice_uninit(count).map_err(|cause| PublishWeightsError::Loan { count, cause })?;
        *sample.user_header_mut() = WeightsHeader {
            fingerprint: self.contract.fingerprint,
            policy_version: version,
            weight_layout,
            weight_count: count as u64,
            normaliser: *normaliser,
            loan_time_ns,
        };
        // One pass over the weights: copied in and checked together, once
        // here, so actors need not scan every weight again.
        let finite = copy_finite(sample.payload_mut(), weights);
        // SAFETY: `copy_finite` wrote every element (the loan has `weights.len()`).
        let sample = unsafe { sample.assume_init() };
        if !finite {
            return Err(PublishWeightsError::NotFinite { version });
        }
        sample.send().map_err(|cause| PublishWeightsError::Send { version, cause })?;
        self.current_version = Some(version);
        self.notify_actors(event::WEIGHTS);
        Ok(())
    }

    /// Tells every actor to stop, also actors that connect later: those
    /// that connect while this port lives get it from the control
    /// service's history, those that connect after it is gone find the
    /// run's end mark ([`RunEndMark`](crate::transport::namespace::RunEndMark)).
    pub fn send_stop(&mut self) -> Result<(), SendControlError> {
        if let Err(e) = self.end_mark.set() {
            tracing::warn!(path = %self.end_mark.path().display(), error = %e, "cannot mark the run as ended; actors that join later wait for a learner");
        }
        self.send_control(ControlMessage {
            kind: ControlKind::Stop.wire(),
            actor_id: ControlMessage::EVERY_ACTOR,
            ..Default::default()
        })
    }

    /// Asks actor `actor_id` ([`ControlMessage::EVERY_ACTOR`]: every actor)
    /// to collect `batches` batches with the weights `policy_version`
    /// (`u64::MAX`: without end), replacing its earlier quota.
    pub fn send_collect(&mut self, actor_id: u32, policy_version: u64, batches: u64) -> Result<(), SendControlError> {
        self.send_control(ControlMessage {
            kind: ControlKind::Collect.wire(),
            actor_id,
            policy_version,
            count: batches,
            ..Default::default()
        })
    }

    /// Asks actor `actor_id` to run `request`'s evaluation episodes with
    /// the deterministic policy of `policy_version`; it answers with an
    /// [`EvalResult`] carrying `request_id`
    /// ([`receive_eval_result`](Self::receive_eval_result)).
    pub fn send_evaluate(
        &mut self,
        actor_id: u32,
        request_id: u64,
        policy_version: u64,
        request: &EvaluationRequest,
    ) -> Result<(), SendControlError> {
        self.send_control(episodes_request(ControlKind::Evaluate, actor_id, request_id, policy_version, request))
    }

    /// Asks actor `actor_id` ([`ControlMessage::EVERY_ACTOR`]: every actor)
    /// to draw `request`'s episodes with the deterministic policy of
    /// `policy_version` as one animated GIF; it answers on `renders` with a
    /// [`RenderHeader`] carrying `request_id` ([`receive_render`](Self::receive_render)).
    pub fn send_render(
        &mut self,
        actor_id: u32,
        request_id: u64,
        policy_version: u64,
        request: &EvaluationRequest,
    ) -> Result<(), SendControlError> {
        self.send_control(episodes_request(ControlKind::Render, actor_id, request_id, policy_version, request))
    }

    /// Sends a control message; its `fingerprint` and `sequence` are filled in.
    pub fn send_control(&mut self, mut message: ControlMessage) -> Result<(), SendControlError> {
        self.control_sequence += 1;
        message.fingerprint = self.contract.fingerprint;
        message.sequence = self.control_sequence;
        self.control.send_copy(message).map_err(|cause| SendControlError::Send { kind: message.kind, cause })?;
        self.notify_actors(event::CONTROL);
        Ok(())
    }

    pub(super) fn notify_actors(&self, id: iceoryx2::port::event_id::EventId) {
        if let Err(e) = self.actor_notifier.notify_with_custom_event_id(id) {
            tracing::warn!(error = ?e, "waking the actors failed");
        }
    }
}

/// A request of `kind` (an evaluation or a render) for `request`'s
/// episodes with the weights `policy_version`, to actor `actor_id`,
/// answered under `request_id`.
fn episodes_request(
    kind: ControlKind,
    actor_id: u32,
    request_id: u64,
    policy_version: u64,
    request: &EvaluationRequest,
) -> ControlMessage {
    let mut message = ControlMessage {
        kind: kind.wire(),
        actor_id,
        policy_version,
        count: request.episodes,
        request_id,
        first_episode: request.first_episode,
        seed_base: request.seeds.base_seed,
        seed_stream: request.seeds.stream,
        seed_purpose: request.seeds.purpose.wire(),
        ..Default::default()
    };
    message.set_evaluation_scene(request.scene);
    message
}
