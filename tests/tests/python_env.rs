//! grasp_env, the task from Python (python/): each test runs one case of
//! `python/tests/test_grasp_env.py` with the package as `deploy/python.sh
//! --profile dev --unpacked` lays it out from the workspace's build
//! (`deploy/test.sh` sets `GRASP_PYTHON_ENV` to its PYTHONPATH; without it
//! the first test here runs it).
//!
//! The bit-for-bit cases replay a trace of `actor eval --trace` (the
//! committed robust policy on study seed 7) through the Python environment
//! and through its vector environment.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use grasp_tests::{binary, config_path, repo_root, run_with_watchdog};

/// grasp_env's PYTHONPATH, built once per test process.
fn python_path() -> &'static str {
    static PATH: OnceLock<String> = OnceLock::new();
    PATH.get_or_init(|| {
        if let Ok(path) = std::env::var("GRASP_PYTHON_ENV") {
            return path;
        }
        let out = run_with_watchdog(
            Command::new(repo_root().join("deploy/python.sh")).args(["--profile", "dev", "--unpacked"]),
            Duration::from_secs(1200),
        );
        assert!(out.status.success(), "deploy/python.sh failed:\n{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).expect("a path").trim().to_owned()
    })
}

/// A trace of the committed robust policy: 4 episodes of study seed 7.
fn trace(dir: &Path) -> PathBuf {
    let path = dir.join("trace.jsonl");
    let out = run_with_watchdog(
        Command::new(binary("actor"))
            .args(["eval", "--config"])
            .arg(config_path("robust.toml"))
            .arg("--policy")
            .arg(repo_root().join("assets/policies/robust.safetensors"))
            .args(["--episodes", "4", "--seed", "7", "--trace"])
            .arg(&path),
        Duration::from_secs(300),
    );
    assert!(out.status.success(), "actor eval failed:\n{}", String::from_utf8_lossy(&out.stderr));
    path
}

/// Runs `case` of the Python tests; panics with its output if it fails.
fn run_case(case: &str, trace: Option<&Path>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut command = Command::new("python3");
    command
        .arg("-S")
        .arg(repo_root().join("python/tests/test_grasp_env.py"))
        .arg(case)
        .arg("--config")
        .arg(config_path("robust.toml"))
        .args(["--seed", "7", "--out"])
        .arg(dir.path())
        .env("PYTHONPATH", python_path());
    if let Some(trace) = trace {
        command.arg("--trace").arg(trace);
    }
    let out = run_with_watchdog(&mut command, Duration::from_secs(600));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "case {case} failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains(&format!("ok {case}")), "case {case} did not say ok:\n{stdout}\n{stderr}");
    eprintln!("{stderr}");
    stderr.into_owned()
}

#[test]
fn gymnasiums_own_env_checker_passes() {
    run_case("check_env", None);
}

#[test]
fn the_same_seed_and_actions_give_actor_evals_episodes_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let said = run_case("trace_bit_for_bit", Some(&trace(dir.path())));
    assert!(said.contains("4 episodes"), "{said}");
}

#[test]
fn the_vector_environment_runs_actor_evals_episodes_interleaved_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let said = run_case("vector_matches_trace", Some(&trace(dir.path())));
    assert!(said.contains("4 episodes over 2 sub-environments"), "{said}");
}

#[test]
fn render_gives_rgb_frames_and_the_episode_as_a_gif() {
    run_case("render", None);
}

#[test]
fn bad_input_is_a_python_error_naming_its_cause() {
    run_case("bad_input", None);
}

/// ONNX Runtime's folder: `GRASP_ONNXRUNTIME` (`deploy/test.sh` sets it), or
/// what `deploy/peer/onnxruntime.sh` provides.
fn onnxruntime_folder() -> String {
    if let Ok(folder) = std::env::var("GRASP_ONNXRUNTIME") {
        return folder;
    }
    let out =
        run_with_watchdog(&mut Command::new(repo_root().join("deploy/peer/onnxruntime.sh")), Duration::from_secs(1200));
    assert!(out.status.success(), "deploy/peer/onnxruntime.sh failed:\n{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).expect("a path").trim().to_owned()
}

#[test]
fn the_readmes_python_example_runs_the_committed_robust_policy_through_onnx_runtime() {
    let example = repo_root().join("python/examples/onnx_episode.py");
    let code = std::fs::read_to_string(&example).unwrap();
    let readme = std::fs::read_to_string(repo_root().join("README.md")).unwrap();
    assert!(readme.contains(&code), "README.md does not show {} as it is", example.display());
    assert!(code.lines().count() <= 12, "the example grew past ten lines or so");

    // Its paths are relative: run it where assets/ and robust.onnx are.
    let dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(repo_root().join("assets"), dir.path().join("assets")).unwrap();
    let out = run_with_watchdog(
        Command::new(binary("learner"))
            .args(["export-policy", "--checkpoint"])
            .arg(repo_root().join("assets/policies/robust.safetensors"))
            .arg("--config")
            .arg(config_path("robust.toml"))
            .arg("--onnx")
            .arg(dir.path().join("robust.onnx")),
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "export-policy failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let out = run_with_watchdog(
        Command::new("python3")
            .arg("-S")
            .arg(&example)
            .current_dir(dir.path())
            .env("PYTHONPATH", format!("{}:{}", python_path(), onnxruntime_folder())),
        Duration::from_secs(300),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "the example failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    // Study seed 7's first episode: the committed policy picks it (actor eval agrees).
    assert!(stdout.starts_with("success "), "{stdout}");
    let gif = std::fs::read(dir.path().join("episode.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
}
