//! The run's seven services, one builder function each. Every process builds
//! them through these functions, so the settings are the same everywhere
//! (iceoryx2 lets the first creator fix them and checks openers only
//! against what they set). Each service also carries the protocol as
//! attributes; a process whose protocol differs is refused on open with a
//! [`ServiceOpenError::ForeignProtocol`] that names both.
//!
//! | service          | pattern        | payload                          | writers → readers   |
//! |------------------|----------------|----------------------------------|---------------------|
//! | `batches`        | publish-subscribe | `[Transition]` + `BatchHeader` | actors → learner    |
//! | `learner_wakeup` | event          | [`event::BATCH`], [`event::PEER_JOINED`], [`event::PEER_DEAD`] | actors → learner |
//! | `weights`        | publish-subscribe | `[f32]` + `WeightsHeader`     | learner → actors (history 1) |
//! | `control`        | publish-subscribe | `ControlMessage`              | learner → actors (history 1) |
//! | `actor_wakeup`   | event          | [`event::WEIGHTS`], [`event::CONTROL`], [`event::PEER_DEAD`] | learner → actors |
//! | `eval_results`   | publish-subscribe | `EvalResult`                  | actors → learner ([`event::EVAL_RESULT`] wakes it) |
//! | `renders`        | publish-subscribe | `[u8]` (a GIF) + `RenderHeader` | actors → learner ([`event::RENDER`] wakes it) |
//!
//! Every limit leaves room for this host's tunnel (`grasp-tunnel`), which
//! holds one publisher and one subscriber (or one notifier and one listener)
//! on each service, on two nodes: [`TUNNEL_PORTS`], [`TUNNEL_NODES`]; and
//! on each event service one more listener, its wake-up
//! ([`TUNNEL_WAKE_LISTENERS`]).

use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeSet, AttributeVerifier};
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe};

use crate::config::{Config, ObservationPreset, TransportConfig};

use super::error::ServiceOpenError;
use super::fingerprint::protocol_fingerprint;
use super::messages::{BatchHeader, ControlMessage, EvalResult, RenderHeader, Transition, WeightsHeader};
use super::validate::BatchRules;

/// The run's seven services, as every port of the run holds them: opened
/// together by [`RunServices::open`], with the settings of the builder
/// functions below. They must outlive the ports made from them and be
/// dropped before the node they were opened on.
#[derive(Debug)]
pub struct RunServices {
    /// `batches` ([`batch_service`]).
    pub batches: BatchService,
    /// `weights` ([`weights_service`]).
    pub weights: WeightsService,
    /// `control` ([`control_service`]).
    pub control: ControlService,
    /// `learner_wakeup` ([`learner_wakeup_service`]).
    pub learner_wakeup: EventService,
    /// `actor_wakeup` ([`actor_wakeup_service`]).
    pub actor_wakeup: EventService,
    /// `eval_results` ([`eval_result_service`]).
    pub eval_results: EvalResultService,
    /// `renders` ([`render_service`]).
    pub renders: RenderService,
}

impl RunServices {
    /// Opens (or creates) all seven services of the run on `node`.
    pub fn open(node: &Node<ipc::Service>, contract: &Contract) -> Result<Self, ServiceOpenError> {
        Ok(Self {
            batches: batch_service(node, contract)?,
            weights: weights_service(node, contract)?,
            control: control_service(node, contract)?,
            learner_wakeup: learner_wakeup_service(node, contract)?,
            actor_wakeup: actor_wakeup_service(node, contract)?,
            eval_results: eval_result_service(node, contract)?,
            renders: render_service(node, contract)?,
        })
    }
}

