//! The `actor` binary from the outside: its JSON summary, its trace file, and
//! exit status 2 with a message naming what is wrong for bad input.

use std::process::Command;
use std::time::Duration;

use grasp_protocol::sweep::Knob;
use grasp_tests::{binary, config_path, run_with_watchdog, ConfigEdit};

fn actor(args: &[&str]) -> std::process::Output {
    run_with_watchdog(Command::new(binary("actor")).args(args), Duration::from_secs(120))
}

#[test]
fn eval_prints_one_json_summary_and_writes_a_trace() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.jsonl");
    let config = config_path("report.toml");
    let out = actor(&[
        "eval",
        "--config",
        config.to_str().unwrap(),
        "--policy",
        "scripted",
        "--episodes",
        "2",
        "--seed",
        "3",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    for key in ["episodes", "successes", "success_rate", "mean_return", "mean_length"] {
        assert!(summary.get(key).is_some(), "missing `{key}` in {summary}");
    }
    assert_eq!(summary["episodes"], 2);

    let text = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let steps: f64 = summary["mean_length"].as_f64().unwrap() * 2.0;
    assert_eq!(lines.len() as f64, steps, "one trace line per control step");
    let first = &lines[0];
    for key in [
        "episode",
        "step",
        "time_s",
        "joint_angles_rad",
        "flange_pose_base",
        "tool_point_m",
        "end_effector_pose",
        "cuboid_pose",
        "reward",
        "terminal",
        "truncated",
        "end",
        "info",
    ] {
        assert!(first.get(key).is_some(), "trace line lacks `{key}`: {first}");
    }
    assert_eq!(first["joint_angles_rad"].as_array().unwrap().len(), 6);
    assert_eq!(first["cuboid_pose"]["quaternion_xyzw"].as_array().unwrap().len(), 4);
    assert!(first["info"]["contacts"].get("cuboid_end_effector").is_some());
    assert_eq!(lines.last().unwrap()["episode"], 1);
}

#[test]
fn a_config_with_an_unknown_key_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let bad = ConfigEdit::report().add("physics.wobble", "1").write(&dir.path().join("bad.toml"));
    let out = actor(&["eval", "--config", bad.to_str().unwrap(), "--policy", "zero", "--episodes", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("physics.wobble"), "{stderr}");
}

#[test]
fn a_missing_config_file_exits_2_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.toml");
    let out = actor(&["eval", "--config", missing.to_str().unwrap(), "--policy", "zero"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.toml"));
}

#[test]
fn a_bad_command_line_exits_2() {
    let out = actor(&["eval", "--policy", "zero"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--config"));
    let config = config_path("report.toml");
    let out = actor(&["eval", "--config", config.to_str().unwrap(), "--policy", "no-such-policy"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-policy"));
}

#[test]
fn json_logs_are_one_object_per_line() {
    let config = config_path("report.toml");
    let out = actor(&[
        "eval",
        "--config",
        config.to_str().unwrap(),
        "--policy",
        "zero",
        "--episodes",
        "1",
        "--log-format",
        "json",
    ]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    let line = stderr.lines().next().expect("a log line");
    let v: serde_json::Value = serde_json::from_str(line).expect("a JSON log line");
    assert!(v.get("level").is_some() && v.get("timestamp").is_some(), "{v}");
}

/// Writes a policy file in the report preset's layout whose mean action
/// turns the collar at `omega` rad/s and stands still along y: the network's
/// weights are zero but the output layer's bias.
fn constant_policy_file(dir: &std::path::Path, omega: f32) -> std::path::PathBuf {
    use grasp_protocol::config::Config;
    use grasp_protocol::policy::PolicySnapshot;
    let config = Config::load(&config_path("report.toml")).unwrap();
    let layout = config.ppo.policy_layout(config.observation.preset.dim());
    let mut weights = vec![0.0f32; layout.param_count()];
    let bias = layout
        .tensors()
        .into_iter()
        .rfind(|t| t.name.contains("bias") && t.len == 2)
        .expect("an output bias of the action's size");
    weights[bias.offset + 1] = omega;
    let snapshot = PolicySnapshot::from_parts(layout, weights, None, 7).unwrap();
    let path = dir.join("policy.safetensors");
    snapshot.save(&path).unwrap();
    path
}

#[test]
fn eval_runs_a_learned_policy_from_a_weights_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = constant_policy_file(dir.path(), 0.5);
    let trace = dir.path().join("trace.jsonl");
    let config = config_path("report.toml");
    let out = actor(&[
        "eval",
        "--config",
        config.to_str().unwrap(),
        "--policy",
        file.to_str().unwrap(),
        "--episodes",
        "1",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The deterministic policy acts with the network's mean: here its output bias.
    let first: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(&trace).unwrap().lines().next().unwrap()).unwrap();
    assert_eq!(first["info"]["action"]["omega_rad_s"], 0.5);
    assert_eq!(first["info"]["action"]["v_y_m_s"], 0.0);
}

#[test]
fn a_corrupt_weights_file_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = constant_policy_file(dir.path(), 0.0);
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let config = config_path("report.toml");
    let out =
        actor(&["eval", "--config", config.to_str().unwrap(), "--policy", file.to_str().unwrap(), "--episodes", "1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("policy.safetensors"));
}

#[test]
fn sweep_prints_one_line_per_friction_and_the_learner_draws_them() {
    let dir = tempfile::tempdir().unwrap();
    let config = config_path("fast.toml");
    let out = actor(&[
        "sweep",
        "--config",
        config.to_str().unwrap(),
        "--policy",
        "scripted",
        "--label",
        "scripted",
        "--friction",
        "0.3,0.7",
        "--episodes",
        "2",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let points: Vec<grasp_protocol::sweep::SweepPoint> =
        text.lines().map(|l| serde_json::from_str(l).expect("each line is a sweep point")).collect();
    assert_eq!(
        points.iter().map(|p| (p.knob, p.value)).collect::<Vec<_>>(),
        [(Knob::Friction, 0.3), (Knob::Friction, 0.7)]
    );
    assert!(points.iter().all(|p| p.label == "scripted" && p.totals.episodes == 2));
    let lines = dir.path().join("sweep.jsonl");
    std::fs::write(&lines, &text).unwrap();
    let png = dir.path().join("sweep.png");
    let out = run_with_watchdog(
        Command::new(binary("learner")).args([
            "plot-sweep",
            "--input",
            lines.to_str().unwrap(),
            "--output",
            png.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
}

#[test]
fn a_sweep_friction_the_config_refuses_exits_2_naming_it_before_any_episode() {
    let config = config_path("fast.toml");
    let out = actor(&[
        "sweep",
        "--config",
        config.to_str().unwrap(),
        "--policy",
        "scripted",
        "--label",
        "x",
        "--friction",
        "0.7,-0.5",
        "--episodes",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--friction") && stderr.contains("-0.5"), "{stderr}");
    assert!(out.stdout.is_empty(), "no point may run before every friction is checked");
}

#[test]
fn a_control_knob_sweep_refuses_a_value_naming_its_flag_and_key_and_takes_one_knob_only() {
    let config = config_path("fast.toml");
    let sweep = |knob_args: &[&str]| {
        let mut args = vec!["sweep", "--config", config.to_str().unwrap(), "--policy", "scripted", "--label", "x"];
        args.extend_from_slice(knob_args);
        args.extend_from_slice(&["--episodes", "1"]);
        actor(&args)
    };
    let out = sweep(&["--action-delay", "0.02,2.5"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--action-delay") && stderr.contains("action_delay_s") && stderr.contains("2.5"),
        "{stderr}"
    );
    assert!(out.stdout.is_empty(), "no point may run before every value is checked");
    let out = sweep(&["--joint-acceleration-limit", "5,-1"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--joint-acceleration-limit") && stderr.contains("joint_acceleration_limit_rad_s2"),
        "{stderr}"
    );
    let out = sweep(&["--friction", "0.5", "--action-delay", "0.01"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("cannot be used with"), "{stderr}");
    let out = sweep(&[]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--friction") && stderr.contains("--action-delay"), "one knob is required: {stderr}");
}

/// `--render FILE.gif`: the episodes as one animated GIF of the report
/// preset's size, each episode's start and one frame per control step.
#[test]
fn eval_renders_its_episodes_as_one_gif() {
    let dir = tempfile::tempdir().unwrap();
    let gif_path = dir.path().join("pick.gif");
    let config = config_path("report.toml");
    let out = actor(&[
        "eval",
        "--config",
        config.to_str().unwrap(),
        "--policy",
        "scripted",
        "--episodes",
        "2",
        "--render",
        gif_path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    let steps = summary["length_sum_steps"].as_u64().unwrap();
    let bytes = std::fs::read(&gif_path).unwrap();
    let mut decoder = gif::DecodeOptions::new().read_info(bytes.as_slice()).expect("a GIF");
    assert_eq!((decoder.width(), decoder.height()), (480, 360));
    let mut frames = 0;
    while decoder.read_next_frame().expect("every frame decodes").is_some() {
        frames += 1;
    }
    assert_eq!(frames, steps + 2, "each episode's start and one frame per control step");
    assert!(bytes.len() < 2 * (2 << 20), "at most 2 MB per episode: {} bytes", bytes.len());
}

/// A `--render` path that cannot be written exits 2 naming it, before any
/// episode runs (no summary, no "evaluating" log line).
#[test]
fn an_unwritable_render_path_exits_2_naming_it_before_any_episode() {
    let dir = tempfile::tempdir().unwrap();
    let config = config_path("report.toml");
    // A folder that does not exist, and a folder where the file should be
    // (root may write anywhere, so no permission bits are tried).
    for path in [dir.path().join("no-such-folder").join("pick.gif"), dir.path().to_owned()] {
        let out = run_with_watchdog(
            Command::new(binary("actor")).env("RUST_LOG", "info").args([
                "eval",
                "--config",
                config.to_str().unwrap(),
                "--policy",
                "scripted",
                "--episodes",
                "50",
                "--render",
                path.to_str().unwrap(),
            ]),
            Duration::from_secs(120),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(path.to_str().unwrap()) && stderr.contains("--render"), "{stderr}");
        assert!(out.stdout.is_empty(), "no summary: no episode ran");
        assert!(!stderr.contains("evaluating"), "no episode ran: {stderr}");
    }
}
