//! The config loader names what is wrong: unknown keys, wrong types,
//! out-of-range values, missing keys and missing files.

use std::path::{Path, PathBuf};

use grasp_protocol::config::{Config, ConfigLoadError};

fn report_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml")).unwrap()
}

fn load_variant(dir: &Path, text: &str) -> Result<Config, ConfigLoadError> {
    let path: PathBuf = dir.join("variant.toml");
    std::fs::write(&path, text).unwrap();
    Config::load(&path)
}

#[test]
fn the_report_preset_loads_and_resolves_the_robot_description() {
    let config = Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml")).unwrap();
    assert!(config.scene.robot_urdf.exists(), "{}", config.scene.robot_urdf.display());
    assert_eq!(config.physics.dt_s(), 0.05 / 12.0);
}

/// Regression: `deploy/run_local.sh` passes the config by its absolute path,
/// so its checkpoints recorded `/…/assets/config/../urdf/ur10.urdf`; the
/// same file given to `verify-run` as `assets/config/fast.toml` resolved to
/// `assets/config/../urdf/ur10.urdf`, and the run was called inconsistent
/// ("sections that differ: scene"). One file, however reached, is one config.
#[test]
fn a_config_reached_by_a_relative_path_equals_the_same_file_reached_by_its_absolute_path() {
    let dir = tempfile::tempdir().unwrap();
    let config_dir = dir.path().join("assets/config");
    std::fs::create_dir_all(&config_dir).unwrap();
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/urdf");
    std::os::unix::fs::symlink(&urdf, dir.path().join("assets/urdf")).unwrap();
    std::fs::write(config_dir.join("report.toml"), report_text()).unwrap();
    let absolute = Config::load(&config_dir.join("report.toml")).unwrap();
    let with_dots = Config::load(&config_dir.join("../config/./report.toml")).unwrap();
    let relative = {
        // A path relative to the working directory, as a user types it.
        let cwd = std::env::current_dir().unwrap();
        let up = cwd.components().count() - 1;
        let mut rel = PathBuf::new();
        for _ in 0..up {
            rel.push("..");
        }
        Config::load(&rel.join(config_dir.strip_prefix("/").unwrap()).join("report.toml")).unwrap()
    };
    assert_eq!(absolute, with_dots);
    assert_eq!(absolute, relative);
    assert!(absolute.scene.robot_urdf.is_absolute() && absolute.scene.robot_urdf.exists());
    assert!(!absolute.scene.robot_urdf.components().any(|c| c == std::path::Component::ParentDir));
}

#[test]
fn an_unknown_key_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("[physics]\n", "[physics]\nsolver_iteratoins = 4\n");
    let err = load_variant(dir.path(), &text).unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, ConfigLoadError::Parse { .. }), "{message}");
    assert!(message.contains("physics") && message.contains("solver_iteratoins"), "{message}");
    assert!(message.contains("variant.toml"), "{message}");
}

/// `transport.max_policy_lag` was renamed: a config that still has it is
/// refused, and the message offers the new name.
#[test]
fn the_old_transport_max_policy_lag_is_refused_naming_its_new_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("reject_older_than_versions = 2", "max_policy_lag = 2");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("transport") && message.contains("max_policy_lag"), "{message}");
    assert!(message.contains("reject_older_than_versions"), "{message}");
}

#[test]
fn a_wrong_type_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("cuboid_mass_kg = 0.5", "cuboid_mass_kg = \"heavy\"");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("scene.cuboid_mass_kg"), "{message}");
}

#[test]
fn an_out_of_range_value_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("horizontal_tolerance_deg = 10.0", "horizontal_tolerance_deg = 80.0");
    let err = load_variant(dir.path(), &text).unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, ConfigLoadError::Invalid { .. }), "{message}");
    assert!(message.contains("reward.horizontal_tolerance_deg") && message.contains("80"), "{message}");
}

#[test]
fn a_physics_step_above_1_240_s_is_refused_with_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("substeps_per_control_step = 12", "substeps_per_control_step = 10");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("physics.substeps_per_control_step") && message.contains("at least 12"), "{message}");
}

#[test]
fn a_missing_key_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("time_limit_s = 6.0\n", "");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("episode") && message.contains("time_limit_s"), "{message}");
}

#[test]
fn an_unknown_observation_preset_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("preset = \"report\"", "preset = \"everything\"");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("observation.preset") && message.contains("everything"), "{message}");
}

#[test]
fn an_unknown_arm_model_is_named_with_the_two_choices() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("arm = \"torque_servo\"", "arm = \"position\"");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("physics.arm") && message.contains("position"), "{message}");
    assert!(message.contains("torque_servo") && message.contains("velocity"), "{message}");
}

