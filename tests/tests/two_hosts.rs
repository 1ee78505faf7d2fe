//! `deploy/two_hosts.sh` (debug binaries): one training across two hosts
//! made of network, mount and UTS namespaces on this machine, joined by a
//! veth pair, their actors meeting the learner only through `grasp-tunnel`
//! over zenoh. The script checks the run (batches from both hosts, the
//! hosts named in `batches.jsonl` and the learner's log, `verify-run`,
//! nothing left behind) and prints `two_hosts ok` last only if every check
//! held; this test asserts its lines again. It needs root and namespaces
//! (CI has both): without them the script exits 2 and the test fails,
//! never passes silently.

use std::collections::HashMap;
use std::process::Command;
use std::time::Duration;

use grasp_tests::{binary, repo_root, run_with_watchdog, tiny_training_config};

/// The script's own watchdog; the test's is a backstop above it.
const SCRIPT_TIMEOUT_S: u64 = 400;

#[test]
fn a_training_across_two_namespaced_hosts_uses_batches_of_both() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[("ppo.total_iterations", "12")]);
    let bin = binary("grasp-tunnel").parent().expect("the binaries' folder").to_owned();
    let out = run_with_watchdog(
        Command::new("bash")
            .arg(repo_root().join("deploy/two_hosts.sh"))
            .arg("--bin")
            .arg(&bin)
            .arg("--config")
            .arg(&config)
            .args(["--iterations", "12", "--timeout", &SCRIPT_TIMEOUT_S.to_string()])
            .arg("--run-dir")
            .arg(dir.path().join("run")),
        Duration::from_secs(SCRIPT_TIMEOUT_S + 120),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("two_hosts.sh:\n{stdout}\n{stderr}");
    assert!(out.status.success(), "two_hosts.sh failed ({:?}):\n{stdout}\n{stderr}", out.status);
    assert_eq!(stdout.lines().last(), Some("two_hosts ok"), "{stdout}");
    let lines: HashMap<&str, &str> = stdout.lines().filter_map(|l| l.split_once(' ')).collect();
    let count = |key: &str| -> u64 { lines.get(key).and_then(|v| v.parse().ok()).unwrap_or(0) };
    assert!(count("remote_batches") > 0, "{stdout}");
    assert!(count("local_batches") > 0, "{stdout}");
    assert_eq!(lines.get("learner_log_hosts"), Some(&"0@host-a,1@host-b"), "{stdout}");
    assert_eq!(lines.get("verify_run"), Some(&"ok"), "{stdout}");
    assert_eq!(lines.get("namespaces_left"), Some(&"0"), "{stdout}");
    assert_eq!(lines.get("shm_files_left"), Some(&"0"), "{stdout}");
    let latency: f64 = lines.get("remote_batch_latency_ms_p50").and_then(|v| v.parse().ok()).expect("a latency");
    assert!(latency.is_finite() && latency > 0.0, "{stdout}");
}
