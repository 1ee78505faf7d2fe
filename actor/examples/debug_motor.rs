use grasp_actor::env::Environment;
use grasp_protocol::config::Config;
fn main() {
    let config = Config::load(std::path::Path::new("assets/config/report.toml")).unwrap();
    let mut env = Environment::new(&config).unwrap();
    env.reset(1);
    for target in [0.0, 0.001, 0.01, 0.1, 1.0] {
        for j in [1usize, 5] {
            env.reset(1);
            let mut qd = [0.0; 6];
            qd[j] = target;
            let q0 = env.scene().joint_angles();
            env.scene_mut().set_joint_velocity_targets(&qd, config.control.motor_damping);
            for _ in 0..240 {
                env.scene_mut().step();
            }
            let q1 = env.scene().joint_angles();
            let v = env.scene().joint_velocities();
            println!(
                "joint {j} target {target}: moved {:?} vel {:.5}",
                (0..6).map(|i| ((q1[i] - q0[i]) * 1e4).round() / 1e4).collect::<Vec<_>>(),
                v[j]
            );
        }
    }
}
