//! Crashed processes: iceoryx2 marks a node whose process is gone as dead,
//! but something must remove its resources (shared memory, service and
//! port files). Every port runs [`Cleaner::run_if_due`] while it waits,
//! every `transport.cleanup_interval_ms`, so survivors clean up after a
//! `kill -9` and a restarted process finds usable services; nobody needs to
//! touch `/dev/shm` or `/tmp/iceoryx2` by hand.

use std::time::{Duration, Instant};

use iceoryx2::config::Config as IoxConfig;
use iceoryx2::prelude::*;

/// Runs dead-node cleanup at a fixed interval.
#[derive(Debug)]
pub struct Cleaner {
    config: IoxConfig,
    interval: Duration,
    next_due: Instant,
    cleaned: u64,
}

impl Cleaner {
    /// A cleaner for the run whose iceoryx2 config is `config`.
    pub fn new(config: IoxConfig, interval: Duration) -> Self {
        Self { config, interval, next_due: Instant::now(), cleaned: 0 }
    }

    /// Time until the next cleanup is due (zero if due).
    pub fn time_until_due(&self) -> Duration {
        self.next_due.saturating_duration_since(Instant::now())
    }

    /// Cleans if the interval has passed; returns the dead nodes removed now.
    pub fn run_if_due(&mut self) -> u64 {
        if Instant::now() < self.next_due {
            return 0;
        }
        self.run_now()
    }

    /// Cleans now; returns the dead nodes removed.
    pub fn run_now(&mut self) -> u64 {
        self.next_due = Instant::now() + self.interval;
        let state = Node::<ipc::Service>::try_cleanup_dead_nodes(&self.config);
        if state.cleanups > 0 {
            tracing::info!(removed = state.cleanups, "removed the resources of dead processes");
        }
        if state.failed_cleanups > 0 {
            tracing::debug!(
                failed = state.failed_cleanups,
                "dead processes not cleaned yet (another process may be at it)"
            );
        }
        self.cleaned += state.cleanups;
        state.cleanups
    }

    /// Dead nodes this cleaner removed so far.
    pub fn cleaned(&self) -> u64 {
        self.cleaned
    }
}

/// The nodes of a run, by state.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeCensus {
    /// Names of the live nodes.
    pub alive: Vec<String>,
    /// Names of the dead nodes not cleaned yet.
    pub dead: Vec<String>,
    /// Nodes whose state could not be read.
    pub other: usize,
}

/// Lists the nodes of the run whose iceoryx2 config is `config`.
pub fn node_census(config: &IoxConfig) -> NodeCensus {
    let mut census = NodeCensus::default();
    let name = |details: &Option<iceoryx2::node::NodeDetails>| {
        details.as_ref().map(|d| d.name().to_string()).unwrap_or_else(|| "(unnamed)".into())
    };
    let listed = Node::<ipc::Service>::list(config, |state| {
        use iceoryx2::node::NodeView;
        match state {
            NodeState::Alive(view) => census.alive.push(name(view.details())),
            NodeState::Dead(view) => census.dead.push(name(view.details())),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => census.other += 1,
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        tracing::warn!(error = ?e, "cannot list the run's iceoryx2 nodes");
    }
    census
}
