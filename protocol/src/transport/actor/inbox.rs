//! What reaches an actor: the newest weights (checked, held zero-copy) and
//! the control messages addressed to it (checked, decoded).

use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use super::ActorPort;
use crate::evaluation::EvaluationRequest;
use crate::transport::error::ReceiveMessageError;
use crate::transport::messages::{ControlKind, NormaliserStats, WeightsHeader};
use crate::transport::services::name;
use crate::transport::validate::{check_weights, RejectKind};

/// A control message for this actor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// End the run: finish, drop the port, exit 0.
    Stop,
    /// Run evaluation episodes with the deterministic policy and answer
    /// with [`ActorPort::publish_eval_result`].
    Evaluate {
        /// Id the answer carries.
        request_id: u64,
        /// The weights version to evaluate.
        policy_version: u64,
        /// Which episodes: a range of a seed set.
        request: EvaluationRequest,
    },
    /// Collect `batches` batches with the weights `policy_version`, then
    /// wait for newer weights (`u64::MAX`: without end); replaces any
    /// earlier quota.
    Collect {
        /// The weights version the batches must come from.
        policy_version: u64,
        /// How many batches.
        batches: u64,
    },
    /// Draw episodes with the deterministic policy as one animated GIF and
    /// send it with [`ActorPort::publish_render`].
    Render {
        /// Id the answer carries.
        request_id: u64,
        /// The weights version to draw.
        policy_version: u64,
        /// Which episodes: a range of a seed set.
        request: EvaluationRequest,
    },
    /// A kind this build does not know (a newer learner); ignore it.
    Unknown {
        /// The wire value.
        kind: u32,
    },
}

/// Weights as received: held zero-copy in shared memory until dropped.
/// At most two may be held at once; copy them into the policy and drop.
#[derive(Debug)]
pub struct ReceivedWeights {
    sample: Sample<ipc::Service, [f32], WeightsHeader>,
}

impl ReceivedWeights {
    /// The header.
    pub fn header(&self) -> &WeightsHeader {
        self.sample.user_header()
    }

    /// The weights version.
    pub fn policy_version(&self) -> u64 {
        self.header().policy_version
    }

    /// The weight-layout fingerprint; compare it with the policy's own
    /// before loading the weights.
    pub fn weight_layout(&self) -> u64 {
        self.header().weight_layout
    }

    /// The observation normaliser that goes with the weights.
    pub fn normaliser(&self) -> &NormaliserStats {
        &self.header().normaliser
    }

    /// The flat weights.
    pub fn weights(&self) -> &[f32] {
        self.sample.payload()
    }
}

impl ActorPort {
    /// The newest weights that arrived since the last call, if any,
    /// validated (fingerprint, sizes, finite numbers); rejected ones are
    /// logged and counted. Non-blocking.
    pub fn latest_weights(&mut self) -> Result<Option<ReceivedWeights>, ReceiveMessageError> {
        let mut newest = None;
        loop {
            let sample = self.weights.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::WEIGHTS,
                limit_hint: "two ReceivedWeights",
                cause,
            })?;
            let Some(sample) = sample else { break };
            let c = &self.contract;
            match check_weights(
                sample.user_header(),
                sample.payload(),
                c.fingerprint,
                c.observation_dim,
                c.transport.max_weights,
            ) {
                Ok(()) => {
                    self.stats.weights_received += 1;
                    newest = Some(ReceivedWeights { sample });
                }
                Err(reject) => {
                    tracing::warn!(actor_id = self.actor_id, %reject, "rejected weights");
                    self.stats.rejected.add(reject.kind);
                }
            }
        }
        Ok(newest)
    }

    /// The next control message for this actor, if any. Non-blocking.
    pub fn poll_control(&mut self) -> Result<Option<Control>, ReceiveMessageError> {
        loop {
            let sample = self.control.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::CONTROL,
                limit_hint: "one control sample",
                cause,
            })?;
            let Some(sample) = sample else { return Ok(None) };
            let m = *sample.payload();
            if m.fingerprint != self.contract.fingerprint {
                tracing::warn!(
                    actor_id = self.actor_id,
                    fingerprint = m.fingerprint,
                    "rejected a foreign control message"
                );
                self.stats.rejected.add(RejectKind::Fingerprint);
                continue;
            }
            if !m.is_for(self.actor_id) {
                continue;
            }
            return Ok(Some(match ControlKind::from_wire(m.kind) {
                Some(ControlKind::Stop) => {
                    // Actors of this host that join later learn it from the mark.
                    if let Err(e) = self.end_mark.set() {
                        tracing::debug!(actor_id = self.actor_id, error = %e, "cannot mark the run as ended");
                    }
                    Control::Stop
                }
                Some(kind @ (ControlKind::Evaluate | ControlKind::Render)) => {
                    let Some(seeds) = m.seed_set() else {
                        tracing::warn!(
                            actor_id = self.actor_id,
                            ?kind,
                            seed_purpose = m.seed_purpose,
                            "rejected a request of unknown seed purpose"
                        );
                        self.stats.rejected.add(RejectKind::Malformed);
                        continue;
                    };
                    let Some(scene) = m.evaluation_scene() else {
                        tracing::warn!(
                            actor_id = self.actor_id,
                            ?kind,
                            scene = m.scene,
                            end_effector_friction = m.end_effector_friction,
                            "rejected a request of unknown scene or an invalid friction"
                        );
                        self.stats.rejected.add(RejectKind::Malformed);
                        continue;
                    };
                    let request = EvaluationRequest { seeds, first_episode: m.first_episode, episodes: m.count, scene };
                    let (request_id, policy_version) = (m.request_id, m.policy_version);
                    if kind == ControlKind::Render {
                        Control::Render { request_id, policy_version, request }
                    } else {
                        Control::Evaluate { request_id, policy_version, request }
                    }
                }
                Some(ControlKind::Collect) => Control::Collect { policy_version: m.policy_version, batches: m.count },
                None => {
                    tracing::warn!(
                        actor_id = self.actor_id,
                        kind = m.kind,
                        "ignoring a control message of unknown kind"
                    );
                    Control::Unknown { kind: m.kind }
                }
            }));
        }
    }
}
