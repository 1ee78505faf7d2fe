//! `systemd-analyze verify` on `deploy/systemd/`: the learner unit, the
//! actor template (instances 0 and 1) and the target. The units name the
//! installed paths (`/opt/grasp/bin`, `/etc/grasp/grasp.env`); the test
//! points them at this build's binaries and a copy of `grasp.env.example`
//! in a temporary folder, and verifies them there. Skipped, with a printed
//! reason, where `systemd-analyze` is missing.

use std::process::Command;

use grasp_tests::{binary, repo_root};

#[test]
fn systemd_units_pass_systemd_analyze_verify() {
    if Command::new("systemd-analyze").arg("--version").output().is_err() {
        eprintln!("skipped: systemd-analyze is not installed on this machine");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let source = repo_root().join("deploy/systemd");
    let bin = binary("learner").parent().unwrap().to_owned();
    let env = dir.path().join("grasp.env");
    std::fs::copy(source.join("grasp.env.example"), &env).unwrap();
    for name in ["grasp-learner.service", "grasp-actor@.service", "grasp.target"] {
        let text = std::fs::read_to_string(source.join(name)).unwrap();
        let text = text
            .replace("/opt/grasp/bin", &bin.display().to_string())
            .replace("/etc/grasp/grasp.env", &env.display().to_string());
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    std::fs::copy(dir.path().join("grasp-actor@.service"), dir.path().join("grasp-actor@0.service")).unwrap();
    std::fs::copy(dir.path().join("grasp-actor@.service"), dir.path().join("grasp-actor@1.service")).unwrap();
    let units: Vec<_> = ["grasp-learner.service", "grasp-actor@0.service", "grasp-actor@1.service", "grasp.target"]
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
