//! Blocking until something arrives: a listener attached to a WaitSet, so
//! the process sleeps in the kernel (no spinning) until a notifier fires,
//! the timeout passes, or SIGINT/SIGTERM arrives.
//!
//! The listener is attached once, when the port is built ([`WakeupListener`]),
//! not on every wait: attaching and detaching are system calls
//! (`epoll_ctl`, and a read of `/proc/sys/fs/epoll/max_user_watches`), and
//! the detach would sit between the wake-up and the receive.
//!
//! A wait does not consume the pending events: the caller first looks at
//! its subscribers (a message waiting there is what it woke for) and drains
//! the events later ([`WakeupListener::drain`]), off the path from the
//! sender's notify to the receiver holding the message. The WaitSet's
//! readiness is level-triggered, so a port must drain before it blocks
//! again, or the next wait returns at once.

use std::time::Duration;

use iceoryx2::port::event_id::EventId;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSetGuard, WaitSetRunResult};

use super::error::{PortCreateError, WaitError};

/// Why a wait returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// Events arrived: receive until nothing is left.
    Events,
    /// The timeout passed with no event.
    Timeout,
    /// SIGINT or SIGTERM arrived (iceoryx2 catches them): shut down cleanly.
    TerminationRequest,
}

/// A WaitSet and the listener attached to it.
struct Owner {
    waitset: WaitSet<ipc::Service>,
    listener: Listener<ipc::Service>,
}

type Attachment<'a> = WaitSetGuard<'a, 'a, ipc::Service>;

self_cell::self_cell!(
    /// The listener, attached to its WaitSet for as long as both live.
    struct Attached {
        owner: Owner,
        #[not_covariant]
        dependent: Attachment,
    }
);

/// A port's wake-up listener, attached to its own WaitSet once.
pub(crate) struct WakeupListener {
    attached: Attached,
    service: &'static str,
}

impl core::fmt::Debug for WakeupListener {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("WakeupListener").field("service", &self.service).finish_non_exhaustive()
    }
}

impl WakeupListener {
    /// Builds a WaitSet and attaches `listener` (of event service `service`) to it.
    pub(crate) fn new(listener: Listener<ipc::Service>, service: &'static str) -> Result<Self, PortCreateError> {
        let waitset =
            WaitSetBuilder::new().create::<ipc::Service>().map_err(|cause| PortCreateError::WaitSet { cause })?;
        let attached = Attached::try_new(Owner { waitset, listener }, |o| o.waitset.attach_notification(&o.listener))
            .map_err(|cause| PortCreateError::Attach { service, cause })?;
        Ok(Self { attached, service })
    }

    /// Sleeps until an event is pending, `timeout` passes, or SIGINT/SIGTERM
    /// arrives. Returns [`Wake::Events`] at once if events are already
    /// pending; consumes none ([`drain`](Self::drain) does).
    pub(crate) fn wait(&self, timeout: Duration) -> Result<Wake, WaitError> {
        let service = self.service;
        let mut fired = false;
        let result = self
            .attached
            .with_dependent(|owner, guard| {
                owner.waitset.wait_and_process_once_with_timeout(
                    |id| {
                        fired |= id.has_event_from(guard);
                        CallbackProgression::Continue
                    },
                    timeout,
                )
            })
            .map_err(|cause| WaitError::Run { service, cause })?;
        match result {
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => Ok(Wake::TerminationRequest),
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled if fired => Ok(Wake::Events),
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => Ok(Wake::Timeout),
        }
    }

    /// Consumes the pending events without blocking, passing each id to `on_event`.
    pub(crate) fn drain(&self, on_event: &mut impl FnMut(EventId)) -> Result<(), WaitError> {
        self.attached
            .borrow_owner()
            .listener
            .try_wait_all(on_event)
            .map_err(|cause| WaitError::Drain { service: self.service, cause: format!("{cause:?}") })
    }
}
