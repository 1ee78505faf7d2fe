//! A publish-subscribe service's relay: a sample crosses as its user
//! header's bytes followed by its payload's, as iceoryx2's zenoh backend
//! sends it; the receiving tunnel loans a sample of the payload's size
//! from its publisher and copies both in.
//!
//! # At most a buffer's worth per round
//! iceoryx2's tunnel ingests by calling [`Relay::receive`] until it returns
//! `None`, sending each sample through its local publisher, whose
//! subscribers include the tunnel's own (it forwards this host's samples).
//! That connection holds `subscriber_max_buffer_size` samples and is only
//! drained at the start of the next round; the publisher blocks while a
//! subscriber's buffer is full (iceoryx2's default backpressure). So a
//! burst from another host longer than the buffer (host A's batches queued
//! during a network cut, arriving at once when the link came back) would
//! block the tunnel on its own subscriber for good, and zenoh's receiving
//! thread behind it on the full queue. A relay therefore hands out at most
//! the service's buffer size per round and then ends the round, waking the
//! bridge at once for the next one if more is queued.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use iceoryx2::service::builder::{CustomHeaderMarker, CustomPayloadMarker};
use iceoryx2::service::static_config::StaticConfig;
use iceoryx2::service::Service;
use iceoryx2_integrations_zenoh_tunnel_backend::keys;
use iceoryx2_services_tunnel_backend::traits::{PublishSubscribeRelay, RelayBuilder};
use iceoryx2_services_tunnel_backend::types::publish_subscribe::{LoanFn, SampleMut};
use zenoh::bytes::ZBytes;

use super::{Builder, CreationError, Ports};
use crate::link::Link;

/// Carries one publish-subscribe service's samples both ways.
#[derive(Debug)]
pub struct Relay<S: Service> {
    /// The service's user header size (bytes).
    header_size: usize,
    ports: Ports,
    /// Samples handed out per round at most: the service's
    /// `subscriber_max_buffer_size` (see the module docs).
    per_round: usize,
    /// Samples handed out in this round so far.
    this_round: AtomicUsize,
    link: Arc<Link>,
    _service: core::marker::PhantomData<S>,
}

impl<S: Service> RelayBuilder for Builder<'_, S, Relay<S>> {
    type CreationError = CreationError;
    type Relay = Relay<S>;

    fn create(self) -> Result<Relay<S>, CreationError> {
        let ports = self.ports(keys::publish_subscribe(self.static_config.service_hash()))?;
        Ok(Relay {
            header_size: header_size(self.static_config),
            ports,
            per_round: per_round(self.static_config),
            this_round: AtomicUsize::new(0),
            link: self.link.clone(),
            _service: core::marker::PhantomData,
        })
    }
}

/// What a round may hand out: what the tunnel's own subscriber can hold.
fn per_round(static_config: &StaticConfig) -> usize {
    static_config.publish_subscribe().subscriber_max_buffer_size().max(1)
}

fn header_size(static_config: &StaticConfig) -> usize {
    static_config.publish_subscribe().message_type_details().user_header.size()
}

/// Sending or receiving a sample failed.
#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    /// zenoh's put failed.
    #[error("zenoh put of a sample: {0}")]
    Put(String),
    /// zenoh's queue failed.
    #[error("zenoh receive of a sample: {0}")]
    Receive(String),
    /// The message is shorter than the service's user header.
    #[error("a message of {bytes} bytes, shorter than the user header ({header} bytes)")]
    Short {
        /// Its length.
        bytes: usize,
        /// The header's.
        header: usize,
    },
    /// No sample could be loaned from the local publisher.
    #[error("no sample of {0} payload bytes could be loaned from the local publisher")]
    Loan(usize),
}

impl<S: Service> PublishSubscribeRelay<S> for Relay<S> {
    type SendError = RelayError;
    type ReceiveError = RelayError;

    fn send(
        &self,
        sample: iceoryx2::sample::Sample<S, [CustomPayloadMarker], CustomHeaderMarker>,
    ) -> Result<(), RelayError> {
        let header = sample.user_header() as *const CustomHeaderMarker as *const u8;
        let payload = sample.payload();
        // SAFETY: the sample's user header is `header_size` bytes (the
        // service's type details say so) and its payload `payload.len()`
        // bytes (a custom payload counts bytes); both live while `sample`
        // does, which outlives the copy into `message`.
        let (header, payload) = unsafe {
            (
                core::slice::from_raw_parts(header, self.header_size),
                core::slice::from_raw_parts(payload.as_ptr().cast::<u8>(), payload.len()),
            )
        };
        let mut message = Vec::with_capacity(header.len() + payload.len());
        message.extend_from_slice(header);
        message.extend_from_slice(payload);
        self.ports.put(ZBytes::from(message)).map_err(RelayError::Put)
    }

    fn receive<LoanError>(&self, loan: &mut LoanFn<'_, S, LoanError>) -> Result<Option<SampleMut<S>>, RelayError> {
        let handed_out = self.this_round.load(Ordering::Relaxed);
        if handed_out >= self.per_round {
            // The round ends here (see the module docs); the rest waits
            // for the next one, which comes at once.
            self.this_round.store(0, Ordering::Relaxed);
            if !self.ports.is_empty() {
                self.link.wake_again();
            }
            return Ok(None);
        }
        let taken = self.take(loan);
        let next = if matches!(taken, Ok(Some(_))) { handed_out + 1 } else { 0 };
        self.this_round.store(next, Ordering::Relaxed);
        taken
    }
}

impl<S: Service> Relay<S> {
    /// The next queued message as a loaned sample, if one is queued.
    fn take<LoanError>(&self, loan: &mut LoanFn<'_, S, LoanError>) -> Result<Option<SampleMut<S>>, RelayError> {
        let Some(message) = self.ports.try_recv().map_err(RelayError::Receive)? else {
            return Ok(None);
        };
        let bytes = message.payload().to_bytes();
        if bytes.len() < self.header_size {
            return Err(RelayError::Short { bytes: bytes.len(), header: self.header_size });
        }
        let (header, payload) = bytes.split_at(self.header_size);
        let mut sample = loan(payload.len()).map_err(|_| RelayError::Loan(payload.len()))?;
        if sample.payload_mut().len() < payload.len() {
            return Err(RelayError::Loan(payload.len()));
        }
        // SAFETY: the loaned sample's user header is `header_size` bytes and
        // its payload at least `payload.len()` bytes (checked above); the
        // ranges do not overlap the received bytes.
        unsafe {
            let user_header = sample.user_header_mut() as *mut CustomHeaderMarker as *mut u8;
            core::ptr::copy_nonoverlapping(header.as_ptr(), user_header, header.len());
            core::ptr::copy_nonoverlapping(
                payload.as_ptr(),
                sample.payload_mut().as_mut_ptr().cast::<u8>(),
                payload.len(),
            );
            Ok(Some(sample.assume_init()))
        }
    }
}