/// The batches service (actors publish, the learner subscribes).
pub type BatchService = publish_subscribe::PortFactory<ipc::Service, [Transition], BatchHeader>;
/// The weights service (the learner publishes, actors subscribe).
pub type WeightsService = publish_subscribe::PortFactory<ipc::Service, [f32], WeightsHeader>;
/// The control service (the learner publishes, actors subscribe).
pub type ControlService = publish_subscribe::PortFactory<ipc::Service, ControlMessage, ()>;
/// The evaluation results service (actors publish, the learner subscribes).
pub type EvalResultService = publish_subscribe::PortFactory<ipc::Service, EvalResult, ()>;
/// The renders service (actors publish GIFs, the learner subscribes).
pub type RenderService = publish_subscribe::PortFactory<ipc::Service, [u8], RenderHeader>;
/// An event service (wake-ups).
pub type EventService = event_factory::PortFactory<ipc::Service>;

/// Service names (inside the run's prefix).
pub mod name {
    /// Trajectory batches.
    pub const BATCHES: &str = "grasp/batches";
    /// Wakes the learner.
    pub const LEARNER_WAKEUP: &str = "grasp/learner_wakeup";
    /// Weights.
    pub const WEIGHTS: &str = "grasp/weights";
    /// Control messages.
    pub const CONTROL: &str = "grasp/control";
    /// Wakes the actors.
    pub const ACTOR_WAKEUP: &str = "grasp/actor_wakeup";
    /// Evaluation results.
    pub const EVAL_RESULTS: &str = "grasp/eval_results";
    /// Rendered animations.
    pub const RENDERS: &str = "grasp/renders";
    /// Every service of a run ([`super::RunServices::open`] opens them all;
    /// a host's tunnel carries exactly these).
    pub const ALL: [&str; 7] = [BATCHES, LEARNER_WAKEUP, WEIGHTS, CONTROL, ACTOR_WAKEUP, EVAL_RESULTS, RENDERS];
}

/// Event ids on the wake-up services.
pub mod event {
    use iceoryx2::port::event_id::EventId;

    /// A batch was published.
    pub const BATCH: EventId = EventId::new(1);
    /// Weights were published.
    pub const WEIGHTS: EventId = EventId::new(2);
    /// A control message was published.
    pub const CONTROL: EventId = EventId::new(3);
    /// A notifier's process died and was cleaned up.
    pub const PEER_DEAD: EventId = EventId::new(4);
    /// A notifier was created: a process joined (the learner then serves
    /// the newest weights to it at once).
    pub const PEER_JOINED: EventId = EventId::new(5);
    /// An evaluation result was published.
    pub const EVAL_RESULT: EventId = EventId::new(6);
    /// A rendered animation was published.
    pub const RENDER: EventId = EventId::new(7);
    /// The largest id in use.
    pub const MAX: usize = 7;
}

/// Ports of each kind a host's tunnel holds on every service (it forwards
/// what local writers send and writes what remote ones sent).
pub const TUNNEL_PORTS: usize = 1;
/// Listeners a tunnel holds on each event service besides [`TUNNEL_PORTS`]:
/// the wake-up of its bridge, which carries a send across as soon as it
/// is notified.
pub const TUNNEL_WAKE_LISTENERS: usize = 1;
/// Nodes a tunnel opens every service on: its own (which opens the services
/// with the run's attributes first) and iceoryx2's tunnel's.
pub const TUNNEL_NODES: usize = 2;

/// What every process of a run must agree on, derived from the config.
#[derive(Debug, Clone, PartialEq)]
pub struct Contract {
    /// [`protocol_fingerprint`] for the preset.
    pub fingerprint: u64,
    /// The observation preset.
    pub preset: ObservationPreset,
    /// Its dimension.
    pub observation_dim: usize,
    /// The `[transport]` section.
    pub transport: TransportConfig,
}

impl Contract {
    /// The contract of `config`.
    pub fn new(config: &Config) -> Self {
        let preset = config.observation.preset;
        Self {
            fingerprint: protocol_fingerprint(preset),
            preset,
            observation_dim: preset.dim(),
            transport: config.transport.clone(),
        }
    }

    /// What every batch of the run must satisfy (the learner checks each
    /// on arrival against these).
    pub fn batch_rules(&self) -> BatchRules {
        let t = &self.transport;
        BatchRules {
            fingerprint: self.fingerprint,
            observation_dim: self.observation_dim,
            transitions_per_batch: t.transitions_per_batch as usize,
            max_actors: t.max_actors,
            max_abs_action: t.max_abs_action as f32,
            reject_older_than_versions: t.reject_older_than_versions,
        }
    }

