//! Nodes: each process of a run opens one [`RunNode`] under the run's
//! iceoryx2 prefix ([`super::namespace`]), which leaves nothing behind when
//! the run's last one is dropped; and the node names that tell a learner,
//! an actor and a tunnel apart.

use core::ops::Deref;

use iceoryx2::config::Config as IoxConfig;
use iceoryx2::prelude::*;

use crate::config::TransportConfig;

use super::cleanup::remove_leftovers;
use super::error::NodeOpenError;
use super::namespace::{iceoryx2_config, run_prefix};
use super::run_id::RunId;

/// The learner's node name.
pub const LEARNER_NODE_NAME: &str = "learner";

/// The node name of a host's tunnel (`grasp-tunnel`).
pub const TUNNEL_NODE_NAME: &str = "tunnel";

/// The node name of actor `actor_id`: `actor-<id>`.
pub fn actor_node_name(actor_id: u32) -> String {
    format!("actor-{actor_id}")
}

/// The actor id of a node named by [`actor_node_name`]; `None` for other nodes.
pub fn actor_id_of_node(name: &str) -> Option<u32> {
    let id = name.strip_prefix("actor-")?;
    // Only the canonical spelling (no sign, no leading zero).
    id.parse().ok().filter(|n: &u32| n.to_string() == id)
}

/// This process's node of a run, used as the iceoryx2 [`Node`] it holds.
/// Dropped, it drops the node and then, if that was the run's last node,
/// removes the run's node-counter segment in `/dev/shm`, which iceoryx2
/// keeps by design ([`cleanup::remove_run_leftovers`](super::cleanup::remove_run_leftovers)):
/// a run whose processes all ended cleanly leaves nothing behind. Drop it
/// after the services and ports made on it.
#[derive(Debug)]
pub struct RunNode {
    node: Node<ipc::Service>,
    // Dropped after `node` (fields drop in declaration order): by then this
    // process's node is gone from the run's node list.
    _leftovers: LeftoverSweep,
}

impl Deref for RunNode {
    type Target = Node<ipc::Service>;

    fn deref(&self) -> &Node<ipc::Service> {
        &self.node
    }
}

/// Removes the run's leftovers when dropped.
#[derive(Debug)]
struct LeftoverSweep {
    config: IoxConfig,
    run: RunId,
}

impl Drop for LeftoverSweep {
    fn drop(&mut self) {
        remove_leftovers(&self.config, &self.run);
    }
}

/// Opens this process's node of `run`, named `name` (shown by
/// `iox2 node list`). Dead nodes of the run are cleaned on the way
/// (iceoryx2 does that on node creation).
pub fn open_node(transport: &TransportConfig, run: &RunId, name: &str) -> Result<RunNode, NodeOpenError> {
    quiet_iceoryx2_logs();
    let config = iceoryx2_config(transport, run);
    let node_name =
        NodeName::new(name).map_err(|_| NodeOpenError::Name { name: name.to_owned(), run: run.to_string() })?;
    let node =
        NodeBuilder::new().name(&node_name).config(&config).create::<ipc::Service>().map_err(|cause| {
            NodeOpenError::Create { run: run.to_string(), prefix: run_prefix(transport, run), cause }
        })?;
    restrict_directories(&config);
    Ok(RunNode { node, _leftovers: LeftoverSweep { config, run: run.clone() } })
}

/// iceoryx2 makes its files owner-only but its folders (`/tmp/iceoryx2`,
/// its `nodes/` and `services/`, one folder per node) group-readable
/// (0750), which shows the group the names of the runs and nodes. This
/// process's own folders among them are made owner-only (0700); iceoryx2
/// works on with that (its processes of a run share one user).
fn restrict_directories(config: &IoxConfig) {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let folder = |p: &Path| std::path::PathBuf::from(p.to_string());
    let nodes = folder(&config.global.node_dir());
    let mut folders = vec![folder(config.global.root_path()), nodes.clone(), folder(&config.global.service_dir())];
    if let Ok(entries) = std::fs::read_dir(&nodes) {
        folders.extend(entries.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.is_dir()));
    }
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    for folder in folders {
        let Ok(meta) = std::fs::symlink_metadata(&folder) else { continue };
        let mode = meta.mode();
        if meta.is_dir() && meta.uid() == me && mode & 0o077 != 0 {
            if let Err(e) = std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(mode & 0o700)) {
                tracing::debug!(folder = %folder.display(), error = %e, "cannot make an iceoryx2 folder owner-only");
            }
        }
    }
}

/// iceoryx2 logs to the console at `Info` by default, and its warnings
/// dump whole port structures (kilobytes per line) for harmless states
/// such as a listener's full wake-up queue (it has wake-ups pending then).
/// grasp logs through tracing, so only iceoryx2's errors are kept unless
/// `IOX2_LOG_LEVEL` says otherwise (`IOX2_LOG_LEVEL=warn` to see them all).
fn quiet_iceoryx2_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actor_node_names_give_back_their_id_and_no_other_node_does() {
        for id in [0, 7, 255, u32::MAX] {
            assert_eq!(actor_id_of_node(&actor_node_name(id)), Some(id));
        }
        for other in [LEARNER_NODE_NAME, "forger-1", "actor-", "actor-01", "actor-+1", "actor--1", "actor-1x"] {
            assert_eq!(actor_id_of_node(other), None, "{other}");
        }
    }
}
