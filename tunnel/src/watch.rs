//! The link's history, kept by the bridge at every housekeeping round: a
//! change of the link's state is logged (`event = "link"`), a link that
//! does not come up is probed and its refusal logged (`event =
//! "link_refused"`, with a stable `cause`), and at the end the tunnel's
//! report ([`Report`], one JSON line on standard output) says what the link
//! got to and how the bridge was woken. Scripts read the report, never the
//! log's text.

use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::link::{LinkState, LinkStatus};
use crate::probe::{probe, Refusal};
use crate::settings::TlsFiles;

/// How long no peer is connected before the first probe.
const PROBE_AFTER: Duration = Duration::from_secs(3);
/// How often a link that stays down is probed again.
const PROBE_EVERY: Duration = Duration::from_secs(5);

/// The link's history.
#[derive(Debug)]
pub struct LinkWatch {
    connect: Vec<String>,
    tls: Option<TlsFiles>,
    last: Option<LinkStatus>,
    best: LinkState,
    peers_max: usize,
    matching_services_max: usize,
    services: usize,
    no_peer_since: Option<Instant>,
    last_probe: Option<Instant>,
    probing: Option<JoinHandle<Option<Refusal>>>,
    refusal: Option<Refusal>,
    /// The last refusal logged (each change is logged once).
    last_logged: Option<Refusal>,
}

impl LinkWatch {
    /// A watch of links to `connect` (probed when down), made with `tls`.
    pub fn new(connect: Vec<String>, tls: Option<TlsFiles>) -> Self {
        Self {
            connect,
            tls,
            last: None,
            best: LinkState::NoPeer,
            peers_max: 0,
            matching_services_max: 0,
            services: 0,
            no_peer_since: None,
            last_probe: None,
            probing: None,
            refusal: None,
            last_logged: None,
        }
    }

    /// Takes the link's status now: logs a change, starts or collects a probe.
    pub fn observe(&mut self, status: LinkStatus) {
        let state = status.state();
        // Logged when the state or the number of peers changes (not on each
        // service's matching as a link comes up).
        if self.last.is_none_or(|l| (l.state(), l.peers) != (state, status.peers)) {
            tracing::info!(
                event = "link",
                link = state.name(),
                peers = status.peers,
                matching_services = status.matching_services,
                services = status.services,
                "{}",
                match state {
                    LinkState::NoPeer => "no other host's tunnel is connected",
                    LinkState::NoSharedNamespace =>
                        "another host's tunnel is connected but shares no service: it runs another run id or protocol",
                    LinkState::Connected => "connected to another host's tunnel of this run",
                }
            );
        }
        self.last = Some(status);
        self.best = self.best.max(state);
        self.peers_max = self.peers_max.max(status.peers);
        self.matching_services_max = self.matching_services_max.max(status.matching_services);
        self.services = status.services;
        self.collect_probe();
        if status.peers > 0 {
            self.no_peer_since = None;
            return;
        }
        let since = *self.no_peer_since.get_or_insert_with(Instant::now);
        let due = since.elapsed() >= PROBE_AFTER && self.last_probe.is_none_or(|t| t.elapsed() >= PROBE_EVERY);
        if due && self.probing.is_none() && !self.connect.is_empty() {
            self.last_probe = Some(Instant::now());
            let (connect, tls) = (self.connect.clone(), self.tls.clone());
            self.probing = Some(std::thread::spawn(move || connect.iter().find_map(|e| probe(e, tls.as_ref()))));
        }
    }

    fn collect_probe(&mut self) {
        if !self.probing.as_ref().is_some_and(JoinHandle::is_finished) {
            return;
        }
        let Some(Ok(Some(refusal))) = self.probing.take().map(JoinHandle::join) else { return };
        if self.last_logged.as_ref() != Some(&refusal) {
            tracing::warn!(
                event = "link_refused",
                endpoint = %refusal.endpoint,
                cause = refusal.cause,
                detail = %refusal.detail,
                "the link to another host's tunnel does not come up"
            );
            self.last_logged = Some(refusal.clone());
        }
        // The report keeps the refusal that got furthest (the latest of
        // those): a TLS refusal seen while the other host was up is the
        // cause, not the refused TCP connections once it has ended.
        if self.refusal.as_ref().is_none_or(|r| refusal.depth >= r.depth) {
            self.refusal = Some(refusal);
        }
    }

    /// The report's link part.
    pub fn report(&self) -> LinkReport {
        LinkReport {
            link: self.best,
            peers_max: self.peers_max,
            matching_services_max: self.matching_services_max,
            services: self.services,
            refusal_cause: self.refusal.as_ref().map(|r| r.cause),
            refusal: self.refusal.clone(),
        }
    }
}

/// What the link got to over the tunnel's life.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LinkReport {
    /// The best state it reached.
    pub link: LinkState,
    /// The most peers connected at once.
    pub peers_max: usize,
    /// The most carried services matched by a remote subscriber at once.
    pub matching_services_max: usize,
    /// Carried services.
    pub services: usize,
    /// The cause ([`crate::probe::Cause::name`]) of the refusal that got
    /// furthest (the latest of those), if any probe was refused.
    pub refusal_cause: Option<&'static str>,
    /// That refusal, if any.
    pub refusal: Option<Refusal>,
}

/// The tunnel's report at its end: one JSON line on standard output.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// The link.
    #[serde(flatten)]
    pub link: LinkReport,
    /// Whether the links are TLS (`--tls-*` given).
    pub tls: bool,
    /// Rounds woken by a notification on this host's event services: a
    /// local process's send, or the tunnel's own delivery of a remote event
    /// (which then finds nothing to carry).
    pub local_wakeups: u64,
    /// Samples and events from other hosts (each wakes the bridge).
    pub remote_wakeups: u64,
    /// Housekeeping rounds (discovery, link status), every `tunnel.poll_period_ms`.
    pub housekeeping_rounds: u64,
    /// Failed discovery rounds.
    pub discovery_failures: u64,
    /// Failed propagation rounds.
    pub propagate_failures: u64,
}
