//! An event service's relay: an event id is the `usize` in native byte
//! order, as iceoryx2's zenoh backend sends it.

use super::{Builder, CreationError, Ports};
use iceoryx2::prelude::EventId;
use iceoryx2::service::Service;
use iceoryx2_integrations_zenoh_tunnel_backend::keys;
use iceoryx2_services_tunnel_backend::traits::{EventRelay, RelayBuilder};

/// Carries one event service's notifications both ways.
#[derive(Debug)]
pub struct Relay<S: Service> {
    ports: Ports,
    _service: core::marker::PhantomData<S>,
}

impl<S: Service> RelayBuilder for Builder<'_, S, Relay<S>> {
    type CreationError = CreationError;
    type Relay = Relay<S>;

    fn create(self) -> Result<Relay<S>, CreationError> {
        let ports = self.ports(keys::event(self.static_config.service_hash()))?;
        Ok(Relay { ports, _service: core::marker::PhantomData })
    }
}

/// Sending or receiving an event failed.
#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    /// zenoh's put failed.
    #[error("zenoh put of an event: {0}")]
    Put(String),
    /// zenoh's queue failed.
    #[error("zenoh receive of an event: {0}")]
    Receive(String),
    /// The payload is not an event id.
    #[error("an event of {0} bytes, not {bytes}", bytes = size_of::<usize>())]
    Invalid(usize),
}

impl<S: Service> EventRelay<S> for Relay<S> {
    type SendError = RelayError;
    type ReceiveError = RelayError;

    fn send(&self, event_id: EventId) -> Result<(), RelayError> {
        self.ports.put(event_id.as_value().to_ne_bytes()).map_err(RelayError::Put)
    }

    fn receive(&self) -> Result<Option<EventId>, RelayError> {
        let Some(sample) = self.ports.try_recv().map_err(RelayError::Receive)? else {
            return Ok(None);
        };
        let bytes = sample.payload().to_bytes();
        let id: [u8; size_of::<usize>()] = bytes.as_ref().try_into().map_err(|_| RelayError::Invalid(bytes.len()))?;
        Ok(Some(EventId::new(usize::from_ne_bytes(id))))
    }
}