#[test]
fn an_unknown_action_change_scope_is_named_with_the_two_choices() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text()
        .replace("action_change_penalty_scope = \"every_step\"", "action_change_penalty_scope = \"sometimes\"");
    assert_ne!(text, report_text(), "report.toml sets the scope");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("reward.action_change_penalty_scope") && message.contains("sometimes"), "{message}");
    assert!(message.contains("every_step") && message.contains("while_carried"), "{message}");
}

#[test]
fn a_missing_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nowhere.toml");
    let err = Config::load(&path).unwrap_err();
    assert!(matches!(err, ConfigLoadError::Read { .. }));
    assert!(err.to_string().contains("nowhere.toml"), "{err}");
}

#[test]
fn invalid_toml_is_refused_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("[physics]", "[physics");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("variant.toml"), "{message}");
}

#[test]
fn both_presets_load_and_the_training_section_is_checked() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config");
    let fast = Config::load(&root.join("fast.toml")).unwrap();
    assert_eq!(fast.observation.preset.dim(), 16);
    assert!(fast.training.target_success_rate >= 0.95, "the issue's target");
    assert!(fast.training.final_eval_episodes >= 200);
    let report = Config::load(&root.join("report.toml")).unwrap();
    assert!(report.training.final_eval_episodes >= 200);
    // The lag policy cannot exceed what the transport accepts.
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replacen("max_policy_lag = 0", "max_policy_lag = 3", 1);
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(err.contains("training.max_policy_lag") && err.contains("transport.reject_older_than_versions"), "{err}");
    let text = report_text().replace("target_success_rate = 0.7", "target_success_rate = -0.1");
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(err.contains("training.target_success_rate"), "{err}");
    let text = report_text().replace("target_confidence_z = 0.0", "target_confidence_z = -1.0");
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(err.contains("training.target_confidence_z") && err.contains("[0, 5]"), "{err}");
}

/// The stop's check of the report's scene: each friction a coefficient in
/// [0, 2]; with any friction, at least one episode per point and a bar in
/// [0, 1]; an empty list needs neither (report.toml's 0 episodes load).
#[test]
fn a_stop_check_of_the_report_scene_out_of_range_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let with_check = |frictions: &str, episodes: &str, bar: &str| {
        report_text()
            .replace("stop_fixed_scene_frictions = []", &format!("stop_fixed_scene_frictions = {frictions}"))
            .replace("stop_fixed_scene_episodes = 0", &format!("stop_fixed_scene_episodes = {episodes}"))
            .replace("stop_fixed_scene_success_rate = 1.0", &format!("stop_fixed_scene_success_rate = {bar}"))
    };
    load_variant(dir.path(), &with_check("[0.2, 0.9]", "10", "1.0")).expect("a check in range loads");
    let err = load_variant(dir.path(), &with_check("[0.2, 2.5]", "10", "1.0")).unwrap_err().to_string();
    assert!(err.contains("training.stop_fixed_scene_frictions") && err.contains("[0, 2]"), "{err}");
    let err = load_variant(dir.path(), &with_check("[0.2]", "0", "1.0")).unwrap_err().to_string();
    assert!(err.contains("training.stop_fixed_scene_episodes") && err.contains("[1, 1000000]"), "{err}");
    let err = load_variant(dir.path(), &with_check("[0.2]", "10", "1.5")).unwrap_err().to_string();
    assert!(err.contains("training.stop_fixed_scene_success_rate") && err.contains("[0, 1]"), "{err}");
}

/// `[ceiling]`: its schedules must stay within the action limits (they
/// would be clipped otherwise), and its ranges must be ranges.
#[test]
fn a_ceiling_search_faster_than_the_action_limits_is_refused_naming_both_keys() {
    let dir = tempfile::tempdir().unwrap();
    let robust =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap();
    let text = robust.replace("angular_speed_rad_s = [0.5, 3.0]", "angular_speed_rad_s = [0.5, 4.0]");
    assert_ne!(text, robust, "robust.toml's [ceiling] has the line this test edits");
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(
        err.contains("ceiling.angular_speed_rad_s") && err.contains("control.max_angular_speed_rad_s = 3"),
        "{err}"
    );
    let text = robust.replace("travel_y_m = [-0.15, 0.3]", "travel_y_m = [0.3, -0.15]");
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(err.contains("ceiling.travel_y_m") && err.contains("lo <= hi"), "{err}");
}

