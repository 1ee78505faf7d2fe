//! Shared by the learner's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use grasp_learner::rollout::{Bootstrap, Fragment};
use grasp_protocol::config::Config;

/// `assets/config/report.toml`, loaded.
pub fn report_config() -> Config {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
    Config::load(&path).expect("report.toml loads")
}

/// The `learner` binary of this build, without LD_LIBRARY_PATH (its rpath finds libtorch).
pub fn learner() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_learner"));
    c.env_remove("LD_LIBRARY_PATH");
    c
}

/// report.toml with a short run (`ppo.total_iterations` 4) and each dotted
/// key of `edits` (`ppo.run.checkpoint_every_iterations`) set, written into
/// `dir`. Panics on a key report.toml does not have.
pub fn short_config(dir: &Path, edits: &[(&str, toml::Value)]) -> PathBuf {
    let report = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
    let mut config: toml::Table = std::fs::read_to_string(report).unwrap().parse().unwrap();
    let short = [("ppo.total_iterations", toml::Value::Integer(4))];
    for (key, value) in short.iter().chain(edits) {
        let (section, name) = key.rsplit_once('.').expect("a dotted key");
        let mut table = &mut config;
        for part in section.split('.') {
            table = table.get_mut(part).and_then(toml::Value::as_table_mut).expect("report.toml has the section");
        }
        *table.get_mut(name).unwrap_or_else(|| panic!("report.toml has no key {key}")) = value.clone();
    }
    let path = dir.join("short.toml");
    std::fs::write(&path, toml::to_string(&config).unwrap()).unwrap();
    path
}

/// Runs `c` to its end, echoing its stderr into the test's output.
pub fn run(c: &mut Command) -> Output {
    let out = c.output().expect("the learner starts");
    eprintln!("stderr:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

/// `learner train --config CONFIG --run-dir RUN_DIR --source demo-point-reach`,
/// with `--resume` if `resume`.
pub fn train_demo(config: &Path, run_dir: &Path, resume: bool) -> Output {
    let mut c = learner();
    c.arg("train").arg("--config").arg(config).arg("--run-dir").arg(run_dir);
    c.args(["--source", "demo-point-reach"]);
    if resume {
        c.arg("--resume");
    }
    run(&mut c)
}

/// One fragment of every kind of step (one-entry observations, no
/// privileged entries).
pub fn every_kind_of_step() -> Fragment {
    // Steps: 0 (continues), 1 (truncated, bootstrap 0.9), 2 (terminated),
    // 3 (fragment end, bootstrap 0.5).
    Fragment {
        actor_id: 0,
        continues_previous: true,
        observations: vec![0.1, 0.2, 0.3, 0.4],
        privileged: Vec::new(),
        actions: vec![0.0; 8],
        log_probs: vec![-1.0; 4],
        rewards: vec![1.0, 2.0, 3.0, 4.0],
        terminated: vec![false, false, true, false],
        truncated: vec![false, true, false, false],
        policy_versions: vec![0; 4],
        bootstraps: vec![Bootstrap { step: 1, observation: vec![0.9] }, Bootstrap { step: 3, observation: vec![0.5] }],
    }
}
