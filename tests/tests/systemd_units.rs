//! `systemd-analyze verify` on `deploy/systemd/`: the learner unit, the
//! actor template (instances 0 and 1) and the target. The units name the
//! installed paths (`/opt/grasp/bin`, `/etc/grasp/grasp.env`); the test
//! points them at this build's binaries and a copy of `grasp.env.example`
//! in a temporary folder, and verifies them there. Fails, saying how to
//! install it, where `systemd-analyze` is missing.

use std::process::Command;

use grasp_tests::{binary, repo_root};

#[test]
fn systemd_units_pass_systemd_analyze_verify() {
    // CI has it; a missing one is a failure, never a silent pass.
    let version = Command::new("systemd-analyze").arg("--version").output();
    assert!(
        version.is_ok_and(|o| o.status.success()),
        "systemd-analyze is not installed: the units cannot be verified. Install it \
         (Debian/Ubuntu: `apt-get install systemd`, which provides /usr/bin/systemd-analyze)"
    );
    let dir = tempfile::tempdir().unwrap();
    let source = repo_root().join("deploy/systemd");
    let bin = binary("learner").parent().unwrap().to_owned();
    let env = dir.path().join("grasp.env");
    std::fs::copy(source.join("grasp.env.example"), &env).unwrap();
    for name in ["grasp-learner.service", "grasp-actor@.service", "grasp-tunnel.service", "grasp.target"] {
        let text = std::fs::read_to_string(source.join(name)).unwrap();
        let text = text
            .replace("/opt/grasp/bin", &bin.display().to_string())
            .replace("/etc/grasp/grasp.env", &env.display().to_string());
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    std::fs::copy(dir.path().join("grasp-actor@.service"), dir.path().join("grasp-actor@0.service")).unwrap();
    std::fs::copy(dir.path().join("grasp-actor@.service"), dir.path().join("grasp-actor@1.service")).unwrap();
    let units: Vec<_> = [
        "grasp-learner.service",
        "grasp-actor@0.service",
        "grasp-actor@1.service",
        "grasp-tunnel.service",
        "grasp.target",
    ]
    .iter()
    .map(|n| dir.path().join(n))
    .collect();
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .args(&units)
        .env("SYSTEMD_UNIT_PATH", format!("{}:", dir.path().display()))
        .output()
        .expect("systemd-analyze runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("systemd-analyze verify:\n{stderr}");
    assert!(out.status.success(), "systemd-analyze verify failed:\n{stderr}");
    // Every unit line it complains about is one of ours.
    let ours: Vec<&str> = stderr.lines().filter(|l| l.contains("grasp")).collect();
    assert!(ours.is_empty(), "systemd-analyze complains about the grasp units:\n{}", ours.join("\n"));
}

/// The `Key=value` settings of a unit file's `[Service]` section.
fn service_settings(text: &str) -> Vec<(String, String)> {
    let mut in_service = false;
    let mut out = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_service = line == "[Service]";
        } else if in_service && !line.starts_with('#') {
            if let Some((k, v)) = line.split_once('=') {
                out.push((k.trim().to_owned(), v.trim().to_owned()));
            }
        }
    }
    out
}

/// Checked on the text, so it runs where systemd is missing too.
#[test]
fn the_units_run_as_an_unprivileged_user_with_owner_only_files_and_open_no_socket() {
    let source = repo_root().join("deploy/systemd");
    for name in ["grasp-learner.service", "grasp-actor@.service", "grasp-tunnel.service"] {
        let text = std::fs::read_to_string(source.join(name)).unwrap();
        let settings = service_settings(&text);
        let get = |key: &str| settings.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        assert_eq!(get("User"), Some("grasp"), "{name}: runs as the unprivileged grasp user");
        assert_eq!(get("Group"), Some("grasp"), "{name}");
        assert_eq!(get("UMask"), Some("0077"), "{name}: files readable by their owner only");
        assert_eq!(get("NoNewPrivileges"), Some("yes"), "{name}");
        assert_eq!(get("CapabilityBoundingSet"), Some(""), "{name}: no capabilities");
        assert_eq!(get("RemoveIPC"), Some("no"), "{name}: iceoryx2's shared memory survives a unit's stop");
        assert_eq!(get("PrivateTmp"), Some("no"), "{name}: every unit sees the same /tmp/iceoryx2");
        for forbidden in ["DynamicUser", "AmbientCapabilities"] {
            assert!(get(forbidden).is_none(), "{name}: {forbidden} must not be set");
        }
        assert!(get("ExecStart").is_some_and(|e| !e.contains("sudo")), "{name}");
        assert!(!text.contains("ListenStream") && !text.contains("ListenDatagram"), "{name}: no socket");
    }
    // The tunnel listens only where its arguments say; in the example none,
    // so the config's tunnel.listen, which is loopback in the presets.
    let tunnel = std::fs::read_to_string(source.join("grasp-tunnel.service")).unwrap();
    assert!(service_settings(&tunnel).iter().any(|(k, v)| k == "ExecStart" && v.contains("$GRASP_TUNNEL_ARGS")));
    let env = std::fs::read_to_string(source.join("grasp.env.example")).unwrap();
    assert!(env.lines().any(|l| l == "GRASP_TUNNEL_ARGS="), "{env}");
    for preset in ["fast", "report", "robust"] {
        let path = repo_root().join(format!("assets/config/{preset}.toml"));
        let config = grasp_protocol::config::Config::load(&path).unwrap();
        assert!(config.tunnel.listen.iter().all(|e| e.contains("/127.0.0.1:")), "{preset}: {:?}", config.tunnel.listen);
    }
    // The crash policy: restarted on failure (a kill -9, exit 3), the learner with --resume-if-present.
    let learner = std::fs::read_to_string(source.join("grasp-learner.service")).unwrap();
    let settings = service_settings(&learner);
    assert!(settings.iter().any(|(k, v)| k == "Restart" && v == "on-failure"));
    assert!(settings.iter().any(|(k, v)| k == "ExecStart" && v.contains("--resume-if-present")));
    // Bad input (exit 2) is never restarted, by any unit (deploy/run_local.sh reads the same settings).
    for unit in ["grasp-learner.service", "grasp-actor@.service", "grasp-tunnel.service"] {
        let settings = service_settings(&std::fs::read_to_string(source.join(unit)).unwrap());
        assert!(settings.iter().any(|(k, v)| k == "RestartPreventExitStatus" && v == "2"), "{unit}: {settings:?}");
        assert!(settings.iter().any(|(k, v)| k == "RestartSec" && v.parse::<u32>().is_ok()), "{unit}: {settings:?}");
    }
}
