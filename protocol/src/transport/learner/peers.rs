//! The learner's view of its peers: which actors are alive (iceoryx2's
//! node list), whether a tunnel is here, who joined; and serving late
//! joiners the newest weights and control message.

use std::collections::BTreeSet;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use super::LearnerPort;
use crate::transport::cleanup::node_census;
use crate::transport::node::{actor_id_of_node, TUNNEL_NODE_NAME};
use crate::transport::services::event;

impl LearnerPort {
    /// Actor ports currently connected (publishers on `batches`; a crashed
    /// one counts until it is cleaned).
    pub fn connected_actors(&self) -> usize {
        self.services.batches.dynamic_config().number_of_publishers()
    }

    /// The ids of this run's actors whose processes are alive now, from
    /// iceoryx2's node list (actor nodes are named `actor-<id>`). A
    /// `kill -9`ed actor drops out as soon as its process is gone (iceoryx2
    /// then lists its node as dead), before its resources are cleaned; a
    /// restarted one is back once it connected. Unlike
    /// [`connected_actors`](Self::connected_actors) this is not a read of
    /// shared memory: it scans iceoryx2's node folder and opens each of the
    /// run's nodes' small files (0.3 ms with three nodes, measured by
    /// `tests/tests/ipc_live_actors.rs`), so call it once per collection
    /// round, not per batch.
    pub fn live_actor_ids(&self) -> BTreeSet<u32> {
        node_census(self.node.config()).alive.iter().filter_map(|name| actor_id_of_node(name)).collect()
    }

    /// True if a tunnel to other hosts is alive on this host (its node is
    /// listed): actors may then be remote, out of the node list's sight.
    pub fn tunnel_present(&self) -> bool {
        node_census(self.node.config()).alive.iter().any(|n| n == TUNNEL_NODE_NAME)
    }

    /// How many times actors joined (wake-ups that a process joined, also
    /// from other hosts through a tunnel, where the node list cannot show
    /// them); a process that joined may not have been asked for anything yet.
    pub fn joins(&self) -> u64 {
        self.joins
    }

    /// Serves actors that joined since the last call (they get the newest
    /// weights and control history), connects to their batch publishers,
    /// and removes dead processes' resources when due. Non-blocking. [`wait`](Self::wait) and
    /// [`receive`](Self::receive) do this too; a learner busy elsewhere
    /// (a long PPO update) should call it every
    /// `transport.cleanup_interval_ms` or so, since iceoryx2 hands a late
    /// subscriber its history only when the publisher acts.
    pub fn poll(&mut self) {
        if self.cleaner.run_if_due() > 0 {
            self.serve_late_joiners();
        }
        self.handle_events();
        self.connect_publishers();
    }

    /// Connects to new actors' batch publishers. Until the subscriber has
    /// connected, an actor whose queue is full cannot wait for room:
    /// iceoryx2 drops the batch instead, to avoid a deadlock.
    pub(super) fn connect_publishers(&self) {
        if let Err(e) = self.batches.update_connections() {
            tracing::warn!(error = ?e, "connecting to new batch publishers failed");
        }
    }

    /// Subscribers of the weights (actors and others; a crashed one counts
    /// until it is cleaned).
    pub fn weights_subscribers(&self) -> usize {
        self.services.weights.dynamic_config().number_of_subscribers()
    }

    /// Handles pending wake-ups without blocking (joins).
    pub(super) fn handle_events(&mut self) {
        let mut joined = false;
        if let Err(e) = self.wakeup.drain(&mut |id| joined |= id == event::PEER_JOINED) {
            tracing::debug!(error = %e, "draining wake-ups failed");
        }
        if joined {
            self.joins += 1;
            self.serve_late_joiners();
        }
    }

    /// Connects to actors that joined since the last call, delivers the
    /// newest weights and control message to them now, and wakes them.
    pub fn serve_late_joiners(&self) {
        // First connect to their batch publishers: once served, they publish.
        self.connect_publishers();
        if let Err(e) = self.weights.update_connections() {
            tracing::warn!(error = ?e, "connecting new weights subscribers failed");
        }
        if let Err(e) = self.control.update_connections() {
            tracing::warn!(error = ?e, "connecting new control subscribers failed");
        }
        self.notify_actors(event::WEIGHTS);
    }
}
