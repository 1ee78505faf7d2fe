//! `deploy/two_hosts.sh` (debug binaries): one training across two hosts
//! made of network, mount and UTS namespaces on this machine, joined by a
//! veth pair, their actors meeting the learner only through `grasp-tunnel`
//! over zenoh. The script checks the run (batches from both hosts, the
//! hosts they name, `verify-run`, the tunnels' reports, nothing left
//! behind) and prints `two_hosts ok` last only if every check held; these
//! tests assert its lines again, and where a host is kept out, the cause
//! its tunnel's report names. They need root and namespaces
//! (CI has both): without them the script exits 2 and the tests fail,
//! never pass silently. TLS certificates are made here with `openssl`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use grasp_tests::{binary, repo_root, run_with_watchdog, tiny_training_config};

/// The script's own watchdog; the test's is a backstop above it.
const SCRIPT_TIMEOUT_S: u64 = 400;

/// `two_hosts.sh` on a 40-iteration tiny training in `dir`, with `extra`
/// flags: long enough that host B's actor, which starts once host A's
/// tunnel is up, always joins before the end (with 12, a run on a busy
/// machine once ended on host A's batches alone).
fn two_hosts(dir: &Path, extra: &[String]) -> (Output, String) {
    two_hosts_with(dir, &[("ppo.total_iterations", "40")], "40", extra)
}

/// `two_hosts.sh` for a host B that is to be kept out: host A trains 40
/// tiny iterations, long enough that host B's tunnel (which probes a link
/// 3 s after it found no peer) meets host A's still listening; with 12,
/// host A could end first and the probe would find nothing there.
fn kept_out_run(dir: &Path, extra: &[String]) -> (Output, String) {
    two_hosts_with(dir, &[("ppo.total_iterations", "40")], "40", extra)
}

/// One two-host run at a time: each is a learner, two actors and two
/// tunnels in namespaces, and on 2 cores several at once starve each
/// other's timing (a host B that joins after a short run ended, a stop that
/// reaches host B after its wait), which is no fault of the code under test.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// `two_hosts.sh` on a tiny training with config `overrides`, `iterations`, `extra` flags.
fn two_hosts_with(dir: &Path, overrides: &[(&str, &str)], iterations: &str, extra: &[String]) -> (Output, String) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let config = tiny_training_config(dir, overrides);
    let bin = binary("grasp-tunnel").parent().expect("the binaries' folder").to_owned();
    let out = run_with_watchdog(
        Command::new("bash")
            .arg(repo_root().join("deploy/two_hosts.sh"))
            .arg("--bin")
            .arg(&bin)
            .arg("--config")
            .arg(&config)
            .args(["--iterations", iterations, "--timeout", &SCRIPT_TIMEOUT_S.to_string()])
            .arg("--run-dir")
            .arg(dir.join("run"))
            .args(extra),
        Duration::from_secs(SCRIPT_TIMEOUT_S + 120),
    );
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    eprintln!("two_hosts.sh:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    (out, stdout)
}

fn lines(stdout: &str) -> HashMap<&str, &str> {
    stdout.lines().filter_map(|l| l.split_once(' ')).collect()
}

fn count(lines: &HashMap<&str, &str>, key: &str) -> u64 {
    lines.get(key).and_then(|v| v.parse().ok()).unwrap_or(0)
}

fn assert_whole_run(out: &Output, stdout: &str) {
    assert!(out.status.success(), "two_hosts.sh failed ({:?}):\n{stdout}", out.status);
    assert_eq!(stdout.lines().last(), Some("two_hosts ok"), "{stdout}");
    let lines = lines(stdout);
    assert!(count(&lines, "remote_batches") > 0, "{stdout}");
    assert!(count(&lines, "local_batches") > 0, "{stdout}");
    assert_eq!(lines.get("actor_hosts"), Some(&"0@host-a,1@host-b"), "{stdout}");
    assert_eq!(lines.get("host_a_tunnel_link"), Some(&"connected"), "{stdout}");
    assert_eq!(lines.get("host_b_tunnel_link"), Some(&"connected"), "{stdout}");
    assert_eq!(lines.get("verify_run"), Some(&"ok"), "{stdout}");
    assert_eq!(lines.get("namespaces_left"), Some(&"0"), "{stdout}");
    assert_eq!(lines.get("shm_files_left"), Some(&"0"), "{stdout}");
    let latency: f64 = lines.get("remote_batch_latency_ms_p50").and_then(|v| v.parse().ok()).expect("a latency");
    assert!(latency.is_finite() && latency > 0.0, "{stdout}");
}

#[test]
fn a_training_across_two_namespaced_hosts_uses_batches_of_both() {
    let dir = tempfile::tempdir().unwrap();
    let (out, stdout) = two_hosts(dir.path(), &[]);
    assert_whole_run(&out, &stdout);
}