#[test]
fn episodes_too_short_for_the_batch_header_are_refused_with_the_fix() {
    // 0.5 s episodes at 20 Hz are 10 steps: a 256-step batch could end 26
    // of them by the time limit, more than a batch header carries.
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("time_limit_s = 6.0", "time_limit_s = 0.5");
    let err = load_variant(dir.path(), &text).unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, ConfigLoadError::Invalid { .. }), "{message}");
    assert!(message.contains("episode.time_limit_s") && message.contains("26 times"), "{message}");
    assert!(message.contains("longer episodes or smaller batches"), "{message}");
    // 1.5 s (30 steps) fits: at most 9 cut-offs per batch.
    let text = report_text().replace("time_limit_s = 6.0", "time_limit_s = 1.5");
    load_variant(dir.path(), &text).unwrap();
}

/// Each `(from, to, key)` edit of report.toml is refused as invalid, naming
/// `key` and the allowed range (`range`: the start of the reason).
fn each_edit_is_refused_naming_its_key(edits: &[(&str, &str, &str)], range: &str) {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in edits {
        let text = report_text().replace(from, to);
        assert_ne!(text, report_text(), "report.toml has `{from}`");
        let err = load_variant(dir.path(), &text).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, ConfigLoadError::Invalid { .. }), "{message}");
        assert!(message.contains(key) && message.contains(range), "{message}");
    }
}

#[test]
fn an_out_of_range_solver_count_is_named() {
    each_edit_is_refused_naming_its_key(
        &[
            ("solver_iterations = 2", "solver_iterations = 0", "physics.solver_iterations"),
            ("internal_pgs_iterations = 1", "internal_pgs_iterations = 0", "physics.internal_pgs_iterations"),
            ("internal_pgs_iterations = 1", "internal_pgs_iterations = 65", "physics.internal_pgs_iterations"),
        ],
        "must be an integer in [1, 64]",
    );
}

#[test]
fn a_negative_action_change_penalty_is_named() {
    each_edit_is_refused_naming_its_key(
        &[("action_change_penalty = 0.0", "action_change_penalty = -1.0", "reward.action_change_penalty")],
        "must be in [0, 1000000]",
    );
}

#[test]
fn an_out_of_range_contact_softness_is_named() {
    each_edit_is_refused_naming_its_key(
        &[
            (
                "contact_natural_frequency_hz = 240.0",
                "contact_natural_frequency_hz = 0.0",
                "physics.contact_natural_frequency_hz",
            ),
            ("contact_damping_ratio = 20.0", "contact_damping_ratio = -1.0", "physics.contact_damping_ratio"),
        ],
        "must be in",
    );
}

fn robust_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap()
}

/// Every `[randomisation]` range is checked: an empty one (lo > hi), one
/// outside its physical bounds, a non-number, an unknown direction and a
/// cuboid too short to lie in a collar are refused, naming the key.
#[test]
fn a_bad_or_empty_randomisation_range_is_named() {
    let dir = tempfile::tempdir().unwrap();
    Config::from_toml_str(&robust_text(), Path::new("robust.toml")).expect("robust.toml loads");
    let cases = [
        (
            "end_effector_friction = [0.2, 1.0]",
            "end_effector_friction = [1.0, 0.2]",
            "randomisation.end_effector_friction",
        ),
        ("desk_friction = [0.3, 0.9]", "desk_friction = [-0.1, 0.9]", "randomisation.desk_friction"),
        ("cuboid_mass_kg = [0.2, 2.0]", "cuboid_mass_kg = [0.2, 20.0]", "randomisation.cuboid_mass_kg"),
        ("start_yaw_deg = [-15.0, 15.0]", "start_yaw_deg = [15.0, -15.0]", "randomisation.start_yaw_deg"),
        ("cuboid_length_m = [0.30, 0.50]", "cuboid_length_m = [0.10, 0.50]", "randomisation.cuboid_length_m"),
        (
            "path_curvature_per_m = [0.5, 2.0]",
            "path_curvature_per_m = [0.5, \"steep\"]",
            "randomisation.path_curvature_per_m",
        ),
        ("path_directions = \"either\"", "path_directions = \"sideways\"", "randomisation.path_directions"),
        ("path_travel_m = 0.3", "path_travel_m = 0.0", "randomisation.path_travel_m"),
    ];
    for (from, to, key) in cases {
        let text = robust_text().replace(from, to);
        assert_ne!(text, robust_text(), "robust.toml has `{from}`");
        let message = load_variant(dir.path(), &text).unwrap_err().to_string();
        assert!(message.contains(key), "{to}: the message names {key}: {message}");
    }
}

