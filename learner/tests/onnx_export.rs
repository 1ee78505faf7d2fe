//! `learner export-policy --onnx`: ONNX Runtime (PyPI's `onnxruntime`, as
//! `deploy/peer/onnxruntime.sh` pins it) gives the committed policies'
//! actions as the actors' own forward pass does (their deterministic
//! action, the mean, clipped to `[control]`'s limits), to within 1e-5, on
//! observations spread over the normaliser's range and beyond its clip.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use grasp_protocol::config::Config;
use grasp_protocol::policy::PolicySnapshot;
use serde_json::{json, Value};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// ONNX Runtime's folder: `GRASP_ONNXRUNTIME` (`deploy/test.sh` sets it),
/// or what `deploy/peer/onnxruntime.sh` provides (installing it on first use).
fn onnxruntime_folder() -> PathBuf {
    if let Some(folder) = std::env::var_os("GRASP_ONNXRUNTIME") {
        return folder.into();
    }
    let script = repo().join("deploy/peer/onnxruntime.sh");
    let out = Command::new(&script).output().expect("deploy/peer/onnxruntime.sh starts");
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{} failed", script.display());
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}

/// ONNX Runtime's actions for `observations` under the model at `onnx`.
fn onnxruntime_actions(onnx: &Path, observations: &[Vec<f32>]) -> Value {
    use std::io::Write;
    let mut child = Command::new("python3")
        .arg("-S")
        .arg(repo().join("deploy/peer/onnx_actions.py"))
        .arg(onnx)
        .env("PYTHONPATH", onnxruntime_folder())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 starts");
    let request = json!({ "observations": observations }).to_string();
    child.stdin.take().unwrap().write_all(request.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "onnx_actions.py failed:\n{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Observations around the normaliser's statistics: mean + k·std for a
/// fixed pseudo-random k in [−3, 3] per entry, and rows far outside them
/// (±50 std: the normaliser's clip and the action clip both act).
fn observations(policy: &PolicySnapshot, rows: usize) -> Vec<Vec<f32>> {
    let dim = policy.layout().observation_dim;
    let (mean, std): (Vec<f64>, Vec<f64>) = match policy.normaliser() {
        Some(n) => (n.statistics.mean.clone(), n.statistics.var.iter().map(|v| v.sqrt().max(1e-3)).collect()),
        None => (vec![0.0; dim], vec![1.0; dim]),
    };
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out: Vec<Vec<f32>> =
        (0..rows).map(|_| (0..dim).map(|i| (mean[i] + (6.0 * uniform() - 3.0) * std[i]) as f32).collect()).collect();
    for sign in [-50.0, 50.0] {
        out.push((0..dim).map(|i| (mean[i] + sign * std[i]) as f32).collect());
    }
    out
}

fn export(policy: &Path, config: &Path, onnx: &Path) -> std::process::Output {
    common::learner()
        .args(["export-policy", "--checkpoint"])
        .arg(policy)
        .arg("--config")
        .arg(config)
        .arg("--onnx")
        .arg(onnx)
        .output()
        .expect("the learner starts")
}

fn check_policy(name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (policy_path, config_path) =
        (repo().join(format!("assets/policies/{name}.safetensors")), repo().join(format!("assets/config/{name}.toml")));
    let onnx = dir.path().join(format!("{name}.onnx"));
    let out = export(&policy_path, &config_path, &onnx);
    assert!(out.status.success(), "export-policy --onnx failed:\n{}", String::from_utf8_lossy(&out.stderr));

    let policy = PolicySnapshot::load(&policy_path).unwrap();
    let control = Config::load(&config_path).unwrap().control;
    let limits = [control.max_tool_speed_y_m_s, control.max_angular_speed_rad_s];
    let observations = observations(&policy, 200);
    let answer = onnxruntime_actions(&onnx, &observations);
    assert_eq!(answer["inputs"], json!(["observation"]), "{answer}");
    assert_eq!(answer["outputs"], json!(["action"]), "{answer}");
    let actions = answer["actions"].as_array().unwrap();
    assert_eq!(actions.len(), observations.len());
    let (mut worst, mut clipped) = (0.0f64, 0usize);
    for (row, (obs, onnx_action)) in observations.iter().zip(actions).enumerate() {
        // The actor's deterministic action: the mean, clipped as the controller clips it.
        let mean = policy.action_distribution(obs).unwrap().mean;
        for (i, m) in mean.iter().enumerate() {
            let ours = f64::from(*m).clamp(-limits[i], limits[i]);
            clipped += usize::from(ours != f64::from(*m));
            let theirs = onnx_action[i].as_f64().unwrap();
            let error = (ours - theirs).abs();
            worst = worst.max(error);
            assert!(error <= 1e-5, "{name}: row {row}, action {i}: ours {ours}, ONNX Runtime's {theirs}");
        }
    }
    eprintln!("{name}: largest difference {worst:e} over {} actions ({clipped} clipped)", 2 * actions.len());
    assert!(clipped > 0, "{name}: no observation reached the action clip; the test would not see it");
}

#[test]
fn onnx_runtime_gives_the_fast_policys_actions() {
    check_policy("fast");
}

#[test]
fn onnx_runtime_gives_the_robust_policys_actions() {
    check_policy("robust");
}

/// A config whose policy layout is not the policy's is refused, naming why.
#[test]
fn a_policy_of_another_config_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let onnx = dir.path().join("wrong.onnx");
    let out =
        export(&repo().join("assets/policies/fast.safetensors"), &repo().join("assets/config/robust.toml"), &onnx);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "bad input: {stderr}");
    assert!(stderr.contains("trained for another config"), "{stderr}");
    assert!(!onnx.exists(), "nothing written");
}