    /// Nodes allowed on each service (a tunnel's included).
    fn max_nodes(&self) -> usize {
        (self.transport.max_actors + self.transport.max_other_nodes) as usize + TUNNEL_NODES
    }

    /// Writers (or readers) of the actors' side: every actor, and the
    /// tunnel, which writes what remote actors sent.
    fn max_actors(&self) -> usize {
        self.transport.max_actors as usize + TUNNEL_PORTS
    }

    /// Control messages each actor's queue holds: one addressed to every
    /// actor (a burst of `max_actors` from one request) plus `control_queue`.
    pub fn control_buffer(&self) -> usize {
        self.max_actors() + self.transport.control_queue as usize
    }

    /// Ports of the other processes (learner, launcher) and the tunnel.
    fn max_other(&self) -> usize {
        self.transport.max_other_nodes as usize + TUNNEL_PORTS
    }

    /// A port that only the learner holds, and the tunnel.
    fn learner_only(&self) -> usize {
        1 + TUNNEL_PORTS
    }

    /// The attributes every service carries, as (key, value).
    pub fn attributes(&self) -> Vec<(&'static str, String)> {
        vec![
            ("grasp.fingerprint", format!("{:016x}", self.fingerprint)),
            ("grasp.observation_preset", self.preset.name().to_owned()),
            ("grasp.observation_dim", self.observation_dim.to_string()),
            ("grasp.transitions_per_batch", self.transport.transitions_per_batch.to_string()),
            ("grasp.max_weights", self.transport.max_weights.to_string()),
        ]
    }

    fn verifier(&self) -> AttributeVerifier {
        let mut verifier = AttributeVerifier::new();
        for (key, value) in self.attributes() {
            let key = key.try_into().expect("attribute keys are short constants");
            let value = value.as_str().try_into().expect("attribute values are short");
            verifier = verifier.require(&key, &value).expect("five attributes are below iceoryx2's limit of eight");
        }
        verifier
    }

    fn describe(&self) -> String {
        describe(self.attributes().into_iter().map(|(k, v)| (k.to_owned(), v)))
    }
}

fn describe(pairs: impl Iterator<Item = (String, String)>) -> String {
    pairs.map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", ")
}

fn describe_set(set: &AttributeSet) -> String {
    let mut pairs = Vec::new();
    for key in [
        "grasp.fingerprint",
        "grasp.observation_preset",
        "grasp.observation_dim",
        "grasp.transitions_per_batch",
        "grasp.max_weights",
    ] {
        let Ok(k) = key.try_into() else { continue };
        let value = set.key_value(&k, 0).map(|v| v.to_string()).unwrap_or_else(|| "(missing)".into());
        pairs.push((key.to_owned(), value));
    }
    describe(pairs.into_iter())
}

fn service_name(name: &'static str) -> ServiceName {
    name.try_into().expect("service names are valid constants")
}

/// Maps a publish-subscribe open-or-create failure; on a protocol mismatch
/// `theirs` reads the existing service's attributes.
fn pubsub_error(
    service: &'static str,
    contract: &Contract,
    cause: PublishSubscribeOpenOrCreateError,
    theirs: impl FnOnce() -> Option<String>,
) -> ServiceOpenError {
    use PublishSubscribeOpenError as O;
    match cause {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(O::IncompatibleAttributes) => {
            ServiceOpenError::ForeignProtocol {
                service,
                ours: contract.describe(),
                theirs: theirs().unwrap_or_else(|| "unreadable".into()),
            }
        }
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(O::IncompatibleTypes) => {
            ServiceOpenError::ForeignLayout { service, ours: contract.describe() }
        }
        cause => ServiceOpenError::PublishSubscribe { service, cause },
    }
}

