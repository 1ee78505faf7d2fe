//! What the bridge knows of its link to the other hosts' tunnels, shared
//! with the zenoh backend that iceoryx2's tunnel owns: the wake-up zenoh's
//! callbacks send, the zenoh session (for its peers), and per carried
//! service whether a remote subscriber in this run's namespace matches
//! this host's publisher (zenoh's matching status).
//!
//! A peer (a zenoh transport) with no matching subscriber is a tunnel of
//! another namespace: another run id or another protocol fingerprint. No
//! peer at all is a link that does not come up ([`crate::probe`] says why).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use zenoh::Wait;

use crate::wake::WakeSender;

/// Shared between the bridge and the backend's relays.
#[derive(Debug)]
pub struct Link {
    waker: WakeSender,
    // Cleared when the bridge stops ([`Link::clear_session`]): the
    // session's callbacks hold this link, which must not keep it open.
    session: Mutex<Option<zenoh::Session>>,
    matching: Mutex<Vec<Arc<AtomicBool>>>,
    remote_wakeups: AtomicU64,
    changed: AtomicBool,
}

impl Link {
    /// A link whose arrivals wake the bridge through `waker`.
    pub fn new(waker: WakeSender) -> Arc<Self> {
        Arc::new(Self {
            waker,
            session: Mutex::new(None),
            matching: Mutex::new(Vec::new()),
            remote_wakeups: AtomicU64::new(0),
            changed: AtomicBool::new(false),
        })
    }

    /// A sample or an event from another host was queued: wake the bridge.
    pub fn arrived(&self) {
        self.remote_wakeups.fetch_add(1, Ordering::Relaxed);
        self.waker.wake();
    }

    /// Wakes the bridge for another round without counting an arrival:
    /// a relay that left samples queued ([`crate::relays::publish_subscribe`]).
    pub fn wake_again(&self) {
        self.waker.wake();
    }

    /// Arrivals from other hosts so far.
    pub fn remote_wakeups(&self) -> u64 {
        self.remote_wakeups.load(Ordering::Relaxed)
    }

    /// The backend's zenoh session, once it is open.
    pub fn set_session(&self, session: zenoh::Session) {
        *self.session.lock().unwrap_or_else(|p| p.into_inner()) = Some(session);
    }

    /// Lets go of the session, so that it closes with the backend.
    pub fn clear_session(&self) {
        self.session.lock().unwrap_or_else(|p| p.into_inner()).take();
    }

    /// A flag for one relay's publisher: set while a remote subscriber
    /// matches it.
    pub fn track_matching(&self) -> Arc<AtomicBool> {
        let flag = Arc::new(AtomicBool::new(false));
        self.matching.lock().unwrap_or_else(|p| p.into_inner()).push(flag.clone());
        flag
    }

    /// A relay's matching status changed: the bridge looks at the link at
    /// once ([`Link::take_changed`]) rather than at its next housekeeping.
    pub fn matching_changed(&self, flag: &AtomicBool, matching: bool) {
        flag.store(matching, Ordering::Relaxed);
        self.changed.store(true, Ordering::Release);
        self.waker.wake();
    }

    /// Whether the matching changed since the last call.
    pub fn take_changed(&self) -> bool {
        self.changed.swap(false, Ordering::Acquire)
    }

    /// Peers and matching services now.
    pub fn status(&self) -> LinkStatus {
        let session = self.session.lock().unwrap_or_else(|p| p.into_inner()).clone();
        let peers = session.map_or(0, |s| s.info().peers_zid().wait().count());
        let flags = self.matching.lock().unwrap_or_else(|p| p.into_inner());
        let matching_services = flags.iter().filter(|f| f.load(Ordering::Relaxed)).count();
        LinkStatus { peers, matching_services, services: flags.len() }
    }
}

/// The link at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkStatus {
    /// zenoh peers (other hosts' tunnels) connected.
    pub peers: usize,
    /// Carried services a remote subscriber in this namespace matches.
    pub matching_services: usize,
    /// Carried services.
    pub services: usize,
}

impl LinkStatus {
    /// What the numbers mean.
    pub fn state(&self) -> LinkState {
        match (self.peers, self.matching_services) {
            (0, _) => LinkState::NoPeer,
            (_, 0) => LinkState::NoSharedNamespace,
            _ => LinkState::Connected,
        }
    }
}

/// The link's state, as the tunnel's log (`link` field) and its exit
/// report name it. Ordered from worst to best.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    /// No other host's tunnel is connected.
    NoPeer,
    /// Another host's tunnel is connected, but none of its subscribers is in
    /// this run's namespace: it runs another run id or protocol fingerprint.
    NoSharedNamespace,
    /// Another host's tunnel of this run is connected.
    Connected,
}

impl LinkState {
    /// The name used in logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::NoPeer => "no_peer",
            Self::NoSharedNamespace => "no_shared_namespace",
            Self::Connected => "connected",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peer_without_a_matching_subscriber_is_another_namespace() {
        let status = |peers, matching_services| LinkStatus { peers, matching_services, services: 7 };
        assert_eq!(status(0, 0).state(), LinkState::NoPeer);
        assert_eq!(status(1, 0).state(), LinkState::NoSharedNamespace);
        assert_eq!(status(1, 7).state(), LinkState::Connected);
        assert!(
            LinkState::NoPeer < LinkState::NoSharedNamespace && LinkState::NoSharedNamespace < LinkState::Connected
        );
        assert_eq!(serde_json::to_value(LinkState::NoSharedNamespace).unwrap(), "no_shared_namespace");
    }
}