/// Regression (issue 20): a remote batch waited for the tunnels' poll of
/// `tunnel.poll_period_ms`. With a poll once a minute, a training whose every
/// batch, weights and stop crosses both tunnels still ends within the
/// watchdog: the wake-ups (a local send's notification, an arrival from
/// zenoh) carry them, not the poll. Both tunnels were woken from both sides.
#[test]
fn the_tunnels_carry_each_message_on_its_wake_up_not_on_their_poll() {
    let dir = tempfile::tempdir().unwrap();
    let overrides = [("ppo.total_iterations", "40"), ("tunnel.poll_period_ms", "60000")];
    let (out, stdout) = two_hosts_with(dir.path(), &overrides, "40", &[]);
    assert_whole_run(&out, &stdout);
    let lines = lines(&stdout);
    for host in ["a", "b"] {
        for wakeups in ["local_wakeups", "remote_wakeups"] {
            assert!(count(&lines, &format!("host_{host}_tunnel_{wakeups}")) > 0, "{host} {wakeups}: {stdout}");
        }
    }
}

/// A certificate authority in `dir/name`: its certificate, and one host
/// certificate and key it signed for both hosts' veth addresses.
fn certificates(dir: &Path, name: &str) -> [PathBuf; 3] {
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).unwrap();
    let run = |args: &[&str]| {
        let out = Command::new("openssl").args(args).current_dir(&folder).output();
        let out = out.expect("openssl is installed (Debian/Ubuntu: apt-get install openssl)");
        assert!(out.status.success(), "openssl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    let ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"];
    run(&[
        &["req", "-x509"],
        &ec[..],
        &["-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=grasp-test-ca"],
    ]
    .concat());
    run(&[&["req"], &ec[..], &["-keyout", "host.key", "-out", "host.csr", "-subj", "/CN=grasp-test-host"]].concat());
    std::fs::write(
        folder.join("ext.cnf"),
        "subjectAltName=IP:10.77.0.1,IP:10.77.0.2\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature\n\
         extendedKeyUsage=serverAuth,clientAuth\n",
    )
    .unwrap();
    run(&[
        "x509",
        "-req",
        "-in",
        "host.csr",
        "-CA",
        "ca.pem",
        "-CAkey",
        "ca.key",
        "-CAcreateserial",
        "-out",
        "host.pem",
        "-days",
        "2",
        "-extfile",
        "ext.cnf",
    ]);
    [folder.join("ca.pem"), folder.join("host.pem"), folder.join("host.key")]
}

fn tls_flags(flag: &str, [ca, cert, key]: &[PathBuf; 3]) -> Vec<String> {
    let mut flags = Vec::new();
    for (name, path) in [("--tls-root-ca", ca), ("--tls-cert", cert), ("--tls-key", key)] {
        flags.extend([flag.to_owned(), name.to_owned(), flag.to_owned(), path.display().to_string()]);
    }
    flags
}

/// zenoh's TLS between the tunnels, with certificates made here: the run
/// is whole, its endpoint is tls/.
#[test]
fn the_tunnels_carry_the_training_over_tls_with_certificates_from_one_ca() {
    let dir = tempfile::tempdir().unwrap();
    let certs = certificates(dir.path(), "ca");
    let (out, stdout) = two_hosts(dir.path(), &tls_flags("--tunnel-arg", &certs));
    assert_whole_run(&out, &stdout);
    let lines = lines(&stdout);
    assert_eq!(lines.get("host_a_tunnel_tls"), Some(&"true"), "{stdout}");
    assert_eq!(lines.get("host_b_tunnel_tls"), Some(&"true"), "{stdout}");
    // Host B's tunnel connected to a tls/ endpoint (its `started` log record).
    let log = std::fs::read_to_string(dir.path().join("run/host-b/logs/tunnel.log")).unwrap();
    let started = log
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|r| r["event"] == "started")
        .unwrap_or_else(|| panic!("no started record: {log}"));
    assert!(started["connect"].as_str().is_some_and(|c| c.contains("\"tls/10.77.0.1:")), "{started}");
}

/// Host B's certificate is signed by another CA (and so it does not trust
/// host A's): the TLS handshake fails, so no batch of host B's reaches the
/// learner and the script says so (the learner's host still trains and
/// ends). Host B's tunnel names the cause: host A's certificate failed its
/// checks, and no peer ever connected.
#[test]
fn a_host_whose_certificate_another_ca_signed_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ours = certificates(dir.path(), "ca");
    let theirs = certificates(dir.path(), "other-ca");
    let mut flags = tls_flags("--tunnel-arg", &ours);
    flags.extend(tls_flags("--host-b-tunnel-arg", &theirs));
    flags.extend(["--host-b-wait".to_owned(), "3".to_owned()]);
    let (out, stdout) = kept_out_run(dir.path(), &flags);
    assert_host_b_was_kept_out(&out, &stdout, "another CA");
    assert!(stdout.contains("no batch from host-b's actor was used"), "{stdout}");
    let lines = lines(&stdout);
    assert_eq!(lines.get("host_b_tunnel_link"), Some(&"no_peer"), "{stdout}");
    assert_eq!(lines.get("host_b_tunnel_peers_max"), Some(&"0"), "{stdout}");
    assert_eq!(lines.get("host_b_tunnel_refusal_cause"), Some(&"tls_peer_certificate"), "{stdout}");
}

