//! Security of a running training (a learner and an actor, real processes):
//! the run's shared memory and iceoryx2 files, and every file of the run
//! directory, are readable by their owner only; neither process has a
//! network socket (TCP, UDP or raw, IPv4 or IPv6) open, so nothing listens.

use std::collections::BTreeSet;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::Path;
use std::time::Duration;

use grasp_protocol::run_dir::RunDir;
use grasp_tests::{iterations_done, run_file_prefix, start_actor, start_learner, tiny_training_config, unique_run_id};

const LIMIT: Duration = Duration::from_secs(240);

/// Paths below `root` (itself included) whose mode gives group or others any access.
fn open_to_others(root: &Path, filter: &dyn Fn(&Path) -> bool) -> Vec<String> {
    let mut bad = Vec::new();
    let mut stack = vec![root.to_owned()];
    while let Some(p) = stack.pop() {
        let Ok(meta) = std::fs::symlink_metadata(&p) else { continue };
        if filter(&p) && meta.permissions().mode() & 0o077 != 0 {
            bad.push(format!("{} {:o}", p.display(), meta.permissions().mode() & 0o777));
        }
        if meta.is_dir() {
            stack.extend(std::fs::read_dir(&p).unwrap().filter_map(Result::ok).map(|e| e.path()));
        }
    }
    bad
}

/// Socket inodes a process has open.
fn socket_inodes(pid: u32) -> BTreeSet<u64> {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .filter_map(Result::ok)
        .filter_map(|e| std::fs::read_link(e.path()).ok())
        .filter_map(|l| l.to_str()?.strip_prefix("socket:[")?.strip_suffix(']')?.parse().ok())
        .collect()
}

/// Inodes of the host's network sockets (TCP, UDP, raw; IPv4 and IPv6).
fn network_socket_inodes() -> BTreeSet<u64> {
    let mut out = BTreeSet::new();
    for table in ["tcp", "tcp6", "udp", "udp6", "raw", "raw6"] {
        let Ok(text) = std::fs::read_to_string(format!("/proc/net/{table}")) else { continue };
        for line in text.lines().skip(1) {
            if let Some(inode) = line.split_whitespace().nth(9).and_then(|i| i.parse().ok()) {
                out.insert(inode);
            }
        }
    }
    out
}

#[test]
fn a_runs_files_are_owner_only_and_no_process_opens_a_network_socket() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[("ppo.total_iterations", "6")]);
    let run = unique_run_id("security");
    let run_dir = dir.path().join("run");
    let mut learner = start_learner("learner", dir.path(), &config, &run, &run_dir, &[]);
    let mut actor = start_actor("actor-0", dir.path(), &config, &run, 0);
    learner.wait_for_stdout(LIMIT, "iteration 2", |out| iterations_done(out) >= 2);

    // Sockets: the processes have some (iceoryx2's Unix datagram sockets), none of them a network one.
    let network = network_socket_inodes();
    for (name, pid) in [("learner", learner.pid()), ("actor", actor.pid())] {
        let ours = socket_inodes(pid);
        let open: Vec<&u64> = ours.intersection(&network).collect();
        eprintln!("{name}: {} sockets, {} of them network sockets", ours.len(), open.len());
        assert!(open.is_empty(), "{name} has network sockets open: inodes {open:?}");
    }

    // Shared memory and iceoryx2's files of this run: owner only.
    let prefix = run_file_prefix(&config, &run);
    let of_run = |p: &Path| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&prefix));
    let shm: Vec<_> = std::fs::read_dir("/dev/shm").unwrap().filter_map(Result::ok).map(|e| e.path()).collect();
    assert!(shm.iter().any(|p| of_run(p)), "the run has shared memory");
    for p in shm.iter().filter(|p| of_run(p)) {
        let mode = std::fs::metadata(p).unwrap().permissions().mode();
        assert_eq!(mode & 0o077, 0, "{} is open to others: {:o}", p.display(), mode & 0o777);
    }
    let bad = open_to_others(Path::new("/tmp/iceoryx2"), &|p| of_run(p));
    assert!(bad.is_empty(), "iceoryx2 files of the run open to others: {bad:?}");
    // iceoryx2's folders (they name runs and nodes), where this user owns
    // them, and the folders of this run's nodes: owner only too.
    let me = std::fs::metadata(dir.path()).unwrap().uid();
    let root = Path::new("/tmp/iceoryx2");
    let node_ids: Vec<String> = std::fs::read_dir(root.join("nodes"))
        .unwrap()
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            Some(name.strip_prefix(&prefix)?.strip_suffix(".node_monitor")?.to_owned())
        })
        .collect();
    assert!(!node_ids.is_empty(), "the run's nodes are listed in /tmp/iceoryx2/nodes");
    let mut folders = vec![root.to_owned(), root.join("nodes"), root.join("services")];
    folders.extend(node_ids.iter().map(|id| root.join("nodes").join(id)));
    for folder in folders {
        let Ok(meta) = std::fs::metadata(&folder) else { continue };
        if meta.uid() == me {
            let mode = meta.permissions().mode();
            assert_eq!(mode & 0o077, 0, "{} is open to others: {:o}", folder.display(), mode & 0o777);
        }
    }

    assert_eq!(learner.wait(LIMIT), Some(0), "{}", learner.stderr());
    assert_eq!(actor.wait(LIMIT), Some(0), "{}", actor.stderr());
    // Every file of the run directory: checkpoints, metrics, batches, plots, summary.
    let bad = open_to_others(&run_dir, &|_| true);
    assert!(bad.is_empty(), "run files open to others: {bad:?}");
    assert!(RunDir::new(&run_dir).summary().exists() && RunDir::new(&run_dir).checkpoints().exists());
}
