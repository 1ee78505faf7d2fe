//! The learner's side: receive validated batches, publish weights, send
//! control messages, count what was rejected or lost, wait without spinning.
//!
//! One concern a file: connecting (`connect.rs`), what arrives (`inbox.rs`),
//! what is sent (`send.rs`), the peers (`peers.rs`); this file holds the
//! port and its waiting.

mod connect;
mod inbox;
mod peers;
mod send;

pub use inbox::{ReceivedBatch, ReceivedRender};

use std::collections::HashMap;
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::cleanup::Cleaner;
use super::error::WaitError;
use super::messages::{BatchHeader, ControlMessage, EvalResult, RenderHeader, Transition, WeightsHeader};
use super::namespace::RunEndMark;
use super::node::RunNode;
use super::run_id::RunId;
use super::services::{Contract, RunServices};
use super::validate::{BatchRules, RejectCounts};
use super::wait::{Wake, WakeupListener};

/// Counters of a learner port, for the metrics.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LearnerStats {
    /// Batches accepted.
    pub accepted: u64,
    /// Batches rejected, by reason.
    pub rejected: RejectCounts,
    /// Batches missing from the sequence numbers (lost on the way, e.g.
    /// an actor's publish timed out).
    pub lost: u64,
    /// Actor ports seen to start over (a restarted actor process).
    pub actor_restarts: u64,
    /// Dead processes' resources this port removed.
    pub dead_nodes_cleaned: u64,
}

#[derive(Debug, Clone, Copy)]
struct ActorTrack {
    origin: u64,
    next_sequence: u64,
}

/// The learner's connection to its run. Build one with [`LearnerPort::connect`].
#[derive(Debug)]
pub struct LearnerPort {
    contract: Contract,
    rules: BatchRules,
    run: RunId,
    batches: Subscriber<ipc::Service, [Transition], BatchHeader>,
    wakeup: WakeupListener,
    weights: Publisher<ipc::Service, [f32], WeightsHeader>,
    control: Publisher<ipc::Service, ControlMessage, ()>,
    actor_notifier: Notifier<ipc::Service>,
    eval_results: Subscriber<ipc::Service, EvalResult, ()>,
    renders: Subscriber<ipc::Service, [u8], RenderHeader>,
    cleaner: Cleaner,
    current_version: Option<u64>,
    control_sequence: u64,
    actors: HashMap<u32, ActorTrack>,
    stats: LearnerStats,
    /// Join wake-ups seen ([`event::PEER_JOINED`]).
    joins: u64,
    /// Set when the stop is sent, cleared on connect.
    end_mark: RunEndMark,
    // Fields drop in declaration order: the ports above, then the services
    // they were made from, then the node (iceoryx2 needs that order; the
    // node, if the run's last, takes the run's last file in /dev/shm along).
    services: RunServices,
    node: RunNode,
}

impl LearnerPort {
    /// The run.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// The counters.
    pub fn stats(&self) -> LearnerStats {
        LearnerStats { dead_nodes_cleaned: self.cleaner.cleaned(), ..self.stats.clone() }
    }

    /// The newest published policy version (`None` before the first).
    pub fn current_policy_version(&self) -> Option<u64> {
        self.current_version
    }

    /// Sleeps until a batch, an evaluation result or an animation arrives, `timeout` passes, or SIGINT/SIGTERM
    /// arrives; meanwhile removes dead processes' resources every
    /// `transport.cleanup_interval_ms` and serves the newest weights to
    /// actors that join. Then call [`receive`](Self::receive) until `None`.
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, WaitError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            // Joins first, and no stale wake-up may end the block below at once.
            self.handle_events();
            if self.has_messages() {
                return Ok(Wake::Events);
            }
            if self.cleaner.run_if_due() > 0 {
                self.serve_late_joiners();
            }
            let left = deadline.map_or(Duration::MAX, |d| d.saturating_duration_since(Instant::now()));
            let slice = left.min(self.cleaner.time_until_due());
            match self.wakeup.wait(slice)? {
                // Straight to the batch: its wake-up is drained by the
                // `receive` that finds nothing more, or the next wait.
                Wake::Events if self.has_messages() => return Ok(Wake::Events),
                Wake::Events => continue,
                Wake::Timeout if !left.is_zero() && slice < left => continue,
                wake => return Ok(wake),
            }
        }
    }

    fn has_messages(&self) -> bool {
        self.batches.has_samples().unwrap_or(false)
            || self.eval_results.has_samples().unwrap_or(false)
            || self.renders.has_samples().unwrap_or(false)
    }
}
