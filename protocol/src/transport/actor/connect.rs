//! Connecting an actor to its run: its node, the run's services opened
//! through [`RunServices::open`] (so every process agrees on their
//! settings), and its ports, made in the order that lets the learner serve
//! it weights only once its batches can reach the learner.

use std::time::Duration;

use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::BackpressureAction;
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::signal::SignalHandler;

use super::{ActorPort, ActorStats};
use crate::config::Config;
use crate::transport::cleanup::Cleaner;
use crate::transport::error::{ConnectError, PortCreateError};
use crate::transport::messages::HostName;
use crate::transport::namespace::{iceoryx2_config, RunEndMark};
use crate::transport::node::{actor_node_name, open_node};
use crate::transport::run_id::RunId;
use crate::transport::services::{event, name, Contract, RunServices};
use crate::transport::wait::WakeupListener;

/// How long a publish blocked on a full queue retries without sleeping,
/// and how long it sleeps between retries after that.
const BACKPRESSURE_SPIN: Duration = Duration::from_millis(1);

impl ActorPort {
    /// Connects actor `actor_id` (`0..transport.max_actors`) to run `run`.
    /// Fails with [`ServiceOpenError::ForeignProtocol`](super::ServiceOpenError)
    /// if the run's services were made by a process with another protocol.
    /// Its batches name this machine's host name ([`HostName::this_host`]).
    pub fn connect(config: &Config, run: &RunId, actor_id: u32) -> Result<Self, ConnectError> {
        let host = HostName::this_host().map_err(ConnectError::Host)?;
        Self::connect_on(config, run, actor_id, host)
    }

    /// [`connect`](Self::connect), naming `host` as the actor's host in its batches.
    pub fn connect_on(config: &Config, run: &RunId, actor_id: u32, host: HostName) -> Result<Self, ConnectError> {
        let contract = Contract::new(config);
        let t = &contract.transport;
        if u64::from(actor_id) >= t.max_actors {
            return Err(ConnectError::ActorId { actor_id, max_actors: t.max_actors });
        }
        let node = open_node(t, run, &actor_node_name(actor_id))?;
        let mut cleaner = Cleaner::new(iceoryx2_config(t, run), Duration::from_millis(t.cleanup_interval_ms));
        let service_err = |source| ConnectError::Service { run: run.to_string(), source };
        let port_err = |source| ConnectError::Port { run: run.to_string(), source };
        let services = RunServices::open(&node, &contract).map_err(service_err)?;

        let timeout = Duration::from_millis(t.batch_send_timeout_ms);
        let make_publisher = || {
            services
                .batches
                .publisher_builder()
                .initial_max_slice_len(t.transitions_per_batch as usize)
                .allocation_strategy(AllocationStrategy::Static)
                .max_loaned_samples(1)
                // Wait for room while the learner is busy, but not past the
                // timeout (a dead learner) nor past Ctrl-C. iceoryx2 calls
                // this in a loop: after the first millisecond each retry
                // sleeps one, so a queue that stays full (a learner busy
                // with an update, a host's tunnel gone until it is cleaned)
                // costs about 1 % of a core, not a spinning one.
                .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                    if info.elapsed_time < timeout && !SignalHandler::termination_requested() {
                        if info.elapsed_time >= BACKPRESSURE_SPIN {
                            std::thread::sleep(BACKPRESSURE_SPIN);
                        }
                        BackpressureAction::Retry
                    } else {
                        BackpressureAction::DiscardDataAndFail
                    }
                })
                .create()
        };
        // A crashed predecessor's publisher holds a slot until it is cleaned.
        let publisher = match make_publisher() {
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                cleaner.run_now();
                make_publisher()
            }
            other => other,
        }
        .map_err(|cause| port_err(PortCreateError::Publisher { service: name::BATCHES, cause }))?;
        let learner_notifier = services
            .learner_wakeup
            .notifier_builder()
            .default_event_id(event::BATCH)
            .create()
            .map_err(|cause| port_err(PortCreateError::Notifier { service: name::LEARNER_WAKEUP, cause }))?;
        // The publisher exists before anything can deliver weights to this
        // actor: the learner connects to an actor's publisher before it
        // serves it weights, so the first batches never meet an unconnected
        // subscriber (iceoryx2 drops those when the queue is full).
        let weights = services
            .weights
            .subscriber_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::WEIGHTS, cause }))?;
        let control = services
            .control
            .subscriber_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::CONTROL, cause }))?;
        let wakeup = services
            .actor_wakeup
            .listener_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Listener { service: name::ACTOR_WAKEUP, cause }))?;
        let wakeup = WakeupListener::new(wakeup, name::ACTOR_WAKEUP).map_err(port_err)?;
        let eval_results = services
            .eval_results
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::EVAL_RESULTS, cause }))?;
        let renders = services
            .renders
            .publisher_builder()
            .initial_max_slice_len(t.max_render_bytes as usize)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::RENDERS, cause }))?;
        // Now tell the learner to connect and serve the newest weights.
        if let Err(e) = learner_notifier.notify_with_custom_event_id(event::PEER_JOINED) {
            tracing::warn!(actor_id, error = ?e, "cannot tell the learner this actor joined");
        }
        let port_id = port_id_of(&publisher.id().to_string());
        let end_mark = RunEndMark::of(t, run);
        tracing::info!(
            run = %run,
            actor_id,
            %host,
            port_id = format_args!("{port_id:016x}"),
            fingerprint = format_args!("{:016x}", contract.fingerprint),
            "actor connected"
        );
        Ok(Self {
            actor_id,
            contract,
            run: run.clone(),
            publisher,
            learner_notifier,
            weights,
            control,
            wakeup,
            eval_results,
            renders,
            cleaner,
            next_sequence: 0,
            port_id,
            host,
            replayed: false,
            stats: ActorStats::default(),
            end_mark,
            services,
            node,
        })
    }
}

/// [`BatchHeader::port_id`] of the publisher whose iceoryx2 id reads `id`: a hash, never 0.
fn port_id_of(id: &str) -> u64 {
    let mut h = crate::hash::Fnv1a64::new();
    h.write_field(id.as_bytes());
    h.finish().max(1)
}