/// A preset without `[randomisation]` is the fixed scene; the section is all
/// or nothing (a missing key inside it is named).
#[test]
fn randomisation_is_optional_but_whole() {
    let report = Config::from_toml_str(&report_text(), Path::new("report.toml")).unwrap();
    assert!(report.randomisation.is_none());
    let dir = tempfile::tempdir().unwrap();
    let text = robust_text().replace("cuboid_mass_kg = [0.2, 2.0]\n", "");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("randomisation") && message.contains("cuboid_mass_kg"), "{message}");
}

/// The animation's keys are range-checked and named like every other:
/// `transport.max_render_bytes`, `training.render_timeout_s`, `[render]`.
#[test]
fn the_render_keys_are_checked_and_named() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in [
        ("max_render_bytes = 4194304", "max_render_bytes = 100", "transport.max_render_bytes"),
        ("render_timeout_s = 60.0", "render_timeout_s = 0.0", "training.render_timeout_s"),
        ("width_px = 480", "width_px = 100000", "render.width_px"),
        ("hold_s = 1.5", "hold_s = -1.0", "render.hold_s"),
    ] {
        let text = report_text();
        assert_eq!(text.matches(from).count(), 1, "report.toml has `{from}` once");
        let message = load_variant(dir.path(), &text.replace(from, to)).unwrap_err().to_string();
        assert!(message.contains(key), "{key}: {message}");
    }
    let text = report_text().replace("margin_m = 0.08\n", "");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("render") && message.contains("margin_m"), "{message}");
}

/// The tunnel's endpoints are checked on load, naming the key and the form.
#[test]
fn a_malformed_tunnel_endpoint_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let listen = "listen = [\"tcp/127.0.0.1:7447\"]";
    assert!(report_text().contains(listen));
    for (bad, what) in
        [("127.0.0.1:7447", "PROTOCOL/HOST:PORT"), ("udp/127.0.0.1:7447", "PROTOCOL one of"), ("tcp/h:99999", "port")]
    {
        let text = report_text().replace(listen, &format!("listen = [\"{bad}\"]"));
        let message = load_variant(dir.path(), &text).unwrap_err().to_string();
        assert!(message.contains("tunnel.listen") && message.contains(what), "{bad}: {message}");
    }
    let text = report_text().replace("poll_period_ms = 1000", "poll_period_ms = 0");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(message.contains("tunnel.poll_period_ms"), "{message}");
}

/// `randomisation.max_redraws`: a bounded count, refused naming the key past it.
#[test]
fn too_many_redraws_of_unservable_starts_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let robust =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap();
    let text = robust.replace("max_redraws = 20", "max_redraws = 5000");
    assert_ne!(text, robust, "robust.toml has the line this test edits");
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(err.contains("randomisation.max_redraws") && err.contains("at most 1000"), "{err}");
    let err = load_variant(dir.path(), &robust.replace("max_redraws = 20\n", "")).unwrap_err().to_string();
    assert!(err.contains("max_redraws"), "a missing key is named: {err}");
}

/// `training.run_ended_grace_s`: a late actor's wait for a resuming learner
/// cannot outlast the wait for any learner.
#[test]
fn a_run_ended_grace_longer_than_the_learners_timeout_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let text = report_text().replace("run_ended_grace_s = 10.0", "run_ended_grace_s = 90.0");
    assert_ne!(text, report_text(), "report.toml has the line this test edits");
    let err = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(err.contains("training.run_ended_grace_s") && err.contains("60"), "{err}");
}

#[test]
fn the_control_loops_keys_are_checked_and_named() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in [
        ("action_delay_s = 0.0", "action_delay_s = -0.01", "control.action_delay_s"),
        ("action_delay_s = 0.0", "action_delay_s = 2.0", "control.action_delay_s"),
        (
            "joint_acceleration_limit_rad_s2 = 0.0",
            "joint_acceleration_limit_rad_s2 = -1.0",
            "control.joint_acceleration_limit_rad_s2",
        ),
        ("noise_std = 0.0", "noise_std = -0.1", "observation.noise_std"),
    ] {
        let text = report_text().replace(from, to);
        assert_ne!(text, report_text(), "{from} is not in report.toml");
        let err = load_variant(dir.path(), &text).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, ConfigLoadError::Invalid { .. }) && message.contains(key), "{to}: {message}");
    }
}

