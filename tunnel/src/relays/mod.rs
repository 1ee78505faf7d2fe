//! The zenoh relays of the carried services, as iceoryx2's zenoh backend
//! makes them (same keys, same bytes on the wire), except that what
//! arrives from zenoh wakes the bridge: each subscriber's callback queues
//! the sample for the relay and then calls [`Link::arrived`], in that
//! order, so the bridge never wakes before the sample is there to take.
//! (iceoryx2's backend only queues; its user must poll.) Each publisher
//! also reports whether a remote subscriber matches it ([`Link::track_matching`]).

pub mod event;
pub mod publish_subscribe;

use std::sync::Arc;

use iceoryx2::service::static_config::StaticConfig;
use iceoryx2::service::Service;
use iceoryx2_services_tunnel_backend::traits::RelayFactory;
use zenoh::handlers::{FifoChannel, FifoChannelHandler, IntoHandler};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::Reliability;
use zenoh::sample::{Locality, Sample};
use zenoh::{Session, Wait};

use crate::link::Link;

/// Samples (or events) of one service queued from zenoh before the bridge
/// takes them; when full, zenoh's receiving thread waits (as in
/// iceoryx2's backend, whose queue is as long).
const QUEUE: usize = 10;

/// Makes the relays' builders.
#[derive(Debug)]
pub struct Factory<'session, S: Service> {
    session: &'session Session,
    link: &'session Arc<Link>,
    _service: core::marker::PhantomData<S>,
}

impl<'session, S: Service> Factory<'session, S> {
    /// Relays on `session` that report to `link`.
    pub fn new(session: &'session Session, link: &'session Arc<Link>) -> Self {
        Self { session, link, _service: core::marker::PhantomData }
    }
}

impl<S: Service> RelayFactory<S> for Factory<'_, S> {
    type PublishSubscribeRelay = publish_subscribe::Relay<S>;
    type EventRelay = event::Relay<S>;
    type PublishSubscribeBuilder<'config>
        = Builder<'config, S, publish_subscribe::Relay<S>>
    where
        Self: 'config;
    type EventBuilder<'config>
        = Builder<'config, S, event::Relay<S>>
    where
        Self: 'config;

    fn publish_subscribe<'config>(&self, static_config: &'config StaticConfig) -> Self::PublishSubscribeBuilder<'config>
    where
        Self: 'config,
    {
        Builder::new(self.session, self.link, static_config)
    }

    fn event<'config>(&self, static_config: &'config StaticConfig) -> Self::EventBuilder<'config>
    where
        Self: 'config,
    {
        Builder::new(self.session, self.link, static_config)
    }
}

/// Builds one relay `R` of a service.
#[derive(Debug)]
pub struct Builder<'a, S: Service, R> {
    session: &'a Session,
    link: &'a Arc<Link>,
    static_config: &'a StaticConfig,
    _relay: core::marker::PhantomData<(S, R)>,
}

impl<'a, S: Service, R> Builder<'a, S, R> {
    fn new(session: &'a Session, link: &'a Arc<Link>, static_config: &'a StaticConfig) -> Self {
        Self { session, link, static_config, _relay: core::marker::PhantomData }
    }

    /// The publisher (to other hosts only) and the waking subscriber (from
    /// other hosts only) on `key`.
    fn ports(&self, key: String) -> Result<Ports, CreationError> {
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .allowed_destination(Locality::Remote)
            .reliability(Reliability::Reliable)
            .wait()
            .map_err(|e| CreationError::Publisher { key: key.clone(), cause: e.to_string() })?;
        let flag = self.link.track_matching();
        let link = self.link.clone();
        publisher
            .matching_listener()
            .callback(move |status| link.matching_changed(&flag, status.matching()))
            .background()
            .wait()
            .map_err(|e| CreationError::Matching { key: key.clone(), cause: e.to_string() })?;
        let (queue, handler) = IntoHandler::<Sample>::into_handler(FifoChannel::new(QUEUE));
        let link = self.link.clone();
        let waking = move |sample: Sample| {
            queue.call(sample);
            link.arrived();
        };
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .with((waking, handler))
            .allowed_origin(Locality::Remote)
            .wait()
            .map_err(|e| CreationError::Subscriber { key, cause: e.to_string() })?;
        Ok(Ports { publisher, subscriber })
    }
}

/// A relay's zenoh ports on its service's key.
#[derive(Debug)]
struct Ports {
    publisher: Publisher<'static>,
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
}

impl Ports {
    /// Sends `bytes` to the other hosts.
    fn put(&self, bytes: impl Into<zenoh::bytes::ZBytes>) -> Result<(), String> {
        self.publisher.put(bytes).wait().map_err(|e| e.to_string())
    }

    /// Whether no message from another host is queued.
    fn is_empty(&self) -> bool {
        self.subscriber.handler().is_empty()
    }

    /// The next message from another host, if one is queued.
    fn try_recv(&self) -> Result<Option<Sample>, String> {
        self.subscriber.try_recv().map_err(|e| e.to_string())
    }
}

/// A relay's zenoh ports could not be declared.
#[derive(Debug, thiserror::Error)]
pub enum CreationError {
    /// The publisher.
    #[error("zenoh publisher on {key}: {cause}")]
    Publisher {
        /// Its key.
        key: String,
        /// zenoh's reason.
        cause: String,
    },
    /// The publisher's matching listener.
    #[error("zenoh matching listener on {key}: {cause}")]
    Matching {
        /// Its key.
        key: String,
        /// zenoh's reason.
        cause: String,
    },
    /// The subscriber.
    #[error("zenoh subscriber on {key}: {cause}")]
    Subscriber {
        /// Its key.
        key: String,
        /// zenoh's reason.
        cause: String,
    },
}
