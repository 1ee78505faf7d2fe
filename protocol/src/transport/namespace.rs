//! Run isolation: every run has its own iceoryx2 prefix
//! (`transport.iceoryx2_prefix` + run id + `_`), so its files in `/dev/shm`
//! and `/tmp/iceoryx2` cannot meet another run's. This module is the one
//! owner of that rule: scripts and tests list and remove a run's files
//! through [`RunFiles`] (`learner run-files`), never by a pattern of their own.

use std::path::{Path, PathBuf};

use iceoryx2::config::Config as IoxConfig;
use iceoryx2::prelude::*;

use super::run_id::RunId;
use crate::config::TransportConfig;

/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// The iceoryx2 file prefix of `run`: `<iceoryx2_prefix><run>_`.
pub fn run_prefix(transport: &TransportConfig, run: &RunId) -> String {
    format!("{}{}_", transport.iceoryx2_prefix, run)
}

/// The iceoryx2 configuration of `run`: iceoryx2's built-in defaults (no
/// config file is searched, so every process agrees) with the run's prefix.
pub fn iceoryx2_config(transport: &TransportConfig, run: &RunId) -> IoxConfig {
    let mut config = IoxConfig::default();
    let prefix = run_prefix(transport, run);
    // Both parts were checked to be short and made of [A-Za-z0-9_-] (the run id without `_`).
    config.global.prefix = FileName::new(prefix.as_bytes()).expect("a checked prefix is a valid file name");
    config
}

/// The files of one run that are on disk now: its shared memory in
/// [`SHM_DIR`] and its node and service files under iceoryx2's root folder
/// (`/tmp/iceoryx2`), each named with the run's prefix ([`run_prefix`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunFiles {
    /// Shared-memory files (`/dev/shm/<prefix><run>_*`).
    pub shared_memory: Vec<PathBuf>,
    /// Files and folders under iceoryx2's root folder whose name starts
    /// with the prefix (the run's end mark, [`RunEndMark`], among them).
    pub iceoryx2: Vec<PathBuf>,
}

impl RunFiles {
    /// The files of `run` on disk now.
    pub fn of(transport: &TransportConfig, run: &RunId) -> Self {
        let prefix = run_prefix(transport, run);
        let root = PathBuf::from(iceoryx2_config(transport, run).global.root_path().to_string());
        Self {
            shared_memory: named_with(Path::new(SHM_DIR), &prefix, false),
            iceoryx2: named_with(&root, &prefix, true),
        }
    }

    /// The number of files and folders found.
    pub fn len(&self) -> usize {
        self.shared_memory.len() + self.iceoryx2.len()
    }

    /// True if none is left.
    pub fn is_empty(&self) -> bool {
        self.shared_memory.is_empty() && self.iceoryx2.is_empty()
    }

    /// Removes every one of them (for a launcher once every process of the
    /// run has ended); returns how many could not be removed.
    pub fn remove(&self) -> usize {
        let shm = self.shared_memory.iter().filter(|p| std::fs::remove_file(p).is_err()).count();
        let iox = self
            .iceoryx2
            .iter()
            .filter(|p| if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) }.is_err())
            .count();
        shm + iox
    }
}

/// The entries under `folder` (and, if `deep`, under its subfolders) whose
/// name starts with `prefix`; a matching folder is listed, not entered.
fn named_with(folder: &Path, prefix: &str, deep: bool) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(folder) else { return found };
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        } else if deep && entry.file_type().is_ok_and(|t| t.is_dir()) {
            found.extend(named_with(&path, prefix, true));
        }
    }
    found.sort();
    found
}

/// The folder of the runs' end marks, inside iceoryx2's root folder (so the
/// systemd units' `ReadWritePaths=` already allow it).
const ENDED_FOLDER: &str = "grasp-ended";

/// The mark that run `run` was told to stop: a small file that outlives
/// every process of the run, so that an actor that joins after the
/// learner's stop (a restart after the learner has gone) learns that the
/// run ended instead of waiting `training.learner_gone_timeout_s` for a
/// learner that will not come. The learner sets it when it sends the stop
/// and clears it when it connects (a resumed run is not over), an actor
/// that receives the stop sets it on its own host too (an actor on another
/// host then sees it there), and a launcher removes it with the run's
/// other files ([`RunFiles`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunEndMark {
    path: PathBuf,
}

impl RunEndMark {
    /// The mark of `run`: `<iceoryx2 root>/grasp-ended/<prefix><run>`.
    pub fn of(transport: &TransportConfig, run: &RunId) -> Self {
        let root = PathBuf::from(iceoryx2_config(transport, run).global.root_path().to_string());
        Self { path: root.join(ENDED_FOLDER).join(run_prefix(transport, run)) }
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True if the run was told to stop and no learner has connected since.
    pub fn is_set(&self) -> bool {
        self.path.exists()
    }

    /// Marks the run as told to stop (owner-only folder and file).
    pub fn set(&self) -> std::io::Result<()> {
        use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
        if let Some(folder) = self.path.parent() {
            std::fs::DirBuilder::new().recursive(true).mode(0o700).create(folder)?;
        }
        std::fs::OpenOptions::new().write(true).create(true).truncate(true).mode(0o600).open(&self.path).map(drop)
    }

    /// Removes the mark (nothing to do if it is not set).
    pub fn clear(&self) -> std::io::Result<()> {
        match std::fs::remove_file(&self.path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        }
    }
}
