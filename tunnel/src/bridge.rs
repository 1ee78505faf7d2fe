//! The bridge: the run's services opened with the run's attributes, named
//! one by one to iceoryx2's tunnel, which then carries them over zenoh.
//!
//! iceoryx2's tunnel opens every service it learns of without attributes
//! and, if a remote host announced a service first, creates it locally
//! with none: the run's own processes would then be refused
//! (`ForeignProtocol`). So this process opens the run's services through
//! [`RunServices::open`] first, and iceoryx2's tunnel only ever opens them.
//! It learns of local services from a discovery service of this process
//! (not iceoryx2's tracker of every service under the run's prefix), which
//! announces exactly the run's services, so nothing else is forwarded.

use std::time::{Duration, Instant};

use grasp_protocol::transport::node::{iceoryx2_config, open_node, RunNode, TUNNEL_NODE_NAME};
use grasp_protocol::transport::services::{name, Contract, RunServices};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2_integrations_zenoh_tunnel_backend::ZenohBackend;
use iceoryx2_services_discovery::service_discovery::Discovery;
use iceoryx2_services_tunnel::{Config as TunnelConfig, Tunnel};

use crate::error::StartError;
use crate::settings::Settings;
use crate::zenoh_config::zenoh_config;

/// The services the tunnel carries: every service of the run.
const CARRIED: [&str; 7] = name::ALL;

/// The private service through which this process names the run's
/// services to iceoryx2's tunnel.
const DISCOVERY_SERVICE: &str = "grasp/tunnel/discovery";

/// How often failures of a tick are logged at most.
const LOG_EVERY: Duration = Duration::from_secs(5);

/// A running bridge.
pub struct Bridge {
    // Dropped in this order: the tunnel (its ports), the discovery port, the
    // services, then the node.
    tunnel: Tunnel<ipc::Service, ZenohBackend<ipc::Service>>,
    _discovery: Publisher<ipc::Service, Discovery, ()>,
    _services: RunServices,
    node: RunNode,
    failures: Failures,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge").finish_non_exhaustive()
    }
}

impl Bridge {
    /// Opens the run's services, creates iceoryx2's tunnel with the run's
    /// iceoryx2 config and a zenoh session, and names the services to it.
    pub fn start(settings: &Settings) -> Result<Self, StartError> {
        let contract = Contract::new(&settings.config);
        let transport = &settings.config.transport;
        let run = &settings.run;
        let node = open_node(transport, run, TUNNEL_NODE_NAME)?;
        let services = RunServices::open(&node, &contract)
            .map_err(|source| StartError::Services { run: run.to_string(), source })?;
        let discovery_err = |cause: String| StartError::Discovery { run: run.to_string(), cause };
        let discovery_name: ServiceName =
            DISCOVERY_SERVICE.try_into().map_err(|e| discovery_err(format!("{DISCOVERY_SERVICE}: {e:?}")))?;
        let discovery = node
            .service_builder(&discovery_name)
            .publish_subscribe::<Discovery>()
            .max_publishers(1)
            .max_subscribers(1)
            .history_size(0)
            .subscriber_max_buffer_size(CARRIED.len())
            .enable_safe_overflow(false)
            .open_or_create()
            .map_err(|e| discovery_err(format!("{e:?}")))?;
        let publisher = discovery.publisher_builder().create().map_err(|e| discovery_err(format!("{e:?}")))?;

        let iceoryx = iceoryx2_config(transport, run);
        let zenoh = zenoh_config(settings)?;
        let tunnel_config = TunnelConfig { discovery_service: Some(DISCOVERY_SERVICE.to_owned()) };
        let tunnel = Tunnel::<ipc::Service, ZenohBackend<ipc::Service>>::create(&tunnel_config, &iceoryx, &zenoh)
            .map_err(|cause| StartError::Tunnel { cause })?;

        // Now that iceoryx2's tunnel subscribes, name the run's services.
        let mut announced = Vec::new();
        ipc::Service::list(&iceoryx, |details| {
            let name = details.static_details.name().to_string();
            if let Some(carried) = CARRIED.iter().find(|c| **c == name) {
                announced.push((*carried, details.static_details));
            }
            CallbackProgression::Continue
        })
        .map_err(|e| discovery_err(format!("cannot list the run's services: {e:?}")))?;
        for service in CARRIED {
            if !announced.iter().any(|(s, _)| *s == service) {
                return Err(StartError::Unlisted { run: run.to_string(), service });
            }
        }
        for (service, static_config) in announced {
            let sample = publisher.loan_uninit().map_err(|e| discovery_err(format!("{service}: {e:?}")))?;
            sample
                .write_payload(Discovery::Added(static_config))
                .send()
                .map_err(|e| discovery_err(format!("{service}: {e:?}")))?;
        }
        tracing::info!(
            run = %run,
            namespace = %settings.namespace(),
            listen = ?settings.listen,
            connect = ?settings.connect,
            tls = settings.tls.is_some(),
            poll_period_ms = settings.poll_period.as_millis() as u64,
            "tunnel started"
        );
        Ok(Self { tunnel, _discovery: publisher, _services: services, node, failures: Failures::default() })
    }

    /// Moves samples and events across every `period` until SIGINT/SIGTERM.
    pub fn run(&mut self, period: Duration) {
        while self.node.wait(period).is_ok() {
            self.tick();
        }
        tracing::info!(
            discovery_failures = self.failures.discover,
            propagate_failures = self.failures.propagate,
            "tunnel stopping (SIGINT/SIGTERM)"
        );
    }

    /// One round: new services (local and remote), then samples and events
    /// both ways. Failures are counted and logged at most every few seconds:
    /// a remote host that is gone is the normal case here, not an end.
    pub fn tick(&mut self) {
        if let Err(e) = self.tunnel.discover() {
            self.failures.discover += 1;
            self.failures.log("discovery", &e.to_string());
        }
        if let Err(e) = self.tunnel.propagate() {
            self.failures.propagate += 1;
            self.failures.log("propagation", &e.to_string());
        }
    }
}

/// Failures of the tunnel's rounds.
#[derive(Debug, Default)]
struct Failures {
    discover: u64,
    propagate: u64,
    last_logged: Option<Instant>,
}

impl Failures {
    fn log(&mut self, what: &str, error: &str) {
        if self.last_logged.is_none_or(|t| t.elapsed() >= LOG_EVERY) {
            self.last_logged = Some(Instant::now());
            tracing::warn!(
                discovery_failures = self.discover,
                propagate_failures = self.propagate,
                error,
                "tunnel {what} failed; going on"
            );
        }
    }
}
