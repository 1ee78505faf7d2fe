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
//!
//! The bridge sleeps in a WaitSet until there is something to carry: a
//! listener on each of the run's event services wakes it when a process
//! of this host sent (every send is followed by a notification there), and
//! zenoh's callbacks wake it through a socket pair when a sample or event
//! arrived from another host ([`crate::relays`]). It then moves what is
//! queued, both ways. Every `tunnel.poll_period_ms` it also does its
//! housekeeping: discovery, the link's status, and a move of anything no
//! wake-up announced. Its own ingestion of a remote event wakes its
//! listener once more (a round that finds nothing), never in a loop: what
//! iceoryx2's tunnel ingests it does not send back.

use std::sync::Arc;
use std::time::{Duration, Instant};

use grasp_protocol::transport::namespace::iceoryx2_config;
use grasp_protocol::transport::node::{open_node, RunNode, TUNNEL_NODE_NAME};
use grasp_protocol::transport::services::{name, Contract, RunServices};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_bb_posix::signal::SignalHandler;
use iceoryx2_services_discovery::service_discovery::Discovery;
use iceoryx2_services_tunnel::{Config as TunnelConfig, Tunnel};

use crate::backend::{BackendConfig, WakingZenoh};
use crate::error::{RunError, StartError};
use crate::link::Link;
use crate::settings::Settings;
use crate::wake::{wake_pair, WakeReceiver};
use crate::watch::{LinkWatch, Report};
use crate::zenoh_config::zenoh_config;

/// The services the tunnel carries: every service of the run.
const CARRIED: [&str; 7] = name::ALL;

/// The private service through which this process names the run's
/// services to iceoryx2's tunnel.
const DISCOVERY_SERVICE: &str = "grasp/tunnel/discovery";

/// How often failures of a round are logged at most.
const LOG_EVERY: Duration = Duration::from_secs(5);

/// After a failed wait, how long the bridge pauses before it waits again.
const WAIT_FAILURE_PAUSE: Duration = Duration::from_millis(10);

/// What wakes the bridge.
struct Wakeups {
    /// This host's sends of batches, evaluation results and renders.
    learner: Listener<ipc::Service>,
    /// This host's sends of weights and control messages.
    actor: Listener<ipc::Service>,
    /// Arrivals from other hosts.
    remote: WakeReceiver,
}

impl Wakeups {
    /// Consumes every pending wake-up; true if a local one was among them.
    fn drain(&self) -> bool {
        let mut local = false;
        for listener in [&self.learner, &self.actor] {
            let _ = listener.try_wait_all(|_| local = true);
        }
        self.remote.drain();
        local
    }
}

/// A running bridge.
pub struct Bridge {
    // Dropped in this order: the tunnel (its ports and zenoh session), the
    // discovery port, the wake-up listeners, the services, then the node.
    carrier: Carrier,
    _discovery: Publisher<ipc::Service, Discovery, ()>,
    wakeups: Wakeups,
    _services: RunServices,
    _node: RunNode,
}

/// What moves samples and events, and keeps house.
struct Carrier {
    tunnel: Tunnel<ipc::Service, WakingZenoh<ipc::Service>>,
    link: Arc<Link>,
    watch: LinkWatch,
    period: Duration,
    tls: bool,
    counts: Counts,
}

