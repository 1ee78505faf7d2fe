//! `actor bench --hold-state`: the state the physics benchmark is measured
//! in, which deploy/peer/mujoco_step.py loads into MuJoCo. Expected: the
//! scripted policy has lifted the cuboid, so the file names a held cuboid
//! whose lowest corner is above the desk top, whose centre is near the tool
//! point, that touches the collar and not the desk, and that stays held
//! while the benchmark measures.

mod common;

use grasp_actor::env::Environment;

#[test]
fn hold_state_file_names_a_cuboid_held_off_the_desk() {
    let config = common::report_config();
    let mut env = Environment::new(&config).expect("the report's environment builds");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hold.json");
    let mut file = std::fs::File::create(&path).unwrap();
    let lines = grasp_actor::bench::run(&mut env, 0.01, Some(&mut file)).expect("the held state is written");
    assert_eq!(lines.len(), 3);
    drop(file);

    let state: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let floats =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    assert_eq!(state["held"], true, "{state}");
    assert_eq!(floats(&state["joint_angles_rad"]).len(), 6);
    assert_eq!(floats(&state["joint_velocities_rad_s"]).len(), 6);
    assert!((state["dt_s"].as_f64().unwrap() - 1.0 / 240.0).abs() < 1e-12);

    let centre = floats(&state["cuboid"]["pose"]["position_m"]);
    let [w, x, y, z]: [f64; 4] = floats(&state["cuboid"]["pose"]["quaternion_wxyz"]).try_into().unwrap();
    assert!((w * w + x * x + y * y + z * z - 1.0).abs() < 1e-5, "a unit quaternion");
    // The lowest of the cuboid's eight corners, from its pose and size.
    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let half = config.scene.cuboid_size_m.map(|e| 0.5 * e);
    let mut lowest = f64::INFINITY;
    for corner in 0..8 {
        let sign = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
        let offset = r * nalgebra::Vector3::new(sign(0) * half[0], sign(1) * half[1], sign(2) * half[2]);
        lowest = lowest.min(centre[2] + offset.z);
    }
    assert!(
        lowest > config.scene.desk_top_height_m,
        "lowest corner {lowest} m, desk top {}",
        config.scene.desk_top_height_m
    );

    let tool = floats(&state["tool_point_m"]);
    let distance = (0..3).map(|i| (centre[i] - tool[i]).powi(2)).sum::<f64>().sqrt();
    assert!(distance < config.reward.on_end_effector_max_distance_m, "cuboid {distance} m from the tool point");
    assert_eq!(state["contacts"]["cuboid_end_effector"], true, "{state}");
    assert_eq!(state["contacts"]["cuboid_desk"], false, "{state}");
    // Held still from there, it stays held while the lines are measured.
    let fraction = state["held_fraction_while_measuring"].as_f64().unwrap();
    assert!(fraction >= 0.9, "held in only {fraction} of the measured control steps");
}