fn event_error(
    service: &'static str,
    contract: &Contract,
    cause: EventOpenOrCreateError,
    theirs: impl FnOnce() -> Option<String>,
) -> ServiceOpenError {
    match cause {
        EventOpenOrCreateError::EventOpenError(EventOpenError::IncompatibleAttributes) => {
            ServiceOpenError::ForeignProtocol {
                service,
                ours: contract.describe(),
                theirs: theirs().unwrap_or_else(|| "unreadable".into()),
            }
        }
        cause => ServiceOpenError::Event { service, cause },
    }
}

/// `batches`: at most `max_actors` publishers, one learner (and the host's
/// tunnel on each side); each actor may
/// queue `batch_queue_per_actor` batches; nothing is dropped on overflow
/// (the publisher waits, see [`super::ActorPort`]); no history.
pub fn batch_service(node: &Node<ipc::Service>, contract: &Contract) -> Result<BatchService, ServiceOpenError> {
    let t = &contract.transport;
    let builder = || {
        node.service_builder(&service_name(name::BATCHES))
            .publish_subscribe::<[Transition]>()
            .user_header::<BatchHeader>()
            .max_publishers(contract.max_actors())
            .max_subscribers(contract.learner_only())
            .max_nodes(contract.max_nodes())
            .subscriber_max_buffer_size(t.batch_queue_per_actor as usize)
            .subscriber_max_borrowed_samples(t.learner_max_held_batches as usize)
            .history_size(0)
            .enable_safe_overflow(false)
    };
    builder().open_or_create_with_attributes(&contract.verifier()).map_err(|cause| {
        pubsub_error(name::BATCHES, contract, cause, || builder().open().ok().map(|s| describe_set(s.attributes())))
    })
}

/// `weights`: one learner publishes, up to `max_actors + max_other_nodes`
/// subscribe; history 1 and a buffer of 1 with overflow, so a late or
/// restarted actor gets the newest weights at once and nobody gets old ones.
pub fn weights_service(node: &Node<ipc::Service>, contract: &Contract) -> Result<WeightsService, ServiceOpenError> {
    let builder = || {
        node.service_builder(&service_name(name::WEIGHTS))
            .publish_subscribe::<[f32]>()
            .user_header::<WeightsHeader>()
            .max_publishers(contract.learner_only())
            .max_subscribers(contract.max_nodes())
            .max_nodes(contract.max_nodes())
            .subscriber_max_buffer_size(1)
            .subscriber_max_borrowed_samples(3)
            .history_size(1)
            .enable_safe_overflow(true)
    };
    builder().open_or_create_with_attributes(&contract.verifier()).map_err(|cause| {
        pubsub_error(name::WEIGHTS, contract, cause, || builder().open().ok().map(|s| describe_set(s.attributes())))
    })
}

/// `control`: up to `max_other_nodes` publishers (the learner, a launcher),
/// every actor subscribes; history 1 (a late actor still sees a stop),
/// oldest dropped when full. Every subscriber gets every message, also
/// those addressed to other actors, so a request the learner sends to each
/// actor in turn is a burst of `max_actors` messages in every queue: each
/// queue holds such a burst plus `control_queue` ([`Contract::control_buffer`]),
/// or an actor that reads after the burst would find its own message
/// dropped and wait `training.collect_retry_s` for a retry.
pub fn control_service(node: &Node<ipc::Service>, contract: &Contract) -> Result<ControlService, ServiceOpenError> {
    let builder = || {
        node.service_builder(&service_name(name::CONTROL))
            .publish_subscribe::<ControlMessage>()
            .max_publishers(contract.max_other())
            .max_subscribers(contract.max_nodes())
            .max_nodes(contract.max_nodes())
            .subscriber_max_buffer_size(contract.control_buffer())
            .subscriber_max_borrowed_samples(1)
            .history_size(1)
            .enable_safe_overflow(true)
    };
    builder().open_or_create_with_attributes(&contract.verifier()).map_err(|cause| {
        pubsub_error(name::CONTROL, contract, cause, || builder().open().ok().map(|s| describe_set(s.attributes())))
    })
}