/// What the bridge counted.
#[derive(Debug, Default)]
struct Counts {
    discover_failures: u64,
    propagate_failures: u64,
    local_wakeups: u64,
    housekeeping_rounds: u64,
    last_logged: Option<Instant>,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge").finish_non_exhaustive()
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        // The session's callbacks hold the link: the link lets go of the
        // session first, so it closes with the tunnel's backend.
        self.carrier.link.clear_session();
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
        let wake_err = |service: &'static str, cause: String| StartError::Wakeup { service, cause };
        let learner = services
            .learner_wakeup
            .listener_builder()
            .create()
            .map_err(|e| wake_err(name::LEARNER_WAKEUP, format!("{e:?}")))?;
        let actor = services
            .actor_wakeup
            .listener_builder()
            .create()
            .map_err(|e| wake_err(name::ACTOR_WAKEUP, format!("{e:?}")))?;
        let (waker, remote) = wake_pair().map_err(|cause| wake_err("zenoh", cause))?;
        let link = Link::new(waker);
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
        let backend = BackendConfig { zenoh: zenoh_config(settings)?, link: Some(link.clone()) };
        let tunnel_config = TunnelConfig { discovery_service: Some(DISCOVERY_SERVICE.to_owned()) };
        let tunnel = Tunnel::<ipc::Service, WakingZenoh<ipc::Service>>::create(&tunnel_config, &iceoryx, &backend)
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
            event = "started",
            run = %run,
            namespace = %settings.namespace(),
            listen = ?settings.listen,
            connect = ?settings.connect,
            tls = settings.tls.is_some(),
            poll_period_ms = settings.poll_period.as_millis() as u64,
            "tunnel started"
        );
        let carrier = Carrier {
            tunnel,
            link,
            watch: LinkWatch::new(settings.connect.clone(), settings.tls.clone()),
            period: settings.poll_period,
            tls: settings.tls.is_some(),
            counts: Counts::default(),
        };
        Ok(Self {
            carrier,
            _discovery: publisher,
            wakeups: Wakeups { learner, actor, remote },
            _services: services,
            _node: node,
        })
    }

    /// Carries samples and events whenever a wake-up comes, and does the
    /// housekeeping every poll period, until SIGINT/SIGTERM. Returns the
    /// tunnel's report.
    pub fn run(&mut self) -> Result<Report, RunError> {
        let Self { carrier, wakeups, .. } = self;
        let waitset =
            WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| RunError::WaitSet(format!("{e:?}")))?;
        let attach =
            |what: &'static str, r: Result<_, _>| r.map_err(|e| RunError::Attach { what, cause: format!("{e:?}") });
        let _learner = attach(name::LEARNER_WAKEUP, waitset.attach_notification(&wakeups.learner))?;
        let _actor = attach(name::ACTOR_WAKEUP, waitset.attach_notification(&wakeups.actor))?;
        let _remote = attach("zenoh", waitset.attach_notification(wakeups.remote.socket()))?;
        let mut housekept = Instant::now();
        carrier.housekeeping();
        loop {
            let timeout = carrier.period.saturating_sub(housekept.elapsed());
            match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout) {
                Ok(WaitSetRunResult::TerminationRequest) => break,
                // A signal other than SIGINT/SIGTERM interrupted the wait.
                Ok(WaitSetRunResult::Interrupt) if !SignalHandler::termination_requested() => {}
                Ok(WaitSetRunResult::Interrupt) => break,
                Ok(_) => {}
                Err(e) => {
                    carrier.log_failure("wait", &format!("{e:?}"));
                    std::thread::sleep(WAIT_FAILURE_PAUSE);
                }
            }
            // Drained first: a wake-up that comes while moving stays pending.
            if wakeups.drain() {
                carrier.counts.local_wakeups += 1;
            }
            if carrier.link.take_changed() {
                carrier.watch.observe(carrier.link.status());
            }
            if housekept.elapsed() >= carrier.period {
                housekept = Instant::now();
                carrier.housekeeping();
            } else {
                carrier.propagate();
            }
        }
        // What this host's processes sent just before the stop (the
        // learner's stop to the remote actors, above all) is still carried:
        // a launcher stops the tunnel as soon as its own processes ended.
        carrier.propagate();
        carrier.watch.observe(carrier.link.status());
        tracing::info!(
            discovery_failures = carrier.counts.discover_failures,
            propagate_failures = carrier.counts.propagate_failures,
            "tunnel stopping (SIGINT/SIGTERM)"
        );
        Ok(carrier.report())
    }
}

impl Carrier {
    /// The tunnel's report so far.
    fn report(&self) -> Report {
        Report {
            link: self.watch.report(),
            tls: self.tls,
            local_wakeups: self.counts.local_wakeups,
            remote_wakeups: self.link.remote_wakeups(),
            housekeeping_rounds: self.counts.housekeeping_rounds,
            discovery_failures: self.counts.discover_failures,
            propagate_failures: self.counts.propagate_failures,
        }
    }

    /// New services (local and remote), the link's status, then samples
    /// and events both ways. Failures are counted and logged at most every
    /// few seconds: a remote host that is gone is the normal case here.
    fn housekeeping(&mut self) {
        self.counts.housekeeping_rounds += 1;
        if let Err(e) = self.tunnel.discover() {
            self.counts.discover_failures += 1;
            self.log_failure("discovery", &e.to_string());
        }
        self.watch.observe(self.link.status());
        self.propagate();
    }

    /// Samples and events both ways.
    fn propagate(&mut self) {
        if let Err(e) = self.tunnel.propagate() {
            self.counts.propagate_failures += 1;
            self.log_failure("propagation", &e.to_string());
        }
    }

    fn log_failure(&mut self, what: &str, error: &str) {
        if self.counts.last_logged.is_none_or(|t| t.elapsed() >= LOG_EVERY) {
            self.counts.last_logged = Some(Instant::now());
            tracing::warn!(
                discovery_failures = self.counts.discover_failures,
                propagate_failures = self.counts.propagate_failures,
                error,
                "tunnel {what} failed; going on"
            );
        }
    }
}
