//! Connecting the learner to its run: its node (refused while another
//! learner serves the run), the run's services, and its ports.

use std::collections::HashMap;
use std::time::Duration;

use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::prelude::*;

use super::{LearnerPort, LearnerStats};
use crate::config::Config;
use crate::transport::cleanup::{node_census, Cleaner};
use crate::transport::error::{ConnectError, PortCreateError};
use crate::transport::namespace::{iceoryx2_config, RunEndMark};
use crate::transport::node::{open_node, LEARNER_NODE_NAME};
use crate::transport::run_id::RunId;
use crate::transport::services::{event, name, Contract, RunServices};
use crate::transport::wait::WakeupListener;

impl LearnerPort {
    /// Connects the learner to run `run`. Fails with
    /// [`ServiceOpenError::ForeignProtocol`](super::ServiceOpenError) if the
    /// run's services were made by a process with another protocol, and
    /// with a subscriber error if another learner serves the run.
    pub fn connect(config: &Config, run: &RunId) -> Result<Self, ConnectError> {
        let contract = Contract::new(config);
        let t = &contract.transport;
        let node = open_node(t, run, LEARNER_NODE_NAME)?;
        if node_census(node.config()).alive.iter().filter(|n| *n == LEARNER_NODE_NAME).count() > 1 {
            return Err(ConnectError::LearnerRunning { run: run.to_string() });
        }
        // A learner serves the run again: it has not ended (any more).
        let end_mark = RunEndMark::of(t, run);
        end_mark.clear().map_err(|source| ConnectError::EndMark { path: end_mark.path().to_owned(), source })?;
        let mut cleaner = Cleaner::new(iceoryx2_config(t, run), Duration::from_millis(t.cleanup_interval_ms));
        let service_err = |source| ConnectError::Service { run: run.to_string(), source };
        let port_err = |source| ConnectError::Port { run: run.to_string(), source };
        let services = RunServices::open(&node, &contract).map_err(service_err)?;

        let wakeup = services
            .learner_wakeup
            .listener_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Listener { service: name::LEARNER_WAKEUP, cause }))?;
        let wakeup = WakeupListener::new(wakeup, name::LEARNER_WAKEUP).map_err(port_err)?;
        // A crashed predecessor's subscriber holds the one slot until cleaned.
        let batches = sole_subscriber(&mut cleaner, || services.batches.subscriber_builder().create())
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::BATCHES, cause }))?;
        let weights = services
            .weights
            .publisher_builder()
            .initial_max_slice_len(t.max_weights as usize)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::WEIGHTS, cause }))?;
        let control = services
            .control
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::CONTROL, cause }))?;
        let actor_notifier = services
            .actor_wakeup
            .notifier_builder()
            .default_event_id(event::WEIGHTS)
            .create()
            .map_err(|cause| port_err(PortCreateError::Notifier { service: name::ACTOR_WAKEUP, cause }))?;
        let eval_results = services
            .eval_results
            .subscriber_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::EVAL_RESULTS, cause }))?;
        let renders = sole_subscriber(&mut cleaner, || services.renders.subscriber_builder().create())
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::RENDERS, cause }))?;
        let rules = contract.batch_rules();
        tracing::info!(run = %run, fingerprint = format_args!("{:016x}", contract.fingerprint), "learner connected");
        Ok(Self {
            contract,
            rules,
            run: run.clone(),
            batches,
            wakeup,
            weights,
            control,
            actor_notifier,
            eval_results,
            renders,
            cleaner,
            current_version: None,
            control_sequence: 0,
            actors: HashMap::new(),
            stats: LearnerStats::default(),
            joins: 0,
            end_mark,
            services,
            node,
        })
    }
}

/// A subscriber made by `make` on a service that allows one: if the slot
/// is taken (a crashed predecessor's, until cleaned), dead processes'
/// resources are removed once and `make` is tried again.
fn sole_subscriber<S>(
    cleaner: &mut Cleaner,
    make: impl Fn() -> Result<S, SubscriberCreateError>,
) -> Result<S, SubscriberCreateError> {
    match make() {
        Err(SubscriberCreateError::ExceedsMaxSupportedSubscribers) => {
            cleaner.run_now();
            make()
        }
        other => other,
    }
}