/// `eval_results`: every actor may publish, the learner subscribes; each
/// actor may have `control_queue` results queued; nothing is dropped on
/// overflow (the actor waits); no history.
pub fn eval_result_service(
    node: &Node<ipc::Service>,
    contract: &Contract,
) -> Result<EvalResultService, ServiceOpenError> {
    let builder = || {
        node.service_builder(&service_name(name::EVAL_RESULTS))
            .publish_subscribe::<EvalResult>()
            .max_publishers(contract.max_actors())
            .max_subscribers(contract.max_other())
            .max_nodes(contract.max_nodes())
            .subscriber_max_buffer_size(contract.max_actors() * contract.transport.control_queue as usize)
            .subscriber_max_borrowed_samples(1)
            .history_size(0)
            .enable_safe_overflow(false)
    };
    builder().open_or_create_with_attributes(&contract.verifier()).map_err(|cause| {
        pubsub_error(name::EVAL_RESULTS, contract, cause, || {
            builder().open().ok().map(|s| describe_set(s.attributes()))
        })
    })
}

/// `renders`: every actor may publish, the learner subscribes; one GIF of
/// at most `transport.max_render_bytes` queued per actor and nothing dropped
/// on overflow (the actor's send fails instead, see
/// [`super::ActorPort::publish_render`]); no history. Each actor's publisher
/// holds its few samples of `max_render_bytes` in shared memory from the
/// start (pages are only committed once written).
pub fn render_service(node: &Node<ipc::Service>, contract: &Contract) -> Result<RenderService, ServiceOpenError> {
    let builder = || {
        node.service_builder(&service_name(name::RENDERS))
            .publish_subscribe::<[u8]>()
            .user_header::<RenderHeader>()
            .max_publishers(contract.max_actors())
            .max_subscribers(contract.learner_only())
            .max_nodes(contract.max_nodes())
            .subscriber_max_buffer_size(1)
            .subscriber_max_borrowed_samples(1)
            .history_size(0)
            .enable_safe_overflow(false)
    };
    builder().open_or_create_with_attributes(&contract.verifier()).map_err(|cause| {
        pubsub_error(name::RENDERS, contract, cause, || builder().open().ok().map(|s| describe_set(s.attributes())))
    })
}

fn event_service(
    node: &Node<ipc::Service>,
    contract: &Contract,
    name: &'static str,
    max_notifiers: usize,
    max_listeners: usize,
) -> Result<EventService, ServiceOpenError> {
    let builder = || {
        node.service_builder(&service_name(name))
            .event()
            .max_notifiers(max_notifiers)
            .max_listeners(max_listeners)
            .max_nodes(contract.max_nodes())
            .event_id_max_value(event::MAX)
            .notifier_dead_event(event::PEER_DEAD)
            .notifier_created_event(event::PEER_JOINED)
            .disable_notifier_dropped_event()
    };
    builder().open_or_create_with_attributes(&contract.verifier()).map_err(|cause| {
        event_error(name, contract, cause, || builder().open().ok().map(|s| describe_set(s.attributes())))
    })
}

/// `learner_wakeup`: every actor notifies [`event::BATCH`] after a batch;
/// the learner listens. [`event::PEER_DEAD`] comes when a dead actor is cleaned.
pub fn learner_wakeup_service(
    node: &Node<ipc::Service>,
    contract: &Contract,
) -> Result<EventService, ServiceOpenError> {
    let listeners = contract.max_other() + TUNNEL_WAKE_LISTENERS;
    event_service(node, contract, name::LEARNER_WAKEUP, contract.max_nodes(), listeners)
}

/// `actor_wakeup`: the learner notifies [`event::WEIGHTS`] and
/// [`event::CONTROL`]; every actor listens.
pub fn actor_wakeup_service(node: &Node<ipc::Service>, contract: &Contract) -> Result<EventService, ServiceOpenError> {
    let listeners = contract.max_nodes() + TUNNEL_WAKE_LISTENERS;
    event_service(node, contract, name::ACTOR_WAKEUP, contract.max_other(), listeners)
}
