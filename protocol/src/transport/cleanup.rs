//! Crashed processes: iceoryx2 marks a node whose process is gone as dead,
//! but something must remove its resources (shared memory, service and
//! port files). Every port runs [`Cleaner::run_if_due`] while it waits,
//! every `transport.cleanup_interval_ms`, so survivors clean up after a
//! `kill -9` and a restarted process finds usable services; nobody needs to
//! touch `/dev/shm` or `/tmp/iceoryx2` by hand.
//!
//! A cleanup checks every node of the run (a file open and lock test each),
//! so N actors each cleaning every interval cost N² checks per interval: at
//! 128 actors on 2 cores that took half of every idle actor's time and
//! starved the learner (docs/scale.md). An actor among N therefore spreads
//! its cleanups out ([`Cleaner::spread_over`]): one every N intervals, so
//! the actors together still clean about once per interval and a dead
//! learner is still seen by all of them within about one interval (any
//! cleanup removes it for everyone). The learner cleans every interval.

use std::time::{Duration, Instant};

use iceoryx2::config::Config as IoxConfig;
use iceoryx2::prelude::*;

use crate::config::TransportConfig;

use super::namespace::{iceoryx2_config, SHM_DIR};
use super::run_id::RunId;

/// Runs dead-node cleanup at a fixed interval.
#[derive(Debug)]
pub struct Cleaner {
    config: IoxConfig,
    interval: Duration,
    /// Cleanups are `spread` intervals apart ([`Cleaner::spread_over`]).
    spread: u32,
    next_due: Instant,
    cleaned: u64,
}

impl Cleaner {
    /// A cleaner for the run whose iceoryx2 config is `config`, cleaning every `interval`.
    pub fn new(config: IoxConfig, interval: Duration) -> Self {
        Self { config, interval, spread: 1, next_due: Instant::now(), cleaned: 0 }
    }

    /// From the next cleanup on, one every `peers` intervals (at least
    /// one): what one of `peers` processes that share the duty does.
    pub fn spread_over(&mut self, peers: usize) {
        self.spread = u32::try_from(peers.max(1)).unwrap_or(u32::MAX);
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
        self.next_due = Instant::now() + self.interval * self.spread;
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

/// For a process whose ports of `run` are dropped (a clean exit): removes
/// dead processes' resources and, when no node of the run is left, the
/// run's node-counter segment (`/dev/shm/<prefix><run>_*.global_mgmt`),
/// which iceoryx2 keeps by design; so a run whose processes all ended
/// leaves nothing in `/dev/shm`. A process that joins at that moment
/// creates the segment anew. Returns the files removed.
///
/// A [`RunNode`](super::node::RunNode) does this when dropped, so ports
/// need no call; a process that removed dead nodes of a run without opening
/// one (a supervisor after a crash) calls it.
pub fn remove_run_leftovers(transport: &TransportConfig, run: &RunId) -> usize {
    remove_leftovers(&iceoryx2_config(transport, run), run)
}

/// [`remove_run_leftovers`] for the run whose iceoryx2 config is `config`.
pub(super) fn remove_leftovers(config: &IoxConfig, run: &RunId) -> usize {
    Node::<ipc::Service>::try_cleanup_dead_nodes(config);
    let census = node_census(config);
    if !census.alive.is_empty() || !census.dead.is_empty() || census.other > 0 {
        return 0;
    }
    let prefix = config.global.prefix.to_string();
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else { return 0 };
    let mut removed = 0;
    for entry in entries.filter_map(Result::ok) {
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_node_counter_of(&name, &prefix) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    if removed > 0 {
        tracing::debug!(run = %run, removed, "removed the run's last iceoryx2 segment");
    }
    removed
}

/// `<prefix><40 hex digits>_node.<version>.global_mgmt`: the run's own
/// counter, not that of a run whose id merely starts with this one's.
fn is_node_counter_of(name: &str, prefix: &str) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else { return false };
    rest.len() > 40
        && rest.as_bytes()[..40].iter().all(u8::is_ascii_hexdigit)
        && rest[40..].starts_with("_node.")
        && rest.ends_with(".global_mgmt")
}

#[cfg(test)]
mod tests {
    use super::{is_node_counter_of, Cleaner, Duration};

    #[test]
    fn a_cleaner_shared_by_n_peers_cleans_every_n_intervals() {
        // Regression: 128 actors each cleaning every interval spent half
        // their time checking each other's nodes (docs/scale.md).
        let config = iceoryx2::config::Config::default();
        let mut cleaner = Cleaner::new(config, Duration::from_secs(10));
        assert!(cleaner.time_until_due().is_zero(), "the first cleanup is due at once");
        cleaner.spread_over(4);
        cleaner.run_now();
        assert!(cleaner.time_until_due() > Duration::from_secs(30), "{:?}", cleaner.time_until_due());
        cleaner.spread_over(0);
        cleaner.run_now();
        let due = cleaner.time_until_due();
        assert!(due > Duration::from_secs(5) && due <= Duration::from_secs(10), "alone: every interval, {due:?}");
    }

    #[test]
    fn only_the_runs_own_node_counter_matches() {
        let hash = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5";
        assert!(is_node_counter_of(&format!("grasp_r1_{hash}_node.0_9_3.global_mgmt"), "grasp_r1_"));
        assert!(!is_node_counter_of(&format!("grasp_r1_x_{hash}_node.0_9_3.global_mgmt"), "grasp_r1_"));
        assert!(!is_node_counter_of(&format!("grasp_r1_{hash}_ab.data"), "grasp_r1_"));
    }
}