/// With `[randomisation]` the episode draws the delay and the noise: a value
/// in `[control]` or `[observation]` would be ignored, so it is refused with
/// the key that takes it.
#[test]
fn a_delay_set_beside_randomisation_is_refused_naming_the_range_that_draws_it() {
    let dir = tempfile::tempdir().unwrap();
    let robust =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap();
    let text = robust.replace("action_delay_s = 0.0", "action_delay_s = 0.02");
    assert_ne!(text, robust);
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(
        message.contains("control.action_delay_s") && message.contains("randomisation.action_delay_s"),
        "{message}"
    );
    let text = robust.replace("noise_std = 0.0", "noise_std = 0.01");
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(
        message.contains("observation.noise_std") && message.contains("randomisation.observation_noise_std"),
        "{message}"
    );
    let text = robust.replace("joint_acceleration_limit_rad_s2 = 0.0", "joint_acceleration_limit_rad_s2 = 20.0");
    assert_ne!(text, robust);
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(
        message.contains("control.joint_acceleration_limit_rad_s2")
            && message.contains("randomisation.joint_acceleration_limit_rad_s2"),
        "{message}"
    );
}

/// 0 means no bound, so a drawn range from 0 would mix "none" with bounds.
#[test]
fn a_drawn_acceleration_bound_from_zero_is_refused_naming_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let robust =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap();
    let text =
        robust.replace("joint_acceleration_limit_rad_s2 = [0.0, 0.0]", "joint_acceleration_limit_rad_s2 = [0.0, 40.0]");
    assert_ne!(text, robust);
    let message = load_variant(dir.path(), &text).unwrap_err().to_string();
    assert!(
        message.contains("randomisation.joint_acceleration_limit_rad_s2")
            && message.contains("start the range above 0"),
        "{message}"
    );
    let text = robust
        .replace("joint_acceleration_limit_rad_s2 = [0.0, 0.0]", "joint_acceleration_limit_rad_s2 = [10.0, 40.0]");
    load_variant(dir.path(), &text).unwrap();
}

/// robust.toml with `[randomisation]`'s `key` set to each of `bads`, each
/// refused naming the key and its reason; and without the key, refused
/// naming it.
fn a_randomisation_key_is_refused_naming_it(key: &str, bads: &[(&str, &str)]) {
    let dir = tempfile::tempdir().unwrap();
    let robust =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap();
    let line = robust.lines().find(|l| l.starts_with(&format!("{key} = "))).expect("robust.toml sets the key");
    for (bad, why) in bads {
        let text = robust.replace(line, &format!("{key} = {bad}"));
        let err = load_variant(dir.path(), &text).unwrap_err().to_string();
        assert!(err.contains(&format!("randomisation.{key}")) && err.contains(why), "{bad}: {err}");
    }
    let err = load_variant(dir.path(), &robust.replace(&format!("{line}\n"), "")).unwrap_err().to_string();
    assert!(err.contains(key), "a missing key is named: {err}");
}

/// `randomisation.training_end_effector_friction`: a range like the judged
/// one, refused naming the key; a config without it is refused naming it.
#[test]
fn a_bad_training_friction_range_is_refused_naming_the_key() {
    a_randomisation_key_is_refused_naming_it(
        "training_end_effector_friction",
        &[("[1.2, 0.2]", "lo <= hi"), ("[0.2, 2.5]", "within [0, 2]")],
    );
}

/// `randomisation.training_nominal_scene_share`: a share outside [0, 1]
/// is refused naming the key; a config without it is refused naming it.
#[test]
fn a_bad_nominal_scene_share_is_refused_naming_the_key() {
    a_randomisation_key_is_refused_naming_it(
        "training_nominal_scene_share",
        &[("-0.1", "must be in [0, 1]"), ("1.5", "must be in [0, 1]"), ("nan", "must be in [0, 1]")],
    );
}

/// `randomisation.training_failed_draw_share`: a share outside [0, 1] is
/// refused naming the key; a config without it is refused naming it.
#[test]
fn a_bad_failed_draw_share_is_refused_naming_the_key() {
    a_randomisation_key_is_refused_naming_it(
        "training_failed_draw_share",
        &[("-0.5", "must be in [0, 1]"), ("1.01", "must be in [0, 1]"), ("inf", "must be in [0, 1]")],
    );
}

/// `randomisation.training_failed_draw_replays` and `_memory`: bounds
/// refused naming the key and the bound; a config without them, naming them.
#[test]
fn bad_failed_draw_replays_and_memory_are_refused_naming_the_key() {
    a_randomisation_key_is_refused_naming_it("training_failed_draw_replays", &[("101", "at most 100")]);
    a_randomisation_key_is_refused_naming_it(
        "training_failed_draw_memory",
        &[("0", "[1, 100000]"), ("100001", "[1, 100000]")],
    );
}
