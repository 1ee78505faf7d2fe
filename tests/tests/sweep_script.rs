//! `deploy/sweep.sh` with the debug binaries (`--bin`), one episode per
//! value: every knob's series run, each knob's points land in its own file
//! (friction in `sweep.jsonl`, the others in `sweep_KNOB.jsonl`) with its
//! plot, and a knob the script does not know is refused before anything runs.

use std::collections::BTreeSet;
use std::process::Command;
use std::time::Duration;

use grasp_protocol::sweep::{Knob, SweepPoint};
use grasp_tests::{binary, repo_root, run_with_watchdog};

fn sweep_sh(args: &[&str]) -> std::process::Output {
    let bin = binary("actor").parent().expect("the binaries' folder").to_owned();
    run_with_watchdog(
        Command::new("bash").arg(repo_root().join("deploy/sweep.sh")).arg("--bin").arg(bin).args(args),
        Duration::from_secs(600),
    )
}

#[test]
fn every_knob_gets_its_series_its_lines_and_its_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let out_s = out.to_str().unwrap();
    let run = sweep_sh(&[
        "--out",
        out_s,
        "--episodes",
        "1",
        "--friction",
        "0.5",
        "--joint-acceleration-limit",
        "20",
        "--action-delay",
        "0,0.016",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    for (knob, file, values, labels) in [
        (Knob::Friction, "sweep", vec![0.5], vec!["fast", "robust", "robust_fixed", "scripted", "scripted_robust"]),
        (
            Knob::JointAccelerationLimit,
            "sweep_joint_acceleration_limit",
            vec![20.0],
            vec!["fast", "robust", "robust_rtde", "scripted", "scripted_robust"],
        ),
        (
            Knob::ActionDelay,
            "sweep_action_delay",
            vec![0.0, 0.016],
            vec!["fast", "robust", "robust_rtde", "scripted", "scripted_robust"],
        ),
    ] {
        let text = std::fs::read_to_string(out.join(format!("{file}.jsonl"))).unwrap();
        let points: Vec<SweepPoint> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert!(points.iter().all(|p| p.knob == knob && p.totals.episodes == 1), "{file}: {text}");
        let got: BTreeSet<&str> = points.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(got, labels.iter().copied().collect(), "{file}'s series");
        for label in &labels {
            let at: Vec<f64> = points.iter().filter(|p| p.label == *label).map(|p| p.value).collect();
            assert_eq!(at, values, "{file}: {label}'s values");
        }
        assert!(std::fs::metadata(out.join(format!("{file}.png"))).unwrap().len() > 0, "{file}.png");
    }
}

#[test]
fn an_unknown_knob_is_refused_naming_the_known_ones_before_any_series_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let run = sweep_sh(&["--out", out.to_str().unwrap(), "--knobs", "friction,gravity"]);
    assert_eq!(run.status.code(), Some(2), "{}", String::from_utf8_lossy(&run.stderr));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("gravity") && stderr.contains("joint_acceleration_limit"), "{stderr}");
    assert!(!out.exists(), "nothing may run before the knobs are checked");
}

#[test]
fn an_unknown_arm_model_is_refused_naming_the_known_ones_before_any_series_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let run = sweep_sh(&["--out", out.to_str().unwrap(), "--arm", "hydraulic"]);
    assert_eq!(run.status.code(), Some(2), "{}", String::from_utf8_lossy(&run.stderr));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("--arm: torque_servo or velocity, not 'hydraulic'"), "{stderr}");
    assert!(!out.exists(), "nothing may run before the arm model is checked");
}
