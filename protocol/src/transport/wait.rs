//! Blocking until something arrives: a listener attached to a WaitSet, so
//! the process sleeps in the kernel (no spinning) until a notifier fires,
//! the timeout passes, or SIGINT/SIGTERM arrives.

use std::time::Duration;

use iceoryx2::port::event_id::EventId;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use super::error::WaitError;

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

/// Waits on `listener` for at most `timeout`, passing every pending event
/// id to `on_event`.
pub(crate) fn wait_for_events(
    waitset: &WaitSet<ipc::Service>,
    listener: &Listener<ipc::Service>,
    service: &'static str,
    timeout: Duration,
    mut on_event: impl FnMut(EventId),
) -> Result<Wake, WaitError> {
    let guard = waitset.attach_notification(listener).map_err(|cause| WaitError::Attach { service, cause })?;
    let mut fired = false;
    let result = waitset
        .wait_and_process_once_with_timeout(
            |id| {
                fired |= id.has_event_from(&guard);
                CallbackProgression::Continue
            },
            timeout,
        )
        .map_err(|cause| WaitError::Run { service, cause })?;
    drop(guard);
    match result {
        WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => return Ok(Wake::TerminationRequest),
        WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => {}
    }
    if !fired {
        return Ok(Wake::Timeout);
    }
    drain(listener, service, &mut on_event)?;
    Ok(Wake::Events)
}

/// Consumes the listener's pending events without blocking.
pub(crate) fn drain(
    listener: &Listener<ipc::Service>,
    service: &'static str,
    on_event: &mut impl FnMut(EventId),
) -> Result<(), WaitError> {
    listener.try_wait_all(on_event).map_err(|cause| WaitError::Drain { service, cause: format!("{cause:?}") })
}
