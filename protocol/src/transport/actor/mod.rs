//! The actor's side: publish batches (loaned, written in place), receive
//! the newest weights and control messages, wait without spinning.
//!
//! One concern a file: connecting (`connect.rs`), batches (`batch.rs`),
//! weights and control messages (`inbox.rs`), evaluation results and
//! animations (`answers.rs`); this file holds the port and its waiting.

mod answers;
mod batch;
mod connect;
mod inbox;

pub use batch::{BatchWriter, EpisodeSummary, StepEnd};
pub use inbox::{Control, ReceivedWeights};

use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::cleanup::Cleaner;
use super::error::WaitError;
use super::messages::{BatchHeader, ControlMessage, EvalResult, HostName, RenderHeader, Transition, WeightsHeader};
use super::namespace::RunEndMark;
use super::node::RunNode;
use super::run_id::RunId;
use super::services::{event, Contract, RunServices};
use super::validate::RejectCounts;
use super::wait::{Wake, WakeupListener};

/// Counters of an actor port.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ActorStats {
    /// Batches handed to the learner.
    pub batches_published: u64,
    /// Weights messages accepted.
    pub weights_received: u64,
    /// Weights and control messages rejected, by reason.
    pub rejected: RejectCounts,
    /// Dead processes' resources this port removed.
    pub dead_nodes_cleaned: u64,
}

/// An actor's connection to its run. Build one per actor process with
/// [`ActorPort::connect`].
#[derive(Debug)]
pub struct ActorPort {
    actor_id: u32,
    contract: Contract,
    run: RunId,
    publisher: Publisher<ipc::Service, [Transition], BatchHeader>,
    learner_notifier: Notifier<ipc::Service>,
    weights: Subscriber<ipc::Service, [f32], WeightsHeader>,
    control: Subscriber<ipc::Service, ControlMessage, ()>,
    wakeup: WakeupListener,
    eval_results: Publisher<ipc::Service, EvalResult, ()>,
    renders: Publisher<ipc::Service, [u8], RenderHeader>,
    cleaner: Cleaner,
    next_sequence: u64,
    /// [`BatchHeader::port_id`] of this port's batches.
    port_id: u64,
    /// [`BatchHeader::host`] of this port's batches.
    host: HostName,
    /// [`BatchHeader::replayed`] of this port's batches.
    replayed: bool,
    stats: ActorStats,
    /// The run's end mark: set when the stop arrives, read while no learner is here.
    end_mark: RunEndMark,
    // Fields drop in declaration order: the ports above, then the services
    // they were made from, then the node (iceoryx2 needs that order; the
    // node, if the run's last, takes the run's last file in /dev/shm along).
    services: RunServices,
    node: RunNode,
}

impl ActorPort {
    /// This actor's id.
    pub fn actor_id(&self) -> u32 {
        self.actor_id
    }

    /// The run.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// Marks every later batch of this port as replayed from a recording
    /// ([`BatchHeader::replayed`]): what `actor replay` does.
    pub fn mark_replayed(&mut self) {
        self.replayed = true;
    }

    /// The counters.
    pub fn stats(&self) -> ActorStats {
        ActorStats { dead_nodes_cleaned: self.cleaner.cleaned(), ..self.stats.clone() }
    }

    /// Sleeps until weights or a control message arrive, `timeout` passes,
    /// or SIGINT/SIGTERM arrives; removes dead processes' resources every
    /// `transport.cleanup_interval_ms` meanwhile. Then call
    /// [`latest_weights`](Self::latest_weights) and
    /// [`poll_control`](Self::poll_control).
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, WaitError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            // Wake-ups of messages already taken must not end the next
            // block at once; messages already here (their wake-up may have
            // been drained by `publish`) end the wait now.
            self.drain_wakeups()?;
            if self.has_messages() {
                return Ok(Wake::Events);
            }
            self.spread_cleanups();
            self.cleaner.run_if_due();
            let left = deadline.map_or(Duration::MAX, |d| d.saturating_duration_since(Instant::now()));
            let slice = left.min(self.cleaner.time_until_due());
            match self.wakeup.wait(slice)? {
                // The messages are read before the events: the events are
                // drained by the next wait (or `publish`).
                Wake::Events if self.has_messages() => return Ok(Wake::Events),
                Wake::Events => continue,
                Wake::Timeout if !left.is_zero() && slice < left => continue,
                wake => return Ok(wake),
            }
        }
    }

    fn has_messages(&self) -> bool {
        self.weights.has_samples().unwrap_or(false) || self.control.has_samples().unwrap_or(false)
    }

    /// Tells the learner this actor is here and idle (the join wake-up,
    /// [`event::PEER_JOINED`]). A learner on another host cannot see this
    /// actor's node; an actor that no request reached for a while says so
    /// again, and the learner's next request then goes to every actor.
    pub fn announce(&self) {
        if let Err(e) = self.learner_notifier.notify_with_custom_event_id(event::PEER_JOINED) {
            tracing::debug!(actor_id = self.actor_id, error = ?e, "cannot tell the learner this actor is idle");
        }
    }

    /// True once SIGINT or SIGTERM arrived (iceoryx2 catches them). Check
    /// it between steps; cheap.
    pub fn termination_requested(&self) -> bool {
        self.node.wait(Duration::ZERO).is_err()
    }

    /// Removes dead processes' resources if `transport.cleanup_interval_ms`
    /// times the number of actors has passed since the last time
    /// (the actors share the duty; a `kill -9`ed learner's subscriber
    /// goes, so [`learner_connected`](Self::learner_connected) turns false);
    /// returns the dead nodes removed. [`wait`](Self::wait) does this too; an
    /// actor busy collecting calls it between fragments. Non-blocking.
    pub fn maintain(&mut self) -> u64 {
        self.spread_cleanups();
        self.cleaner.run_if_due()
    }

    /// The actors share the clean-up duty: with N batch publishers (the
    /// run's actors, a tunnel's), this one cleans every N intervals
    /// (`super::cleanup`: N actors each checking every node every interval
    /// is N² node checks).
    fn spread_cleanups(&mut self) {
        self.cleaner.spread_over(self.services.batches.dynamic_config().number_of_publishers());
    }

    /// True if the run was told to stop and no learner has served it since
    /// ([`RunEndMark`]): an actor that finds no learner and this true
    /// joined after the run ended.
    pub fn run_ended(&self) -> bool {
        self.end_mark.is_set()
    }

    /// True if a learner is subscribed to the batches (a crashed one counts
    /// until it is cleaned, see [`maintain`](Self::maintain)).
    pub fn learner_connected(&self) -> bool {
        self.services.batches.dynamic_config().number_of_subscribers() > 0
    }

    fn drain_wakeups(&mut self) -> Result<(), WaitError> {
        self.wakeup.drain(&mut |_| {})
    }
}
