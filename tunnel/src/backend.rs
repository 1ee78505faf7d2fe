//! The zenoh backend iceoryx2's tunnel runs on: iceoryx2's own zenoh
//! discovery (`iceoryx2-integrations-zenoh-tunnel-backend`) with this
//! crate's relays ([`crate::relays`]), which wake the bridge on what
//! arrives from other hosts instead of waiting for its next poll.

use std::sync::Arc;

use iceoryx2::service::Service;
use iceoryx2_integrations_zenoh_tunnel_backend::discovery::Discovery;
use iceoryx2_services_tunnel_backend::traits::Backend;
use zenoh::Wait;

use crate::link::Link;
use crate::relays::{self, event, publish_subscribe};

/// What [`WakingZenoh`] is created with (iceoryx2's tunnel passes it on).
#[derive(Debug, Default)]
pub struct BackendConfig {
    /// The zenoh session's config.
    pub zenoh: zenoh::Config,
    /// The bridge's link; required (the default, `None`, is refused).
    pub link: Option<Arc<Link>>,
}

/// Creating the backend failed.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// Created without a [`Link`].
    #[error("the zenoh backend was created without the bridge's link")]
    NoLink,
    /// The zenoh session did not open (an endpoint that cannot be bound,
    /// an unreadable certificate).
    #[error("the zenoh session did not open: {0}")]
    Session(String),
    /// iceoryx2's zenoh discovery could not be declared.
    #[error("iceoryx2's zenoh discovery: {0}")]
    Discovery(String),
}

/// A zenoh session, iceoryx2's zenoh discovery on it, and waking relays.
#[derive(Debug)]
pub struct WakingZenoh<S: Service> {
    session: zenoh::Session,
    discovery: Discovery,
    link: Arc<Link>,
    _service: core::marker::PhantomData<S>,
}

impl<S: Service> Backend<S> for WakingZenoh<S> {
    type Config = BackendConfig;
    type CreationError = BackendError;
    type Discovery = Discovery;
    type PublishSubscribeRelay = publish_subscribe::Relay<S>;
    type EventRelay = event::Relay<S>;
    type RelayFactory<'b>
        = relays::Factory<'b, S>
    where
        Self: 'b;

    fn create(config: &BackendConfig) -> Result<Self, BackendError> {
        let link = config.link.clone().ok_or(BackendError::NoLink)?;
        let session = zenoh::open(config.zenoh.clone()).wait().map_err(|e| {
            tracing::error!(error = %e, "the zenoh session did not open");
            BackendError::Session(e.to_string())
        })?;
        let discovery = Discovery::create(&session).map_err(|e| BackendError::Discovery(e.to_string()))?;
        link.set_session(session.clone());
        Ok(Self { session, discovery, link, _service: core::marker::PhantomData })
    }

    fn discovery(&self) -> &impl iceoryx2_services_tunnel_backend::traits::Discovery {
        &self.discovery
    }

    fn relay_builder(&self) -> relays::Factory<'_, S> {
        relays::Factory::new(&self.session, &self.link)
    }
}