/// The run failed its two-host check (exit 1) because nothing of host B
/// reached the learner, while host A trained and left nothing behind.
fn assert_host_b_was_kept_out(out: &std::process::Output, stdout: &str, case: &str) {
    assert_eq!(out.status.code(), Some(1), "{case}: {stdout}");
    let lines = lines(stdout);
    assert_eq!(lines.get("host_a_exit_status"), Some(&"0"), "{case}: {stdout}");
    assert_eq!(count(&lines, "remote_batches"), 0, "{case}: {stdout}");
    assert!(count(&lines, "local_batches") > 0, "{case}: {stdout}");
    assert_eq!(lines.get("namespaces_left"), Some(&"0"), "{case}: {stdout}");
}

/// A fault on host B mid-run: the script waits for 2 of host B's batches,
/// makes the fault, waits until 2 more of host B's batches were used (it
/// rejoined) and stops the learner with SIGTERM; the run must hold
/// together (`verify-run`) and host B's actor end on the learner's stop.
///
/// Batch queues of 1: regression for host B's tunnel that blocked for good
/// on its own subscriber when host A's batches queued during the cut came
/// at once (more than its queue holds) once the link was back; on CI with
/// queues of 4 it happened now and then, with 1 in every run.
fn fault_run(fault: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let overrides = [
        ("ppo.total_iterations", "300"),
        ("tunnel.remote_actor_timeout_s", "3.0"),
        ("transport.batch_queue_per_actor", "1"),
    ];
    let (out, stdout) = two_hosts_with(dir.path(), &overrides, "300", &["--fault".to_owned(), fault.to_owned()]);
    assert!(out.status.success(), "two_hosts.sh --fault {fault} failed ({:?}):\n{stdout}", out.status);
    assert_eq!(stdout.lines().last(), Some("two_hosts ok"), "{stdout}");
    let lines = lines(&stdout);
    assert_eq!(lines.get("fault"), Some(&fault), "{stdout}");
    assert_eq!(lines.get("host_a_exit_status"), Some(&"130"), "{stdout}");
    assert_eq!(lines.get("host_b_exit_status"), Some(&"0"), "{stdout}");
    assert!(count(&lines, "remote_batches_after_fault") >= 2, "{stdout}");
    assert_eq!(lines.get("verify_run"), Some(&"ok"), "{stdout}");
    assert_eq!(lines.get("namespaces_left"), Some(&"0"), "{stdout}");
    stdout
}

/// Host B's link down until the learner trained 2 iterations without it
/// (longer than `tunnel.remote_actor_timeout_s`): the learner trains on
/// with host A's actor meanwhile, host B's rejoins.
#[test]
fn a_network_cut_of_host_b_leaves_training_going_and_host_b_rejoins() {
    let stdout = fault_run("link-down");
    assert!(count(&lines(&stdout), "local_batches_during_fault") > 0, "{stdout}");
}

/// `kill -9` of host B's tunnel: run_local.sh starts it again, host B's
/// actor waits for it (it neither crashes nor exits) and rejoins.
#[test]
fn a_killed_tunnel_is_started_again_and_its_hosts_actor_rejoins() {
    let stdout = fault_run("kill-tunnel");
    assert!(lines(&stdout).contains_key("fault_killed_tunnel_pid"), "{stdout}");
}

/// Host B runs another run id, or a config with another observation preset
/// (another protocol fingerprint): its tunnel's zenoh namespace differs, so
/// nothing of it reaches host A's learner (which trains on and ends). The
/// tunnels did connect, but each says no peer shares its namespace.
#[test]
fn a_host_of_another_run_or_fingerprint_is_kept_apart() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("b")).unwrap();
    let other_preset = grasp_tests::write_test_config(&dir.path().join("b"), &[("observation.preset", "\"report\"")]);
    for flags in [
        vec!["--host-b-run-id".to_owned(), grasp_tests::unique_run_id("other")],
        vec!["--host-b-config".to_owned(), other_preset.display().to_string()],
    ] {
        let run = tempfile::tempdir().unwrap();
        let mut flags = flags;
        flags.extend(["--host-b-wait".to_owned(), "2".to_owned()]);
        let (out, stdout) = kept_out_run(run.path(), &flags);
        assert_host_b_was_kept_out(&out, &stdout, &format!("{flags:?}"));
        let lines = lines(&stdout);
        for host in ["a", "b"] {
            let link = lines.get(format!("host_{host}_tunnel_link").as_str());
            assert_eq!(link, Some(&"no_shared_namespace"), "{flags:?}, host {host}: {stdout}");
            assert_eq!(count(&lines, &format!("host_{host}_tunnel_peers_max")), 1, "{flags:?}: {stdout}");
        }
    }
}
