//! The `learner` binary: runs without LD_LIBRARY_PATH (build.rs's rpath),
//! `train` writes its artefacts and refuses a used run directory with exit
//! status 2 and a message naming it, `bench`'s lines are the JSON
//! `deploy/bench.sh` expects (checked for shape, never for speed).

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::{learner, run, short_config, train_demo};
use grasp_learner::run_dir::RunDir;

#[test]
fn train_writes_artefacts_and_refuses_a_used_run_dir() {
    let dir = tempfile::tempdir().unwrap();
    let config = short_config(dir.path(), &[]);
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
    let metrics = std::fs::read_to_string(RunDir::new(&run_dir).metrics()).unwrap();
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
    let config = short_config(dir.path(), &[("ppo.run.checkpoint_every_iterations", toml::Value::Integer(2))]);
    let run_dir = dir.path().join("run");
    let train = |resume: bool| train_demo(&config, &run_dir, resume);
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

/// Regression: `--iterations`, `--seed` and `--target-success-rate` changed
/// the config behind the loader's back, and checkpoints recorded the changed
/// config, so `--resume` worked only with the same flags given again. The
/// run directory's run.json now records them: a resume without flags
/// continues with them, and a flag given with `--resume` replaces its own.
#[test]
fn resume_needs_no_repeated_flags_and_new_flags_replace_the_recorded_ones() {
    let dir = tempfile::tempdir().unwrap();
    let config = short_config(dir.path(), &[]);
    let run_dir = dir.path().join("run");
    let train = |extra: &[&str]| {
        let mut c = learner();
        c.arg("train").arg("--config").arg(&config).arg("--run-dir").arg(&run_dir);
        c.args(["--source", "demo-point-reach"]).args(extra);
        run(&mut c)
    };
    assert!(train(&["--iterations", "2", "--seed", "5"]).status.success());
    let record = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(RunDir::new(&run_dir).record()).unwrap()).unwrap()
    };
    assert_eq!(record()["overrides"], serde_json::json!({"total_iterations": 2, "seed": 5}));
    // No flags: the recorded seed and iterations apply (the run is already done).
    assert!(train(&["--resume"]).status.success(), "resume without the flags");
    assert_eq!(std::fs::read_to_string(RunDir::new(&run_dir).metrics()).unwrap().lines().count(), 2);
    // A longer run: --iterations replaces the recorded 2, the seed stays.
    assert!(train(&["--resume", "--iterations", "3"]).status.success());
    assert_eq!(std::fs::read_to_string(RunDir::new(&run_dir).metrics()).unwrap().lines().count(), 3);
    let r = record();
    assert_eq!(r["overrides"], serde_json::json!({"total_iterations": 3, "seed": 5}));
    assert_eq!(r["resumes"].as_array().unwrap().len(), 2);
    // Another seed is another run: refused, naming the section.
    let out = train(&["--resume", "--seed", "6"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("another config") && stderr.contains("ppo"), "{stderr}");
}

#[test]
fn config_get_prints_a_dotted_key_for_scripts_and_names_a_missing_one() {
    let report = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
    let get = |key: &str| run(learner().args(["config", "get", key, "--config"]).arg(&report));
    let out = get("transport.iceoryx2_prefix");
    assert!(out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stdout), "grasp_\n", "strings print bare");
    assert_eq!(String::from_utf8_lossy(&get("ppo.run.checkpoint_every_iterations").stdout), "10\n");
    // A list's item by its index (what two_hosts.sh reads the tunnel's port from).
    let config = grasp_protocol::config::Config::load(&report).unwrap();
    assert_eq!(String::from_utf8_lossy(&get("tunnel.listen.0").stdout), format!("{}\n", config.tunnel.listen[0]));
    assert_eq!(get("tunnel.listen.99").status.code(), Some(2), "no such item");
    let out = get("ppo.no_such_key");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no key `ppo.no_such_key`"));
}

#[test]
fn export_policy_writes_the_checkpoints_policy_and_names_a_missing_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let config = short_config(dir.path(), &[]);
    let run_dir = dir.path().join("run");
    assert!(train_demo(&config, &run_dir, false).status.success());
    let checkpoint = run_dir.join("checkpoints/iteration-00000004.safetensors");
    let policy = dir.path().join("policy.safetensors");
    let out = run(learner().args(["export-policy", "--checkpoint"]).arg(&checkpoint).arg("--output").arg(&policy));
    assert!(out.status.success());
    let exported = grasp_protocol::policy::PolicySnapshot::load(&policy).unwrap();
    assert_eq!(exported, grasp_protocol::policy::PolicySnapshot::load(&checkpoint).unwrap());
    assert!(
        std::fs::metadata(&policy).unwrap().len() < std::fs::metadata(&checkpoint).unwrap().len(),
        "the policy part only: no optimiser state"
    );

    let missing = dir.path().join("no-such.safetensors");
    let out = run(learner().args(["export-policy", "--checkpoint"]).arg(&missing).arg("--output").arg(&policy));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such.safetensors"));
}
