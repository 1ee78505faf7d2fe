//! The bridge's wake-up from zenoh's side: a socket pair. zenoh's threads
//! write a byte to one end after they queued a sample or an event for the
//! bridge ([`WakeSender::wake`]); the other end is attached to the bridge's
//! WaitSet next to its iceoryx2 listeners, so the bridge sleeps in the
//! kernel until either side has something to carry.
//!
//! Wake-ups coalesce: while one is pending, more add nothing (a full socket
//! buffer is a pending wake-up too), and the bridge drains them all before
//! it moves what is queued, so none that arrives while it moves is lost.

use std::sync::Arc;

use iceoryx2_bb_posix::socket_pair::StreamingSocket;

/// The writing end, shared by zenoh's callbacks (cheap to clone).
#[derive(Debug, Clone)]
pub struct WakeSender(Arc<StreamingSocket>);

impl WakeSender {
    /// Wakes the bridge (never blocks; a wake-up already pending is enough).
    pub fn wake(&self) {
        // 0 bytes written: the buffer is full of wake-ups not yet drained.
        let _ = self.0.try_send(&[1]);
    }
}

/// The reading end, attached to the bridge's WaitSet.
#[derive(Debug)]
pub struct WakeReceiver(StreamingSocket);

impl WakeReceiver {
    /// The socket to attach to a WaitSet.
    pub fn socket(&self) -> &StreamingSocket {
        &self.0
    }

    /// Consumes the pending wake-ups without blocking.
    pub fn drain(&self) {
        let mut buffer = [0u8; 256];
        while matches!(self.0.try_receive(&mut buffer), Ok(n) if n > 0) {}
    }
}

/// A connected pair, or why the socket pair could not be made.
pub fn wake_pair() -> Result<(WakeSender, WakeReceiver), String> {
    let (write, read) = StreamingSocket::create_pair().map_err(|e| format!("{e:?}"))?;
    Ok((WakeSender(Arc::new(write)), WakeReceiver(read)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wake_is_pending_until_drained_and_wakes_coalesce() {
        let (sender, receiver) = wake_pair().unwrap();
        let mut peek = [0u8; 1];
        assert_eq!(receiver.socket().try_receive(&mut peek).unwrap(), 0, "nothing pending at first");
        for _ in 0..100_000 {
            sender.wake(); // far more than the socket buffer holds: never blocks
        }
        receiver.drain();
        assert_eq!(receiver.socket().try_receive(&mut peek).unwrap(), 0, "drained");
        let other = sender.clone();
        std::thread::spawn(move || other.wake()).join().unwrap();
        assert_eq!(receiver.socket().try_receive(&mut peek).unwrap(), 1, "a wake from another thread");
    }
}
