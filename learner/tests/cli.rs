//! The `learner` binary: runs without LD_LIBRARY_PATH (build.rs's rpath),
//! `train` writes its artefacts and refuses a used run directory with exit
//! status 2 and a message naming it, `bench`'s lines are the JSON
//! `deploy/bench.sh` expects (checked for shape, never for speed).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn learner() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_learner"));
    c.env_remove("LD_LIBRARY_PATH");
    c
}

/// report.toml with a short run, written into `dir`.
fn short_config(dir: &Path) -> PathBuf {
    let report = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
    let text = std::fs::read_to_string(report).unwrap();
    let text = text.replacen("total_iterations = 1000", "total_iterations = 4", 1);
    assert!(text.contains("total_iterations = 4"));
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(c: &mut Command) -> Output {
    let out = c.output().expect("the learner starts");
    eprintln!("stderr:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

#[test]
fn train_writes_artefacts_and_refuses_a_used_run_dir() {
    let dir = tempfile::tempdir().unwrap();
    let config = short_config(dir.path());
    let run_dir = dir.path().join("run");
    let args = |c: &mut Command| {
        c.arg("train")
            .arg("--config")
            .arg(&config)
            .arg("--run-dir")
            .arg(&run_dir)
            .args(["--source", "demo-point-reach"]);
    };
    let mut c = learner();
    args(&mut c);
    let out = run(&mut c);
    assert!(out.status.success());
    let metrics = std::fs::read_to_string(run_dir.join("metrics.jsonl")).unwrap();
    assert_eq!(metrics.lines().count(), 4);
    assert!(run_dir.join("checkpoints/iteration-00000004.json").exists());
    assert!(run_dir.join("plots/return.png").exists());

    let mut c = learner();
    args(&mut c);
    let out = run(&mut c);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("already holds a run") && stderr.contains("--resume"), "{stderr}");

    let mut c = learner();
    args(&mut c);
    c.arg("--resume");
    assert!(run(&mut c).status.success(), "resuming a finished run is a no-op");
}

#[test]
fn bench_prints_the_two_json_lines() {
    let report = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
    let out = run(learner().arg("bench").arg("--config").arg(report));
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert_eq!(lines[0]["name"], "ppo_iteration_ms");
    assert_eq!(lines[0]["unit"], "ms");
    assert_eq!(lines[1]["name"], "ppo_samples_per_s");
    for l in &lines {
        assert!(l["value"].as_f64().is_some_and(|v| v.is_finite() && v > 0.0), "{l}");
    }
}

#[test]
fn resume_with_a_corrupt_newest_checkpoint_exits_2_naming_the_newest_good_one() {
    let dir = tempfile::tempdir().unwrap();
    let config = short_config(dir.path());
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(&config, text.replacen("checkpoint_every_iterations = 10", "checkpoint_every_iterations = 2", 1))
        .unwrap();
    let run_dir = dir.path().join("run");
    let train = |resume: bool| {
        let mut c = learner();
        c.arg("train").arg("--config").arg(&config).arg("--run-dir").arg(&run_dir);
        c.args(["--source", "demo-point-reach"]);
        if resume {
            c.arg("--resume");
        }
        run(&mut c)
    };
    assert!(train(false).status.success());
    let newest = run_dir.join("checkpoints/iteration-00000004.json");
    let text = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &text[..text.len() / 3]).unwrap();
    let out = train(true);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("iteration-00000004.json") && stderr.contains("truncated"), "{stderr}");
    assert!(stderr.contains("the newest good checkpoint is") && stderr.contains("iteration-00000002.json"), "{stderr}");
}
